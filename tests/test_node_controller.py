"""gimbal_controller over DDS: law switching, parameter rejection, malformed input, watchdog."""
import math
import time

import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from dds import RELIABLE, NodeProcess, PacedSource, Probe
from gimbal_ros.messages import s_to_stamp

pytestmark = [pytest.mark.dds, pytest.mark.slow]
CONFIG = __import__('os').path.join(__import__('os').path.dirname(__file__), '..', 'ros2_ws',
                                    'src', 'gimbal_control', 'config', 'gains_tuned.yaml')


class FakePlant(PacedSource):
    """Publishes joint states at ~500 Hz (wall clock) and records every torque."""

    def __init__(self, probe):
        super().__init__(0.002)
        node = probe.node
        self.torques, self.states = [], []
        self.pub = node.create_publisher(JointState, '/gimbal/joint_states', RELIABLE)
        self.pub_ref = node.create_publisher(Float64MultiArray, '/gimbal/joint_reference',
                                             RELIABLE)
        node.create_subscription(Float64MultiArray, '/gimbal/torque_command',
                                 lambda m: self.torques.append((time.monotonic(), list(m.data))),
                                 RELIABLE)
        node.create_subscription(Float64MultiArray, '/gimbal/controller_state',
                                 lambda m: self.states.append(m), RELIABLE)
        self.q = [0.3, 1.1]
        self.names = ['azimuth', 'elevation']
        self.paused = False
        self.t = 0.0
        self.start()

    def tick(self):
        if not self.paused:
            msg = JointState()
            self.t += 0.002
            s_to_stamp(self.t, msg.header.stamp)
            msg.name = list(self.names)
            msg.position = list(self.q)
            msg.velocity = [0.0, 0.0]
            self.pub.publish(msg)


@pytest.fixture()
def stack():
    probe = Probe()
    plant = FakePlant(probe)
    ctl = NodeProcess('gimbal_control', 'gimbal_controller_node', params_file=CONFIG)
    client = probe.node.create_client(SetParameters, '/gimbal_controller/set_parameters')
    assert client.wait_for_service(timeout_sec=20.0), ctl.output()
    probe.wait_for(lambda: len(plant.torques) > 20, what='torques')
    yield probe, plant, ctl, client
    plant.stop()
    rc = ctl.stop()
    probe.close()
    assert rc == 0, ctl.output()


def set_params(client, **values):
    req = SetParameters.Request()
    req.parameters = [Parameter(k.replace('__', '.'), value=v).to_parameter_msg()
                      for k, v in values.items()]
    future = client.call_async(req)
    t0 = time.monotonic()
    while not future.done():
        assert time.monotonic() - t0 < 10.0, 'set_parameters timed out'
        time.sleep(0.005)
    return future.result().results


def latest_torque(plant):
    return np.array(plant.torques[-1][1])


def law_index(plant):
    return int(plant.states[-1].data[0])


def test_runtime_switch_between_all_laws(stack):
    probe, plant, ctl, client = stack
    for index, name in enumerate(['inverse_dynamics', 'robust', 'adaptive', 'robust']):
        (res,) = set_params(client, controller=name)
        assert res.successful, res.reason
        n = len(plant.states)
        probe.wait_for(lambda: len(plant.states) > n + 50, what='states after switch')
        assert law_index(plant) == ['inverse_dynamics', 'robust', 'adaptive'].index(name)
        assert np.all(np.isfinite(latest_torque(plant)))
    labels = plant.states[-1].layout.dim[0].label
    assert labels.startswith('field:law_index,e_az_rad')


def test_unknown_law_and_bad_gains_are_rejected(stack):
    probe, plant, ctl, client = stack
    (res,) = set_params(client, controller='pid')
    assert not res.successful and 'one of: inverse_dynamics, robust, adaptive' in res.reason
    (res,) = set_params(client, robust__ki=[300000.0, 27000.0])
    assert not res.successful and 'Hurwitz' in res.reason
    (res,) = set_params(client, robust__kp=[1.0, 2.0, 3.0])
    assert not res.successful and 'expected 2' in res.reason
    (res,) = set_params(client, robust__epsilon=0.0)
    assert not res.successful and 'epsilon' in res.reason
    (res,) = set_params(client, robust__rho=3.0)
    assert res.successful
    n = len(plant.states)
    probe.wait_for(lambda: len(plant.states) > n + 20, what='states')
    assert law_index(plant) == 1 and ctl.alive()


