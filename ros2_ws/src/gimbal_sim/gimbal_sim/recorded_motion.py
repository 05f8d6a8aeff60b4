"""A recorded base motion (``base_motion.profile: recorded``): a bag's attitude record resampled
to the simulator's integrator instants, with consistent rate and angular acceleration.

The record is a ``sensor_msgs/Imu``-typed topic of a rosbag2 bag (default ``/sim/base_truth``,
what this stack records; any flight log converted to a bag): the orientation ``R_WB`` of each
message (by its header stamp, shifted to start at 0), its ``angular_velocity`` unused (the rate
comes from the attitude, so the three agree), and its ``linear_acceleration`` as the specific
force ``f_B`` where the messages carry one (not all zero).

Resampling: scipy's :class:`~scipy.spatial.transform.RotationSpline` (rotation vectors between
the samples cubic in time, rate and angular acceleration continuous; its rate and acceleration
are in the base frame) gives ``R_WB(t)``, ``omega_B(t)``, ``omega_dot_B(t)``; a cubic spline of
``f_B`` gives ``a_W = R_WB f_B + g_W`` (``g_W = [0, 0, -g]``). They are tabulated every
``GRID_S`` (the RK4 stage instants of a 1 kHz, 2-substep simulator), and
:func:`gimbal_sim.base_motion.base_state_kernel` reads the table (linear in between, held at the
record's last attitude at rest after its end).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

#: Table step (s): the RK4 stage instants of ``rate_hz`` 1000 with 2 substeps.
GRID_S = 2.5e-4


class RecordedMotionError(ValueError):
    """A bag that cannot give a base motion (the message says why)."""


def read_record(bag: str, topic: str = '/sim/base_truth'):
    """``(t_s, quaternions_xyzw, specific_force_or_None)`` of ``topic`` in ``bag``; ``t_s``
    from the header stamps, starting at 0.

    Raises
    ------
    RecordedMotionError
        No bag, no such topic, not ``sensor_msgs/msg/Imu``, fewer than 4 samples, stamps not
        increasing, or no orientation (zero quaternions or ``orientation_covariance[0] = -1``).
    """
    from rosbags.highlevel import AnyReader
    path = Path(bag)
    if not (path / 'metadata.yaml').is_file():
        raise RecordedMotionError(f'base_motion.bag {bag!r}: not a rosbag2 folder')
    with AnyReader([path]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            have = sorted({c.topic for c in reader.connections})
            raise RecordedMotionError(f'base_motion.bag {bag!r} has no topic {topic!r} '
                                      f'(it has {have})')
        if conns[0].msgtype != 'sensor_msgs/msg/Imu':
            raise RecordedMotionError(f'base_motion.topic {topic!r} is {conns[0].msgtype}, not '
                                      'sensor_msgs/msg/Imu')
        t, q, f = [], [], []
        for conn, _, raw in reader.messages(connections=conns):
            m = reader.deserialize(raw, conn.msgtype)
            o = m.orientation
            if m.orientation_covariance[0] == -1.0 or (o.x, o.y, o.z, o.w) == (0, 0, 0, 0):
                raise RecordedMotionError(f'base_motion.topic {topic!r}: a message without '
                                          'orientation (the record needs the attitude)')
            t.append(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)
            q.append((o.x, o.y, o.z, o.w))
            a = m.linear_acceleration
            f.append((a.x, a.y, a.z))
    t = np.asarray(t, dtype=float)
    if len(t) < 4:
        raise RecordedMotionError(f'base_motion.topic {topic!r}: {len(t)} samples (>= 4 needed)')
    if np.any(np.diff(t) <= 0):
        raise RecordedMotionError(f'base_motion.topic {topic!r}: stamps not increasing')
    f = np.asarray(f, dtype=float)
    return t - t[0], np.asarray(q, dtype=float), (f if np.any(f) else None)


def tabulate(t_s, quaternions_xyzw, specific_force=None, gravity_m_s2: float = 9.80665,
             grid_s: float = GRID_S):
    """``(R_WB (M, 3, 3), omega_B (M, 3), omega_dot_B (M, 3), a_W (M, 3))`` every ``grid_s``
    over the record (module docstring); ``a_W`` zero without a specific force."""
    from scipy.interpolate import CubicSpline
    from scipy.spatial.transform import Rotation, RotationSpline
    rotations = Rotation.from_quat(quaternions_xyzw)
    spline = RotationSpline(t_s, rotations)
    grid = np.arange(int(np.floor(t_s[-1] / grid_s + 1e-9)) + 1) * grid_s
    rot = spline(grid).as_matrix()
    omega = np.asarray(spline(grid, 1), dtype=float)
    omega_dot = np.asarray(spline(grid, 2), dtype=float)
    accel = np.zeros((len(grid), 3))
    if specific_force is not None:
        f = CubicSpline(t_s, specific_force, axis=0)(grid)
        accel = np.einsum('nij,nj->ni', rot, f) + np.array([0.0, 0.0, -gravity_m_s2])
    return (np.ascontiguousarray(rot), np.ascontiguousarray(omega),
            np.ascontiguousarray(omega_dot), np.ascontiguousarray(accel))
