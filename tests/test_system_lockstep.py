"""The whole stack in lockstep over DDS: sim + controller + stabilizer, the standard shake."""
import math
import threading

import numpy as np
import pytest
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

from dds import RELIABLE, NodeProcess, Probe
from gimbal_model.kinematics import los_vector
from los_stabilizer.stabilizer_node import quaternion_matrix

pytestmark = [pytest.mark.dds, pytest.mark.slow]
GAINS = __import__('os').path.join(__import__('os').path.dirname(__file__), '..', 'ros2_ws',
                                   'src', 'gimbal_control', 'config', 'gains_tuned.yaml')
TARGET = (0.3, 1.2)


def run_stack(stabilization: bool, duration_s: float = 6.0):
    probe = Probe()
    states, truth = {}, {}
    done = threading.Event()

    def on_state(m):
        t = round(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, 6)
        states[t] = list(m.position)
        if t >= duration_s - 1e-9:
            done.set()

    def on_truth(m):
        truth[round(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, 6)] = \
            quaternion_matrix(m.orientation)

    probe.node.create_subscription(JointState, '/gimbal/joint_states', on_state, RELIABLE)
    probe.node.create_subscription(Imu, '/sim/base_truth', on_truth, RELIABLE)
    estimated = {}  # /los/error total (rad) by the stamp of its IMU sample (field 5, s)
    probe.node.create_subscription(
        Float64MultiArray, '/los/error',
        lambda m: estimated.__setitem__(round(m.data[5], 6), m.data[0]), RELIABLE)
    target_pub = probe.node.create_publisher(Float64MultiArray, '/los/target', RELIABLE)
    sim_time = {'use_sim_time': True}
    ctl = NodeProcess('gimbal_control', 'gimbal_controller_node',
                      dict(sim_time, reference_sync=True), params_file=GAINS)
    stab = NodeProcess('los_stabilizer', 'los_stabilizer_node',
                       dict(sim_time, stabilization=stabilization))
    nodes = [ctl, stab]
    try:
        # The probe's discovery of a peer can lag the nodes' discovery of each other by seconds
        # (Fast DDS participant announcements). So the simulator starts only once the probe has
        # matched the stabilizer, and its first step waits for three joint-state subscribers
        # (controller, stabilizer, probe): the probe sees state 0 and can command on time.
        probe.wait_for(lambda: target_pub.get_subscription_count() > 0, timeout=60,
                       what='stabilizer discovered')
        nodes.append(NodeProcess('gimbal_sim', 'gimbal_sim_node', {
            'mode': 'lockstep', 'duration_s': duration_s, 'start_delay_s': 1.0,
            'min_subscribers': 3, 'initial_position_rad': list(TARGET),
            'base_motion.profile': 'sinusoid', 'base_motion.amplitude_rad': [0.05, 0.05, 0.05],
            'base_motion.frequency_hz': [1.0, 1.0, 1.0],
            'base_motion.phase_rad': [0.0, 1.0, 2.0]}))
        sim = nodes[-1]
        # The LOS target is commanded once the loop runs (the stabilizer first holds the LOS).
        probe.wait_for(lambda: len(states) > 100, timeout=60, what='stack running')
        target_pub.publish(Float64MultiArray(data=list(TARGET)))
        assert done.wait(120), 'stack did not finish: ' + sim.output()[-1500:]
        assert all(n.alive() for n in nodes), [n.output()[-800:] for n in nodes]
        logs = sim.output()
    finally:
        for n in nodes:
            n.stop()
        probe.close()
    u_goal = los_vector(TARGET)
    stamps = [t for t in sorted(states) if t >= 2.0 and t in truth]
    err = [math.atan2(np.linalg.norm(np.cross(truth[t] @ los_vector(states[t]), u_goal)),
                      float(truth[t] @ los_vector(states[t]) @ u_goal)) for t in stamps]
    return np.array(err), logs, np.array([estimated[t] for t in stamps if t in estimated])


def test_standard_shake_over_dds_in_lockstep():
    on, log, est = run_stack(True)
    assert len(on) > 3000 and len(est) > 3000
    rms_on = float(np.sqrt(np.mean(on ** 2)))
    # /los/error pairs each IMU sample with the joint state of the same stamp: its RMS matches
    # the true error up to the IMU attitude noise (1e-5 rad per axis).
    rms_est = float(np.sqrt(np.mean(est ** 2)))
    print(f'\n/los/error RMS {rms_est * 1e3:.3f} mrad vs true {rms_on * 1e3:.3f} mrad')
    assert abs(rms_est - rms_on) < 0.05e-3, (rms_est, rms_on)
    off, _, _ = run_stack(False)
    rms_off = float(np.sqrt(np.mean(off ** 2)))
    print(f"\nLOS error RMS over DDS, lockstep, t >= 2 s: stabilized {rms_on * 1e3:.3f} mrad, "
          f"unstabilized {rms_off * 1e3:.3f} mrad ({rms_off / rms_on:.0f}x)")
    assert rms_on <= 1e-3, rms_on
    assert rms_off >= 30 * rms_on, (rms_on, rms_off)
