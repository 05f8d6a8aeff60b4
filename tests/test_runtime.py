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
    # The stop flag is set; the constructor finishes and the node stops before it spins.
    assert 'constructed' in proc.stderr


#: A node whose callback is publishing when the signal comes (the signal is sent by the
#: callback itself, so it always lands mid-callback).
BUSY = '''
import os, signal, sys, time
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
from gimbal_ros.runtime import spin_node

class Busy(Node):
    def __init__(self):
        super().__init__('busy_at_the_signal')
        self.pub = self.create_publisher(Float64MultiArray, '/busy/out', 10)
        self.create_timer(0.01, self.tick)
        self.sent = False

    def tick(self):
        if not self.sent:
            self.sent = True
            os.kill(os.getpid(), getattr(signal, sys.argv[1]))
            time.sleep(0.2)
            self.pub.publish(Float64MultiArray(data=[1.0]))
            print('published after the signal', file=sys.stderr)

spin_node(Busy)
'''


@pytest.mark.parametrize('sig', ['SIGINT', 'SIGTERM', 'SIGHUP'])
def test_a_signal_during_a_callback_lets_it_finish(sig):
    """With rclpy's own handlers the context was shut down under the running callback: its
    publish raised "publisher's context is invalid" and rclpy's EventsExecutor logged
    ``[FATAL] Exception in ... callback`` with a traceback (the node then exited 0)."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    proc = subprocess.run([sys.executable, '-c', BUSY, sig], capture_output=True, text=True,
                          timeout=60, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert 'published after the signal' in proc.stderr, proc.stderr[-2000:]
    assert 'Traceback' not in proc.stderr and 'FATAL' not in proc.stderr, proc.stderr[-2000:]


#: A node that ends by itself (as exit_when_done does) and is slow to finish exiting.
SELF_EXIT = '''
import atexit, sys, time
import rclpy
from rclpy.node import Node
from gimbal_ros.runtime import spin_node

def slow_exit():
    print('finalizing', file=sys.stderr, flush=True)
    time.sleep(1.0)

atexit.register(slow_exit)

class Done(Node):
    def __init__(self):
        super().__init__('done_by_itself')
        self.create_timer(0.05, lambda: rclpy.try_shutdown())

    def close(self):
        print('closing', file=sys.stderr, flush=True)
        time.sleep(1.0)

spin_node(Done)
'''


@pytest.mark.parametrize('when', ['closing', 'finalizing'])
def test_a_stop_signal_while_a_node_exits_by_itself_is_harmless(when):
    """run_stack.sh sends SIGINT to every node still there at the end, among them a commander
    that is exiting by itself: SIGINT during the interpreter's finalization (which restores
    SIG_DFL) killed it (exit -2, 254 through `ros2 run`)."""
    import signal as sig
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    proc = subprocess.Popen([sys.executable, '-c', SELF_EXIT], stderr=subprocess.PIPE, text=True,
                            env=env)
    try:
        for line in proc.stderr:
            if when in line:
                proc.send_signal(sig.SIGINT)
                break
        rest = proc.stderr.read()
        assert proc.wait(timeout=30) == 0, rest[-2000:]
        assert 'Traceback' not in rest, rest[-2000:]
    finally:
        proc.kill()


#: A node holding native objects made after the heap was frozen (a Ruckig slew planned in a
#: callback, as the stabilizer's first LOS target does), in a reference cycle with the node.
HOLDS_A_SLEW = '''
import os, signal, sys
from rclpy.node import Node
import gimbal_ros.runtime as runtime
from los_stabilizer.trajectories import Slew, SlewLimits

if sys.argv[1] == 'frozen':
    runtime.release_heap = lambda: 0  # what spin_nodes did before it released the heap

class Planner(Node):
    def __init__(self):
        super().__init__('holds_a_slew')
        self.slew = Slew('scurve', SlewLimits(), [0.0, 0.0])
        self.timer = self.create_timer(0.02, self.plan)

    def plan(self):
        self.timer.cancel()
        self.slew.retarget([0.5, 0.2], 0.0)
        print('planned', file=sys.stderr, flush=True)
        os.kill(os.getpid(), signal.SIGINT)

runtime.spin_node(Planner)
'''


@pytest.mark.parametrize('heap', ['released', 'frozen'])
def test_a_stopped_node_leaves_no_native_object_behind(heap):
    """The nodes are in reference cycles and the heap is frozen once they are built, so they
    outlived the interpreter's teardown and nanobind reported Ruckig's objects in the log of
    every node that had planned a slew (``nanobind: leaked 3 instances!``, then dozens of types
    and functions). spin_nodes releases the heap after the nodes are destroyed; the ``frozen``
    case, without that, shows the test sees the report."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    proc = subprocess.run([sys.executable, '-c', HOLDS_A_SLEW, heap], capture_output=True,
                          text=True, timeout=60, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert 'planned' in proc.stderr, proc.stderr[-2000:]
    assert ('nanobind: leaked' in proc.stderr) == (heap == 'frozen'), proc.stderr[-2000:]


#: A 10 ms steady timer whose third call blocks for 25 ms, read with the simulator's
#: bookkeeping of its slots (what the composed stack's real-time stepping does at 1 kHz).
SKIPS = '''
import time
import rclpy
from rclpy.node import Node
from gimbal_ros.runtime import executor_from_env, steady_clock
from gimbal_sim.step_accounting import TimerSlots, timer_next_due_s

rclpy.init()
node = Node('timer_slots')
period, calls, out = 0.01, [], []
def due():
    return timer_next_due_s(timer.time_until_next_call)
def tick():
    slot, skipped = slots.tick(due())
    out.append(((time.perf_counter() - slot) / period, skipped, (slot - first) / period))
    if len(out) == 3:
        time.sleep(0.025)
timer = node.create_timer(period, tick, clock=steady_clock())
slots = TimerSlots(period, due())
first = slots.due_s
ex = executor_from_env()()
ex.add_node(node)
while len(out) < 8:
    ex.spin_once(timeout_sec=0.1)
print(out)
'''


@pytest.mark.parametrize('executor', ['events', 'single_threaded'])
def test_a_late_timer_call_skips_slots_and_the_timer_keeps_its_phase(executor):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', GIMBAL_EXECUTOR=executor)
    proc = subprocess.run([sys.executable, '-c', SKIPS], capture_output=True, text=True,
                          timeout=60, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = eval(proc.stdout.strip().splitlines()[-1])
    # the third call (slot 30 ms) ran to 55 ms: the fourth serves the 40 ms slot 1.5 periods
    # late, and rcl skips the 50 ms slot it passed (a loaded machine may add skips of its own)
    lateness, skipped, _ = out[3]
    assert lateness >= 1.5 and skipped >= 1, out
    for lateness, skipped, slot in out:
        # every call skips the slots it was dispatched past ...
        near_integer = abs(lateness - round(lateness)) < 0.05
        assert skipped == int(lateness) or near_integer, out
        # ... and the slots stay on the timer's first phase: a call after a skip is on time
        assert abs(slot - round(slot)) < 0.01, out
