"""The stabilizer's gimbal-manager interfaces over DDS, on the ideal inner loop of
test_node_stabilizer's FakeGimbal (static base, identity attitude: world = base frame): a rate
command integrates to the LOS it should and decays when stale, command loss goes to the
configured pose, the neutral and retract services, attitude targets with the roll reported,
/gimbal/status, and malformed commands rejected with the reason, nothing else disturbed."""
import math
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, QuaternionStamped, Vector3Stamped
from std_srvs.srv import Trigger

from dds import RELIABLE, NodeProcess, Probe
from los_stabilizer.pointing import los_attitude_xyzw
from test_node_stabilizer import FakeGimbal

pytestmark = [pytest.mark.dds, pytest.mark.slow]
NAN = math.nan


class Manager:
    """Publishers and a status reader for the manager's interfaces."""

    def __init__(self, probe):
        node = probe.node
        self.probe = probe
        self.rate = node.create_publisher(Vector3Stamped, '/gimbal/rate_command', RELIABLE)
        self.attitude = node.create_publisher(QuaternionStamped, '/gimbal/attitude_target',
                                              RELIABLE)
        self.roi = node.create_publisher(PointStamped, '/gimbal/roi', RELIABLE)
        self.status = []
        node.create_subscription(DiagnosticArray, '/gimbal/status',
                                 lambda m: self.status.append(
                                     {kv.key: kv.value for kv in m.status[0].values}), RELIABLE)
        self.clients = {w: node.create_client(Trigger, f'/gimbal/{w}')
                        for w in ('neutral', 'retract')}

    def send_rate(self, xyz, frame='world'):
        msg = Vector3Stamped()
        msg.header.frame_id = frame
        msg.vector.x, msg.vector.y, msg.vector.z = xyz
        self.rate.publish(msg)

    def send_attitude(self, xyzw, frame='world'):
        msg = QuaternionStamped()
        msg.header.frame_id = frame
        q = msg.quaternion
        q.x, q.y, q.z, q.w = xyzw
        self.attitude.publish(msg)

    def call(self, which):
        client = self.clients[which]
        assert client.wait_for_service(timeout_sec=20.0)
        future = client.call_async(Trigger.Request())
        self.probe.wait_for(future.done, 20.0, f'/gimbal/{which}')
        return future.result()

    def wait_status(self, **want):
        self.probe.wait_for(lambda: self.status and all(
            self.status[-1].get(k) == v for k, v in want.items()), 10.0, f'status {want}')


def los_quaternion(az, polar, roll=0.0):
    """xyzw of a LOS frame along ``(az, polar)``, y horizontal left, rolled by ``roll``."""
    return los_attitude_xyzw(az, polar, roll)


def settled(probe, gimbal, goal=None, tol=1e-6, timeout=15.0):
    """Wait until the references stop moving (and reach ``goal`` if given); the last q."""
    def still():
        if len(gimbal.refs) < 300:
            return False
        recent = np.array([r for _, r in gimbal.refs[-200:]])
        if np.ptp(recent[:, :2], axis=0).max() > 1e-9:
            return False
        return goal is None or np.allclose(recent[-1, :2], goal, atol=tol)
    probe.wait_for(still, timeout, f'references settled at {goal}')
    return np.array(gimbal.refs[-1][1][:2])


def moved(probe, gimbal, q, timeout=10.0):
    """Wait until the reference leaves ``q`` (a command has reached the node)."""
    probe.wait_for(lambda: not np.allclose(gimbal.refs[-1][1][:2], q, atol=1e-7), timeout,
                   'the LOS to move')


def start(params=None):
    probe = Probe('manager_probe')
    gimbal = FakeGimbal(probe)
    node = NodeProcess('los_stabilizer', 'los_stabilizer_node', params or {})
    probe.wait_for(lambda: len(gimbal.refs) > 50, timeout=30, what='references')
    return probe, gimbal, node


@pytest.fixture()
def rig():
    probe, gimbal, node = start()
    yield probe, gimbal, node, Manager(probe)
    gimbal.stop()
    rc = node.stop()
    probe.close()
    assert rc == 0, node.output()


