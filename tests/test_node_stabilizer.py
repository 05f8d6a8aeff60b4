"""los_stabilizer over DDS: joint and LOS targets, re-targeting mid-slew, rejected targets."""
import contextlib
import math
import time

import numpy as np
import pytest
from sensor_msgs.msg import Imu, JointState
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from dds import RELIABLE, NodeProcess, PacedSource, Probe
from gimbal_ros.messages import s_to_stamp

pytestmark = [pytest.mark.dds, pytest.mark.slow]


class FakeGimbal(PacedSource):
    """Static base IMU and joint states that follow the reference (an ideal inner loop)."""

    def __init__(self, probe, q0=(0.2, 1.0), rates_only=False):
        super().__init__(0.001)
        node = probe.node
        self.rates_only = rates_only  # an IMU without orientation (REP 145: covariance[0] -1)
        self.q = list(q0)
        self.refs = []
        self.pub_js = node.create_publisher(JointState, '/gimbal/joint_states', RELIABLE)
        self.pub_imu = node.create_publisher(Imu, '/gimbal/base_imu', RELIABLE)
        self.pub_joint_target = node.create_publisher(Float64MultiArray, '/gimbal/joint_target',
                                                      RELIABLE)
        self.pub_los_target = node.create_publisher(Float64MultiArray, '/los/target', RELIABLE)
        deep = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
        node.create_subscription(Float64MultiArray, '/gimbal/joint_reference', self.on_ref, deep)
        self.t = 0.0
        self.start()

    def on_ref(self, msg):
        self.refs.append((time.monotonic(), np.array(msg.data)))
        self.q = list(msg.data[:2])

    def tick(self):
        self.t += 0.001
        js = JointState(name=['azimuth', 'elevation'], position=list(self.q),
                        velocity=[0.0, 0.0])
        s_to_stamp(self.t, js.header.stamp)
        imu = Imu()
        s_to_stamp(self.t, imu.header.stamp)
        if self.rates_only:
            imu.orientation.w = 0.0
            imu.orientation_covariance[0] = -1.0
            imu.linear_acceleration.z = 9.80665
        else:
            imu.orientation.w = 1.0
        self.pub_js.publish(js)
        self.pub_imu.publish(imu)


#: Slew limits of the rig's stabilizer: slews that settle within the tests' waits.
FAST_SLEWS = {'trajectory.max_velocity_rad_s': 2.0, 'trajectory.max_acceleration_rad_s2': 4.0}


@contextlib.contextmanager
def running_rig(params=None, wait_for_references=True):
    """A probe, a :class:`FakeGimbal` and a stabilizer with ``params``; once the body is done
    (or has failed), all three are stopped, and the node must have exited cleanly."""
    probe = Probe()
    gimbal = FakeGimbal(probe)
    node = NodeProcess('los_stabilizer', 'los_stabilizer_node', params)
    try:
        if wait_for_references:
            probe.wait_for(lambda: len(gimbal.refs) > 50, timeout=20, what='references')
        yield probe, gimbal, node
    finally:
        gimbal.stop()
        rc = node.stop()
        probe.close()
    assert rc == 0, node.output()


@pytest.fixture()
def rig():
    with running_rig(FAST_SLEWS) as parts:
        yield parts


def wait_settled(probe, gimbal, goal, tol=1e-6, timeout=10.0):
    probe.wait_for(lambda: np.allclose(gimbal.refs[-1][1][:2], goal, atol=tol) and
                   np.allclose(gimbal.refs[-1][1][2:], 0.0, atol=1e-9), timeout=timeout,
                   what=f'reference settled at {goal}')


def test_holds_current_los_then_slews_to_joint_target(rig):
    probe, gimbal, node = rig
    np.testing.assert_allclose(gimbal.refs[-1][1][:2], [0.2, 1.0], atol=1e-9)
    assert gimbal.refs[-1][1].shape == (6,)
    gimbal.pub_joint_target.publish(Float64MultiArray(data=[0.6, 1.3]))
    wait_settled(probe, gimbal, [0.6, 1.3])


def test_los_target_on_static_base(rig):
    probe, gimbal, node = rig
    gimbal.pub_los_target.publish(Float64MultiArray(data=[-0.4, 0.9]))
    wait_settled(probe, gimbal, [-0.4, 0.9], tol=1e-9)


