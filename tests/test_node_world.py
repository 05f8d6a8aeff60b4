"""The simulator node in a world (issue #14), over DDS: a world file through rcl gives the
estimated attitude with its covariance, the vibration on the accelerometer and the world's name
in /diagnostics; bad truth-side parameters stop the node with the reason; ``run_stack.sh
--world`` names the worlds it knows."""
import math
import os
import subprocess
import threading

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

from dds import RELIABLE, NodeProcess, Probe
from gimbal_sim.worlds import world_file

pytestmark = [pytest.mark.dds, pytest.mark.slow]
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_realistic_world_file_reaches_the_imu_and_the_diagnostics():
    probe = Probe()
    imu, diags, done = [], [], threading.Event()
    node = probe.node
    pub = node.create_publisher(Float64MultiArray, '/gimbal/torque_command', RELIABLE)

    def on_state(m):
        pub.publish(Float64MultiArray(data=[0.0, 0.0]))
        if m.header.stamp.sec >= 2:
            done.set()

    node.create_subscription(JointState, '/gimbal/joint_states', on_state, RELIABLE)
    node.create_subscription(Imu, '/gimbal/base_imu', imu.append, RELIABLE)
    node.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 10)
    sim = NodeProcess('gimbal_sim', 'gimbal_sim_node',
                      {'mode': 'lockstep', 'start_delay_s': 0.5, 'duration_s': 2.5,
                       'lockstep_timeout_s': 5.0, 'min_imu_subscribers': 1},
                      params_file=world_file('realistic'))
    try:
        assert done.wait(120), sim.output()[-2000:]
        assert sim.alive(), sim.output()
    finally:
        sim.stop()
        probe.close()
    assert len(imu) > 1500
    acc = np.array([[m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z]
                    for m in imu])
    # 0.5 g RMS per axis of vibration on a static upright base (noise: 0.1 mg/sqrt(Hz)),
    # through the IMU's 200 Hz bandwidth (about -8 % in RMS over 10-200 Hz).
    std = acc.std(axis=0)
    assert np.all(std > 0.8 * 4.9) and np.all(std < 1.05 * 4.9), std
    cov = np.array(imu[-1].orientation_covariance).reshape(3, 3)
    tilt = math.sqrt(cov[0, 0])
    assert 1e-3 < tilt < 1e-2, cov   # the industrial grade's 5 mg accelerometer bias, not 1e-5
    values = {kv.key: kv.value for a in diags for s in a.status if s.name.startswith('gimbal_sim')
              for kv in s.values}
    assert values.get('world') == 'realistic', values
    # The node's heap was frozen once it was built, and the report says how much of it.
    assert int(values['gc_frozen_objects']) > 10_000, values


@pytest.mark.parametrize('param,value,reason', [
    ('friction.static_nm', '[0.03, 0.03]', 'must be >= friction.coulomb_nm'),
    ('imu.bandwidth_hz', '600.0', 'Nyquist'),
    ('base_motion.vibration_band_hz', '[200.0, 10.0]', 'vibration_band_hz'),
])
def test_bad_truth_side_parameters_stop_the_node_with_the_reason(param, value, reason):
    model = 'stribeck' if param.startswith('friction') else 'nominal'
    sim = NodeProcess('gimbal_sim', 'gimbal_sim_node',
                      {'mode': 'lockstep', 'friction.model': model, param: value})
    try:
        sim.proc.wait(60)
    finally:
        sim.stop()
    out = sim.output()
    assert sim.proc.returncode != 0 and 'invalid parameters' in out and reason in out, out[-1500:]


def test_run_stack_rejects_an_unknown_world_with_the_list():
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    res = subprocess.run(['bash', os.path.join(ROOT, 'scripts', 'run_stack.sh'), '--scenario',
                          'shake_hold', '--world', 'martian', '--out', '/tmp/no_such_run'],
                         capture_output=True, text=True, env=env, timeout=120)
    assert res.returncode == 2 and 'no world martian' in res.stderr, res.stderr
    assert 'realistic' in res.stderr and 'harsh' in res.stderr
