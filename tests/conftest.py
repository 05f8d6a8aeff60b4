"""Shared pytest set-up: make the workspace packages importable and give fixed seeds."""
import os
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SRC = os.path.join(ROOT, 'ros2_ws', 'src')

# Tests normally run against the colcon install space (scripts/test.sh sources it). When pytest is
# started by hand without it, fall back to the source tree so the ROS-free cores still import.
for pkg in sorted(os.listdir(SRC)):
    path = os.path.join(SRC, pkg)
    if os.path.isdir(path) and path not in sys.path:
        sys.path.append(path)

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


@pytest.fixture
def rng():
    """A fixed-seed generator: every random test is repeatable."""
    return np.random.default_rng(20261213)