def test_a_rate_command_integrates_then_decays_when_stale(rig):
    """One command of 0.2 rad/s pan, never refreshed: the LOS pans 0.2 x 0.5 s (the timeout;
    the ramp down at the acceleration limit gains what the ramp up lost), then stops."""
    probe, gimbal, node, mgr = rig
    q0 = settled(probe, gimbal)
    mgr.send_rate((NAN, NAN, 0.2), 'world')
    moved(probe, gimbal, q0)
    q1 = settled(probe, gimbal)
    assert q1[0] - q0[0] == pytest.approx(0.1, abs=1e-3)
    assert q1[1] == pytest.approx(q0[1], abs=1e-9)
    mgr.wait_status(mode='rate', yaw='lock', pitch='lock', source='/gimbal/rate_command')
    mgr.send_rate((NAN, 0.1, NAN), 'base_link')  # tilt down, vehicle frame
    moved(probe, gimbal, q1)
    q2 = settled(probe, gimbal)
    assert q2[1] - q1[1] == pytest.approx(0.05, abs=1e-3)
    mgr.wait_status(mode='rate', yaw='follow', pitch='lock')


def test_attitude_target_and_the_roll_it_cannot_make(rig):
    probe, gimbal, node, mgr = rig
    mgr.send_attitude(los_quaternion(0.7, 1.4), 'world')
    settled(probe, gimbal, [0.7, 1.4], tol=1e-6)
    mgr.send_attitude(los_quaternion(-0.3, 1.1, roll=0.25), 'world')
    settled(probe, gimbal, [-0.3, 1.1], tol=1e-6)
    mgr.wait_status(mode='attitude', roll_not_achieved_rad='0.25')
    assert 'roll 0.2500 rad about the LOS not achieved' in node.output()


def test_neutral_and_retract_services(rig):
    probe, gimbal, node, mgr = rig
    res = mgr.call('retract')
    assert res.success and 'retract pose [0.0, 0.15]' in res.message
    settled(probe, gimbal, [0.0, 0.15])
    mgr.wait_status(mode='retract', frame='body', yaw='follow', pitch='follow',
                    source='/gimbal/retract')
    assert mgr.call('neutral').success
    settled(probe, gimbal, [0.0, math.pi / 2])


def test_malformed_commands_are_rejected_with_the_reason_and_change_nothing(rig):
    probe, gimbal, node, mgr = rig
    mgr.send_attitude(los_quaternion(0.5, 1.2), 'world')
    q = settled(probe, gimbal, [0.5, 1.2])
    mgr.send_attitude((NAN, 0.0, 0.0, 1.0))
    mgr.send_attitude((0.0, 0.0, 0.0, 2.0))
    mgr.send_attitude(los_quaternion(0.1, 1.0), 'map')
    mgr.send_rate((0.0, 0.0, math.inf))
    mgr.send_rate((0.0, 0.0, 50.0))
    point = PointStamped()
    point.header.frame_id = 'base_link'
    mgr.roi.publish(point)
    time.sleep(0.5)
    out = node.output()
    for reason in ('partly NaN', 'norm 2.000000, not 1', "frame_id 'map'", 'infinite',
                   'above max_rate_rad_s', "frame_id 'base_link', want 'world'"):
        assert reason in out, reason
    np.testing.assert_allclose(settled(probe, gimbal), q, atol=1e-9)
    assert node.alive()
    mgr.wait_status(mode='attitude')


def test_command_loss_goes_to_the_configured_action():
    probe, gimbal, node = start({'pointing.command_loss_timeout_s': 0.3,
                                 'pointing.command_loss_action': 'neutral'})
    try:
        mgr = Manager(probe)
        settled(probe, gimbal)
        mgr.send_rate((NAN, NAN, 0.2), 'world')
        moved(probe, gimbal, gimbal.refs[-1][1][:2])
        settled(probe, gimbal, [0.0, math.pi / 2], timeout=20.0)
        mgr.wait_status(mode='neutral')
    finally:
        gimbal.stop()
        rc = node.stop()
        probe.close()
    assert rc == 0, node.output()
