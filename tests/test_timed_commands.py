"""Scheduled commands of the outer loop (ROS-free): a command scheduled for ``t`` acts at the
first IMU sample at or after ``t``, exactly as the same command applied at that sample, however
early it was handed in; what cannot be scheduled is rejected at once with the reason."""
import math

import numpy as np
import pytest

from los_stabilizer.outer_loop import MAX_SCHEDULED, SCHEDULED_COMMANDS, TargetError
from los_stabilizer.parameters import STABILIZER_SCHEMA, make_outer_loop

LIMITS = ((-2 * math.pi, 2 * math.pi), (0.0, 2.9))
DT = 1e-3
Q0 = np.array([0.2, 1.0])


def _loop(**values):
    loop = make_outer_loop(dict(STABILIZER_SCHEMA.defaults, **values), LIMITS)
    return loop


def _run(loop, n, before_step=None):
    """Initialize at t = 0 and step ``n`` samples on a static base; ``before_step(loop, t)``
    runs before each step. Returns the references (n, 6)."""
    rot = np.eye(3)
    loop.initialize(0.0, Q0, rot)
    out = []
    for k in range(n):
        t = k * DT
        if before_step is not None:
            before_step(loop, t)
        q, qd, qdd = loop.step(t, rot, np.zeros(3))
        out.append(np.concatenate([q, qd, qdd]))
    return np.array(out)


@pytest.mark.parametrize('command, target', [('joint_target', (0.6, 1.3)),
                                             ('los_target', (-0.4, 0.9))])
def test_a_scheduled_target_acts_at_its_sample_as_if_applied_there(command, target):
    # Scheduled before the loop even started, for a time between two samples (0.1005 s): it
    # acts at the sample of 0.101 s, as the same command applied just before that sample.
    early = _loop()
    early.schedule(0.1005, command, target)
    ref_scheduled = _run(early, 400)

    def at_101(loop, t):
        if abs(t - 0.101) < 1e-12:
            loop.apply(t, command, target)

    ref_applied = _run(_loop(), 400, at_101)
    np.testing.assert_array_equal(ref_scheduled, ref_applied)
    # Held until then, moving after.
    np.testing.assert_allclose(ref_scheduled[:101, :2], np.tile(Q0, (101, 1)), atol=1e-12)
    assert np.abs(ref_scheduled[101:, 2:4]).max() > 0.01
    assert early.scheduled == [] and len(early.command_events) == 1
    ev = early.command_events[0]
    assert (ev.t_s, ev.t_apply_s, ev.command, ev.error) == (0.101, 0.1005, command, '')
    assert ev.result > 0.5   # the slew's duration (s)


def test_a_stamp_on_a_sample_acts_on_that_sample():
    """A stamp of 11 ms in ns (11_000_000 * 1e-9) against the step time 11 * 1 ms, smaller in
    floating point: that sample, not the next."""
    loop = _loop()
    stamp = 11_000_000 * 1e-9
    assert 11 * DT < stamp   # the floating-point case the tolerance is for
    loop.schedule(stamp, 'joint_target', (0.6, 1.3))
    _run(loop, 15)
    assert loop.command_events[0].t_s == 11 * DT


def test_equal_times_keep_their_order_and_later_times_wait():
    loop = _loop()
    loop.schedule(0.05, 'joint_target', (0.9, 1.1))
    loop.schedule(0.02, 'joint_target', (0.3, 1.0))
    loop.schedule(0.02, 'joint_target', (0.6, 1.3))   # after the first of 0.02 s
    assert [t for t, _, _ in loop.scheduled] == [0.02, 0.02, 0.05]
    _run(loop, 30)
    assert [ev.args[0] for ev in loop.command_events] == [(0.3, 1.0), (0.6, 1.3)]
    assert loop.scheduled == [(0.05, 'joint_target', ((0.9, 1.1),))]
    np.testing.assert_allclose(loop.slew.sample(100.0)[0], (0.6, 1.3), atol=1e-12)  # the goal


@pytest.mark.parametrize('args, reason', [
    ((0.1, 'joint_target', (0.1, 3.5)), 'outside the limits'),
    ((0.1, 'los_target', (math.nan, 1.0)), 'finite'),
    ((math.inf, 'joint_target', (0.1, 1.0)), 'must be finite'),
    ((0.1, 'fly_away'), 'command must be one of'),
])
def test_what_cannot_be_scheduled_is_rejected_now(args, reason):
    loop = _loop()
    with pytest.raises(TargetError, match=reason):
        loop.schedule(*args)
    assert loop.scheduled == []


def test_the_queue_is_bounded():
    loop = _loop()
    for k in range(MAX_SCHEDULED):
        loop.schedule(1.0 + k, 'joint_target', (0.1, 1.0))
    with pytest.raises(TargetError, match='already scheduled'):
        loop.schedule(0.5, 'joint_target', (0.1, 1.0))
    assert len(loop.scheduled) == MAX_SCHEDULED


def test_a_manager_command_rejected_when_due_is_reported_and_the_target_kept():
    loop = _loop()
    # A partly-NaN quaternion: only the gimbal manager can judge it, when it is due.
    loop.schedule(0.01, 'attitude_target', (0.0, math.nan, 0.0, 1.0), 'world', tag='test')
    ref = _run(loop, 30)
    (ev,) = loop.command_events
    assert ev.tag == 'test' and ev.t_s == 0.01 and ev.result is None
    assert 'NaN' in ev.error, ev.error
    np.testing.assert_allclose(ref[:, :2], np.tile(Q0, (30, 1)), atol=1e-12)   # still held


def test_a_scheduled_manager_command_acts_on_its_sample():
    loop = _loop()
    loop.schedule(0.05, 'rate_command', (math.nan, 0.0, 0.2), 'world')
    ref = _run(loop, 100)
    assert loop.mode == 'pointing' and loop.command_events[0].error == ''
    np.testing.assert_allclose(ref[:50, :2], np.tile(Q0, (50, 1)), atol=1e-12)
    assert abs(ref[-1, 0] - Q0[0]) > 1e-4     # panning after 0.05 s


def test_a_restarted_stream_drops_what_was_scheduled():
    loop = _loop()
    loop.schedule(5.0, 'joint_target', (0.6, 1.3), tag='x')
    _run(loop, 3)
    loop.resynchronize()
    assert loop.scheduled == []
    (ev,) = loop.command_events
    assert 'restarted' in ev.error and math.isnan(ev.t_s) and ev.tag == 'x'


def test_every_schedulable_command_is_applied_by_apply():
    assert set(SCHEDULED_COMMANDS) >= {'joint_target', 'los_target', 'rate_command',
                                       'attitude_target', 'roi', 'pose', 'set_axis_modes'}
    loop = _loop()
    _run(loop, 2)
    with pytest.raises(TargetError, match='command must be one of'):
        loop.apply(0.002, 'fly_away')
