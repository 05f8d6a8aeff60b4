"""scenario_commander over DDS: commands out, the start gate, then no more wake-ups."""
import os
import time

import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from dds import RELIABLE, NodeProcess, Probe

pytestmark = [pytest.mark.dds, pytest.mark.slow]


def cpu_s(pid: int) -> float:
    """User + system CPU time (s) of process ``pid`` so far."""
    with open(f'/proc/{pid}/stat') as fh:
        fields = fh.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def test_commands_out_then_gate_then_idle(tmp_path):
    probe = Probe('commander_probe')
    got = {'/los/target': [], '/gimbal/joint_target': []}
    for topic, box in got.items():
        probe.node.create_subscription(Float64MultiArray, topic,
                                       lambda m, box=box: box.append(list(m.data)), RELIABLE)
    pub_js = probe.node.create_publisher(JointState, '/gimbal/joint_states', RELIABLE)
    # Without use_sim_time every command is due at once (the node says so); lead_s stamps each
    # target with its time (the third value).
    node = NodeProcess('gimbal_analysis', 'scenario_commander', params={
        'commands': ['0.0 /los/target 0.3 1.2', '0.1 /gimbal/joint_target 0.5 1.0'],
        'lead_s': 0.5}, log_dir=str(tmp_path))
    try:
        probe.wait_for(lambda: all(got.values()), what='both commands')
        assert got['/los/target'] == [[0.3, 1.2, 0.0]]
        assert got['/gimbal/joint_target'] == [[0.5, 1.0, 0.1]]
        # The start gate holds the node's timer until the first joint state.
        probe.wait_for(lambda: probe.node.count_publishers('/gimbal/joint_states') >= 1
                       and pub_js.get_subscription_count() >= 1, what='the start gate')
        assert 'every command is out' not in node.output()
        pub_js.publish(JointState(name=['azimuth', 'elevation'], position=[0.0, 0.0]))
        probe.wait_for(lambda: 'every command is out' in node.output(), what='the timer stop')
        probe.wait_for(lambda: pub_js.get_subscription_count() == 0, what='the gate dropped')
        # Idle now: no 1 kHz timer (with it the node took 8-13 % of a core doing nothing).
        c0, t0 = cpu_s(node.proc.pid), time.monotonic()
        time.sleep(3.0)
        share = (cpu_s(node.proc.pid) - c0) / (time.monotonic() - t0)
        assert share < 0.04, f'idle commander used {share:.1%} of a core'
        assert 'use_sim_time is false' in node.output()
        assert node.alive()
    finally:
        assert node.stop() == 0, node.output()
        probe.close()


def test_exit_when_done_exits_zero_after_every_reader_acknowledged(tmp_path):
    probe = Probe('commander_exit_probe')
    got = []
    probe.node.create_subscription(Float64MultiArray, '/los/target',
                                   lambda m: got.append(list(m.data)), RELIABLE)
    pub_js = probe.node.create_publisher(JointState, '/gimbal/joint_states', RELIABLE)
    node = NodeProcess('gimbal_analysis', 'scenario_commander', params={
        'commands': ['0.0 /los/target 0.3 1.2'], 'lead_s': 0.5, 'exit_when_done': True},
        log_dir=str(tmp_path))
    try:
        probe.wait_for(lambda: got, what='the command')
        probe.wait_for(lambda: pub_js.get_subscription_count() >= 1, what='the start gate')
        # Not before the start gate is done: the simulator may still count it.
        assert node.alive()
        pub_js.publish(JointState(name=['azimuth', 'elevation'], position=[0.0, 0.0]))
        probe.wait_for(lambda: not node.alive(), what='the commander to exit', timeout=20.0)
        assert node.proc.wait(timeout=5) == 0, node.output()
        out = node.output()
        assert 'exit_when_done: exiting' in out and 'not every reader' not in out
        assert 'published: /gimbal/joint_target=0 /gimbal/roi=0 /los/target=1' in out
        assert got == [[0.3, 1.2, 0.0]]
    finally:
        node.stop()
        probe.close()
