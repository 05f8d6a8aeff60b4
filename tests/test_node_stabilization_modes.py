"""The stabilizer node's modes over DDS (issue #15 item 2): the whole stack in lockstep, the
payload gyro on, ``stabilization`` switched live among the four modes during a shake."""
import math
import threading
import time

import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray
from diagnostic_msgs.msg import DiagnosticArray

from dds import RELIABLE, NodeProcess, Probe
from gimbal_model.kinematics import los_vector
from los_stabilizer.stabilizer_node import quaternion_matrix

pytestmark = [pytest.mark.dds, pytest.mark.slow]
GAINS = __import__('os').path.join(__import__('os').path.dirname(__file__), '..', 'ros2_ws',
                                   'src', 'gimbal_control', 'config', 'gains_tuned.yaml')
TARGET = (0.3, 1.2)
DURATION_S = 8.0
#: (sim time to ask at, value): the modes in turn, the old bool spelling, a bad value.
SWITCHES = ((1.5, 'direct'), (2.5, 'payload'), (3.0, 'hybrid'), (4.5, 'off'), (5.5, True),
            (6.5, 'hybrid'))


def _stamp(m) -> float:
    return round(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, 6)


def test_switching_modes_live_during_a_shake_keeps_torque_and_los_bounded():
    """Each mode is asked for at its sim time (the answer lands a few steps later: the
    simulator does not wait for the probe); every valid value is accepted, ``payload`` is refused
    with the list of modes, ``true`` runs ``indirect``; /gimbal/status reports each running mode.
    The torque stays inside its 1.5 N m limit and never steps by more than 0.6 N m in 1 ms
    (the blend; a switch between off and indirect without it steps by over 1 N m, see
    tests/test_direct_stabilization.py); the true LOS error stays under 1.5 mrad in every
    stabilized mode and returns there within 1 s after off."""
    probe, switcher = Probe(), Probe('switcher')
    states, truth, torques, running = {}, {}, {}, []
    done, due = threading.Event(), list(SWITCHES)
    replies, asked_at, answered_at = {}, {}, {}
    client = switcher.node.create_client(SetParameters, '/los_stabilizer/set_parameters')
    latest = [0.0]

    def answered(future, value):
        replies[value] = future.result()
        answered_at[value] = latest[0]

    def on_state(m):
        t = _stamp(m)
        latest[0] = t
        states[t] = list(m.position)
        while due and t >= due[0][0]:
            at, value = due.pop(0)
            req = SetParameters.Request(parameters=[
                Parameter('stabilization', value=value).to_parameter_msg()])
            client.call_async(req).add_done_callback(lambda f, v=value: answered(f, v))
            asked_at[value] = t
        if t >= DURATION_S - 1e-9:
            done.set()

    probe.node.create_subscription(JointState, '/gimbal/joint_states', on_state, RELIABLE)
    probe.node.create_subscription(
        Imu, '/sim/base_truth',
        lambda m: truth.__setitem__(_stamp(m), quaternion_matrix(m.orientation)), RELIABLE)
    probe.node.create_subscription(
        Float64MultiArray, '/gimbal/torque_command',
        lambda m: torques.__setitem__(len(torques), list(m.data[:2])), RELIABLE)

    def on_status(m):
        for s in m.status:
            values = {kv.key: kv.value for kv in s.values}
            if 'stabilization_running' in values:
                running.append(values['stabilization_running'])

    probe.node.create_subscription(DiagnosticArray, '/gimbal/status', on_status, 10)
    sim_time = {'use_sim_time': True}
    ctl = NodeProcess('gimbal_control', 'gimbal_controller_node',
                      dict(sim_time, reference_sync=True), params_file=GAINS)
    stab = NodeProcess('los_stabilizer', 'los_stabilizer_node',
                       dict(sim_time, stabilization='indirect'))
    nodes = [ctl, stab]
    try:
        assert client.wait_for_service(timeout_sec=60.0), stab.output()[-1500:]
        probe.wait_for(lambda: probe.node.count_publishers('/gimbal/joint_reference') > 0,
                       timeout=60, what='stabilizer discovered')
        nodes.append(NodeProcess('gimbal_sim', 'gimbal_sim_node', {
            'mode': 'lockstep', 'duration_s': DURATION_S, 'start_delay_s': 1.0,
            'min_subscribers': 3, 'initial_position_rad': list(TARGET),
            'payload_imu.enabled': True,
            'base_motion.profile': 'sinusoid', 'base_motion.amplitude_rad': [0.05, 0.05, 0.05],
            'base_motion.frequency_hz': [1.0, 1.0, 1.0],
            'base_motion.phase_rad': [0.0, 1.0, 2.0]}))
        sim = nodes[-1]
        assert done.wait(240), 'stack did not finish: ' + sim.output()[-1500:]
        assert all(n.alive() for n in nodes), [n.output()[-800:] for n in nodes]
        time.sleep(0.3)   # the last status
        log = stab.output()
    finally:
        for n in nodes:
            n.stop()
        probe.close()
        switcher.close()
    # The parameter answers: every mode accepted, the bad value refused with the reason.
    assert set(replies) == {v for _, v in SWITCHES}, replies
    for value, reply in replies.items():
        ok = reply.results[0].successful
        assert ok == (value != 'payload'), (value, reply.results[0].reason)
    assert 'one of: off, indirect, direct, hybrid' in replies['payload'].results[0].reason
    for mode in ('indirect', 'direct', 'hybrid', 'off'):
        assert mode in running, running
    assert 'stabilization now runs direct' in log and 'stabilization now runs off' in log
    # Torque and LOS error.
    tau = np.array([torques[k] for k in sorted(torques)])
    assert len(tau) > DURATION_S * 900
    assert np.abs(tau).max() <= 1.5 + 1e-9
    assert np.abs(np.diff(tau, axis=0)).max() < 0.6
    stamps = [t for t in sorted(states) if t in truth]
    u_hold = truth[stamps[0]] @ los_vector(states[stamps[0]])   # the LOS held from the start
    err = {t: math.atan2(np.linalg.norm(np.cross(truth[t] @ los_vector(states[t]), u_hold)),
                         float(truth[t] @ los_vector(states[t]) @ u_hold)) for t in stamps}
    t_off, t_on = asked_at['off'], answered_at[True]
    stabilized = [e for t, e in err.items() if 0.5 <= t < t_off or t >= t_on + 1.0]
    print(f'\nLOS error over DDS while stabilized: max {max(stabilized) * 1e3:.3f} mrad, '
          f'RMS {math.sqrt(np.mean(np.square(stabilized))) * 1e3:.3f} mrad; while off: max '
          f'{max(e for t, e in err.items() if t_off + 0.3 <= t < t_on) * 1e3:.1f} mrad')
    assert max(stabilized) < 1.5e-3
    assert max(e for t, e in err.items() if t_off + 0.3 <= t < t_on) > 10e-3   # off is off
