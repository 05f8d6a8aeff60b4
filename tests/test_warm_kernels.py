"""gimbal_loop.warm_kernels: the kernel groups cover every kernel once, and ``--jobs N`` warms
the same kernels as one process does.

Run interpreted (``GIMBAL_KERNELS=interpreted``: the same calls, nothing compiled), so that the
test checks the grouping and the process pool in seconds; the compile itself is what the
bootstrap does before every suite.
"""
import os
import subprocess
import sys

import pytest

from gimbal_loop import warm_kernels


def _run(*args):
    env = dict(os.environ, GIMBAL_KERNELS='interpreted')
    return subprocess.run([sys.executable, '-m', 'gimbal_loop.warm_kernels', *args], env=env,
                          capture_output=True, text=True, timeout=300)


def test_groups_hold_each_kernel_once(monkeypatch):
    monkeypatch.setenv('GIMBAL_KERNELS', 'interpreted')
    names = [what for group in warm_kernels.GROUPS for what, _ in warm_kernels.warm_group(group)]
    assert len(names) == len(set(names)) == 15
    assert {'offline compiled loop', 'plant step', 'IMU', 'law adaptive', 'base motion',
            'stabilizer'} <= set(names)


def test_jobs_warm_the_same_kernels_as_one_process():
    one, two = _run('--jobs', '1'), _run('--jobs', '2')
    assert one.returncode == 0 and two.returncode == 0, one.stderr + two.stderr
    assert 'warm_kernels: 15 kernels ready' in one.stdout, one.stdout
    assert 'warm_kernels: 15 kernels ready' in two.stdout, two.stdout
    assert 'with 2 job(s)' in two.stdout


@pytest.mark.parametrize('jobs', ['0', '-1', 'two'])
def test_bad_jobs_is_refused_with_the_reason(jobs):
    result = _run('--jobs', jobs)
    assert result.returncode == 2
    assert '--jobs' in result.stderr
    with pytest.raises(ValueError, match='jobs must be >= 1'):
        warm_kernels.warm(0)
