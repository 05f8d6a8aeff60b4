"""gimbal_ros.runtime: how a node process ends (signals at start-up and while spinning)."""
import os
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.dds]

#: A node that is sent SIGINT (SIGTERM) in the middle of its constructor, as a loaded machine's
#: scheduler can arrange for a node stopped right after it was started.
NODE = '''
import os, signal, sys, time
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
from gimbal_ros.runtime import spin_node

class Slow(Node):
    def __init__(self):
        super().__init__('slow_to_start')
        os.kill(os.getpid(), getattr(signal, sys.argv[1]))
        time.sleep(0.3)
        self.create_publisher(Float64MultiArray, '/slow/out', 10)
        print('constructed', file=sys.stderr)

spin_node(Slow)
'''


@pytest.mark.parametrize('sig', ['SIGINT', 'SIGTERM'])
def test_a_signal_during_start_up_is_a_clean_stop(sig):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    proc = subprocess.run([sys.executable, '-c', NODE, sig], capture_output=True, text=True,
                          timeout=60, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert 'Traceback' not in proc.stderr, proc.stderr[-2000:]
    if sig == 'SIGTERM':  # (SIGINT may also end it as a KeyboardInterrupt: a clean stop too)
        assert 'stopped by a signal during start-up' in proc.stderr, proc.stderr[-2000:]
    assert 'constructed' not in proc.stderr