def test_malformed_messages_are_rejected(stack):
    probe, plant, ctl, client = stack
    bad_ref = Float64MultiArray(data=[0.1, 0.2, 0.3])
    nan_ref = Float64MultiArray(data=[math.nan, 1.0, 0, 0, 0, 0])
    for msg in (bad_ref, nan_ref):
        plant.pub_ref.publish(msg)
    plant.names = ['yaw', 'pitch']  # unknown joints for a while
    time.sleep(0.2)
    plant.names = ['azimuth', 'elevation']
    plant.q = [math.nan, 1.1]
    time.sleep(0.2)
    plant.q = [0.3, 1.1]
    n = len(plant.torques)
    probe.wait_for(lambda: len(plant.torques) > n + 50, what='torques after bad input')
    assert ctl.alive()
    assert all(np.all(np.isfinite(t)) for _, t in plant.torques)
    log = ctl.output()
    assert 'rejected reference' in log and 'rejected joint state' in log


def test_state_watchdog_publishes_zero_torque_and_resumes(stack):
    probe, plant, ctl, client = stack
    plant.pub_ref.publish(Float64MultiArray(data=[0.5, 1.0, 0, 0, 0, 0]))
    time.sleep(0.2)
    assert np.any(np.abs(latest_torque(plant)) > 1e-3)
    plant.paused = True
    t_pause = time.monotonic()
    probe.wait_for(lambda: np.all(latest_torque(plant) == 0.0), timeout=2.0, what='zero torque')
    assert plant.torques[-1][0] - t_pause < 0.5
    plant.paused = False
    probe.wait_for(lambda: np.any(latest_torque(plant) != 0.0), timeout=5.0, what='resume')
    assert 'no joint state' in ctl.output()


@pytest.mark.parametrize('executor', ['events', 'single_threaded'])
def test_controller_runs_and_stops_cleanly_with_either_executor(executor):
    """Both executors of ``GIMBAL_EXECUTOR`` answer states and stop with exit code 0."""
    probe = Probe()
    plant = FakePlant(probe)
    ctl = NodeProcess('gimbal_control', 'gimbal_controller_node', params_file=CONFIG,
                      env={'GIMBAL_EXECUTOR': executor})
    try:
        probe.wait_for(lambda: len(plant.torques) > 100, timeout=30, what='torques')
        assert np.all(np.isfinite(latest_torque(plant)))
    finally:
        plant.stop()
        rc = ctl.stop()
        probe.close()
    assert rc == 0, ctl.output()


def test_unknown_executor_is_refused_with_the_choices():
    ctl = NodeProcess('gimbal_control', 'gimbal_controller_node', params_file=CONFIG,
                      env={'GIMBAL_EXECUTOR': 'turbo'})
    rc = ctl.proc.wait(20)
    out = ctl.output()
    ctl.stop()
    assert rc == 2, out
    assert "GIMBAL_EXECUTOR='turbo' is not one of ('events', 'single_threaded')" in out


def test_describe_names_the_built_in_defaults(stack):
    """What `ros2 param describe /gimbal_controller robust.kp` shows."""
    from rcl_interfaces.srv import DescribeParameters
    probe, plant, ctl, client = stack
    describe = probe.node.create_client(DescribeParameters,
                                        '/gimbal_controller/describe_parameters')
    assert describe.wait_for_service(timeout_sec=20.0)
    future = describe.call_async(DescribeParameters.Request(names=['robust.kp', 'adaptive.km']))
    probe.wait_for(future.done, timeout=10.0, what='describe_parameters')
    for d in future.result().descriptors:
        assert "built-in default: the paper's section 6 value" in d.description, d.description
