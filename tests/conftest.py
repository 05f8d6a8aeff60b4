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


@pytest.fixture(autouse=True, scope='session')
def _node_logs_in_pytest_tmp(tmp_path_factory):
    """The output of every node a test starts goes to pytest's temporary directory (it keeps
    the last three runs), not loose into /tmp."""
    os.environ['GIMBAL_NODE_LOG_DIR'] = str(tmp_path_factory.mktemp('node_logs'))
    yield


@pytest.fixture(autouse=True)
def _no_node_outlives_its_test():
    """Stop any node a test started and left running (e.g. an assertion between its start and
    its stop): a stray node on the domain would make every later DDS test fail."""
    dds = sys.modules.get('dds')
    before = len(dds.STARTED) if dds is not None else 0   # module fixtures' nodes: theirs
    yield
    dds = sys.modules.get('dds')
    if dds is None:
        return   # no test has started a node
    mine = dds.STARTED[before:]
    del dds.STARTED[before:]
    for n in mine:
        if n.proc.poll() is None:
            n.stop()
