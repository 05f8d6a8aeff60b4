"""Code style: flake8 (pycodestyle and pyflakes) with ROS 2's line length of 99 (the setting of
ament_flake8, which every ament_python package's ``test_flake8`` runs), on every Python file
of the packages, tests, benchmarks and scripts. Configuration: ``.flake8``."""
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CHECKED = ('ros2_ws/src', 'tests', 'benchmarks', 'scripts')


def test_flake8_reports_nothing():
    run = subprocess.run([sys.executable, '-m', 'flake8', *CHECKED], cwd=ROOT,
                         capture_output=True, text=True, timeout=240)
    assert run.returncode == 0, f'flake8 (config .flake8):\n{run.stdout}{run.stderr}'