def test_retarget_mid_slew_is_continuous(rig):
    probe, gimbal, node = rig
    gimbal.pub_joint_target.publish(Float64MultiArray(data=[1.5, 1.6]))
    time.sleep(0.4)  # mid-slew
    n = len(gimbal.refs)
    gimbal.pub_joint_target.publish(Float64MultiArray(data=[-0.5, 0.7]))
    wait_settled(probe, gimbal, [-0.5, 0.7])
    refs = np.array([r for _, r in gimbal.refs[n - 200:]])
    steps = np.abs(np.diff(refs, axis=0))
    # IMU samples are 1 ms apart, so position moves <= v_max dt and velocity <= a_max dt per
    # reference; a sample dropped by a 1 kHz queue doubles one step, so allow 3 samples' worth.
    # A restart of the profile (the bug this guards against) would jump by up to 2 rad/s.
    assert steps[:, :2].max() <= 2.0 * 1e-3 * 3
    assert steps[:, 2:4].max() <= 4.0 * 1e-3 * 3
    assert 'joint target [-0.5, 0.7]' in node.output()


@pytest.mark.parametrize('data, reason', [([0.1], 'expected 2'), ([math.nan, 1.0], 'finite'),
                                          ([0.1, 3.5], 'outside the limits')])
def test_rejected_targets_keep_the_current_one(rig, data, reason):
    probe, gimbal, node = rig
    gimbal.pub_joint_target.publish(Float64MultiArray(data=[0.5, 1.2]))
    wait_settled(probe, gimbal, [0.5, 1.2])
    gimbal.pub_joint_target.publish(Float64MultiArray(data=data))
    gimbal.pub_los_target.publish(Float64MultiArray(data=data))
    time.sleep(0.3)
    np.testing.assert_allclose(gimbal.refs[-1][1][:2], [0.5, 1.2], atol=1e-9)
    assert node.alive()
    assert reason in node.output()


def test_inputs_wait_until_the_reference_reaches_every_reader():
    """min_reference_subscribers: the stabilizer takes no joint state or IMU sample (so
    publishes no reference) until that many readers are matched, and then its first reference
    reaches all of them (a reference 0 lost to a late-matched controller stalled lockstep)."""
    second = []
    with running_rig({'min_reference_subscribers': 2}, wait_for_references=False) as (
            probe, gimbal, node):
        # The gate repeats what it waits for every 5 s: wait for the line that has the fake
        # gimbal's reader matched (a loaded machine matches it after the first line).
        probe.wait_for(lambda: '/gimbal/joint_reference (have 1 of 2)' in node.output(),
                       timeout=30, what='the gate to say it has one reader of two')
        assert gimbal.refs == [], 'a reference went out with one reader of the two'
        deep = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
        probe.node.create_subscription(Float64MultiArray, '/gimbal/joint_reference',
                                       lambda m: second.append(np.array(m.data)), deep)
        probe.wait_for(lambda: len(gimbal.refs) > 20 and len(second) > 20, timeout=20,
                       what='references to both readers')
        np.testing.assert_array_equal(second[0], gimbal.refs[0][1])
        assert 'holding the current LOS' in node.output()


def test_attitude_estimate_takes_an_imu_without_orientation():
    """attitude.source estimate: IMU messages with no orientation (a zero quaternion,
    orientation_covariance[0] = -1) and gravity on the accelerometer drive the loop; with the
    IMU's attitude (the default) the same messages are rejected with the reason."""
    probe = Probe()
    gimbal = FakeGimbal(probe, rates_only=True)
    estimate = NodeProcess('los_stabilizer', 'los_stabilizer_node',
                           {'attitude.source': 'estimate'})
    try:
        probe.wait_for(lambda: len(gimbal.refs) > 50, timeout=20, what='references')
        # Level base, no rates: the loop holds where the joints point.
        np.testing.assert_allclose(gimbal.refs[-1][1][:2], [0.2, 1.0], atol=1e-9)
    finally:
        rc = estimate.stop()
    assert rc == 0, estimate.output()
    n = len(gimbal.refs)
    default = NodeProcess('los_stabilizer', 'los_stabilizer_node')
    try:
        probe.wait_for(lambda: 'rejected IMU sample' in default.output(), timeout=20,
                       what='the rejection')
        assert len(gimbal.refs) == n, 'the IMU-attitude node used a sample without orientation'
    finally:
        gimbal.stop()
        rc = default.stop()
        probe.close()
    assert rc == 0, default.output()


def _timed(az, el, stamp_s):
    from gimbal_ros.messages import TIMED_TARGET_LAYOUT
    return Float64MultiArray(layout=TIMED_TARGET_LAYOUT, data=[az, el, stamp_s])


def test_timed_targets_need_their_label_and_at_stamp(rig):
    """On arrival (the default) a timed target [az, el, stamp_s] is rejected with the reason, and
    so are 3 values without the layout label; the current target stays."""
    probe, gimbal, node = rig
    gimbal.pub_joint_target.publish(Float64MultiArray(data=[0.5, 1.2, 3.0]))
    gimbal.pub_los_target.publish(_timed(0.5, 1.2, gimbal.t + 0.1))
    probe.wait_for(lambda: 'needs command_timing at_stamp' in node.output(), timeout=10,
                   what='the rejection')
    assert "3 values need the layout label 'field:azimuth,elevation,stamp_s'" in node.output()
    time.sleep(0.2)
    np.testing.assert_allclose(gimbal.refs[-1][1][:2], [0.2, 1.0], atol=1e-9)
    assert node.alive()


def test_at_stamp_a_target_acts_at_its_stamp_and_a_far_one_is_rejected():
    with running_rig({'command_timing': 'at_stamp', 'command_max_lead_s': 2.0,
                      **FAST_SLEWS}) as (probe, gimbal, node):
        gimbal.pub_joint_target.publish(_timed(0.6, 1.3, gimbal.t + 5.0))
        probe.wait_for(lambda: 'ahead of the loop' in node.output(), timeout=10,
                       what='the far stamp rejected')
        stamp = round(gimbal.t + 0.5, 3) + 0.0004      # between two samples
        gimbal.pub_joint_target.publish(_timed(0.6, 1.3, stamp))
        probe.wait_for(lambda: f'scheduled for t={stamp:.6f} s' in node.output(), timeout=10,
                       what='the target scheduled')
        n_scheduled = len(gimbal.refs)
        wait_settled(probe, gimbal, [0.6, 1.3])
        out = node.output()
        # Acted at the first sample at or after the stamp (1 ms samples), not on arrival.
        line = next(s for s in out.splitlines() if 'joint target [0.6, 1.3] rad at t=' in s)
        t_acted = float(line.split('at t=')[1].split()[0])
        assert stamp <= t_acted <= stamp + 1.0011e-3, line
        # Held until then: the references just after scheduling still hold the start.
        np.testing.assert_allclose(gimbal.refs[n_scheduled][1][:2], [0.2, 1.0], atol=1e-9)
        assert 'late so far' not in out
        # A stamp in the past acts on arrival, counted late.
        gimbal.pub_joint_target.publish(_timed(0.4, 1.1, gimbal.t - 1.0))
        wait_settled(probe, gimbal, [0.4, 1.1])
        assert '(1 late so far)' in node.output()


def test_at_stamp_a_zero_stamp_before_the_first_sample_acts_at_that_sample():
    """A command at time 0 (a zero stamp), delivered before any IMU sample: before, it was
    rejected ("no IMU sample yet"); it waits for the first sample and acts there."""
    probe = Probe()
    pub = probe.node.create_publisher(Float64MultiArray, '/gimbal/joint_target', RELIABLE)
    node = NodeProcess('los_stabilizer', 'los_stabilizer_node', {'command_timing': 'at_stamp'})
    gimbal = None
    try:
        probe.wait_for(lambda: pub.get_subscription_count() >= 1, timeout=20,
                       what='the stabilizer subscribed')
        pub.publish(_timed(0.6, 1.3, 0.0))
        probe.wait_for(lambda: 'scheduled for t=0.000000 s' in node.output(), timeout=10,
                       what='the target scheduled')
        gimbal = FakeGimbal(probe)
        probe.wait_for(lambda: gimbal.refs, timeout=20, what='references')
        wait_settled(probe, gimbal, [0.6, 1.3])
        out = node.output()
        line = next(s for s in out.splitlines() if 'joint target [0.6, 1.3] rad at t=' in s)
        # At the first sample the node took (the fake gimbal's first ones go out before its
        # topics match): the first reference it sent already accelerates into the slew.
        assert float(line.split('at t=')[1].split()[0]) < 0.5, line
        assert np.all(np.abs(gimbal.refs[0][1][4:6]) > 0.1), gimbal.refs[0]
        assert 'no IMU sample yet' not in out and 'late so far' not in out
    finally:
        if gimbal is not None:
            gimbal.stop()
        rc = node.stop()
        probe.close()
    assert rc == 0, node.output()
