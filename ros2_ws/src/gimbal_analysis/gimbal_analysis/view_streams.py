"""The ROS-free part of the live view (:mod:`gimbal_analysis.view_node`): wall-time decimation
of the 1 kHz streams, the pairing of joint states with the base sample of their stamp, and the
geometry of the LOS and target rays.
"""
from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np
from scipy.spatial.transform import Rotation

from gimbal_model.kinematics import los_vector

#: The live view's channel of the LOS and target rays (``foxglove.SceneUpdate``).
RAYS_TOPIC = '/gimbal_view/rays'
#: The unit vector of the arrows' shafts (Foxglove's ArrowPrimitive points along +x).
ARROW_AXIS = np.array([1.0, 0.0, 0.0])


class WallDecimator:
    """Passes at most ``rate_hz`` messages a second of a faster stream, by wall time.

    A message is due when the wall time reaches the next slot; the next slot is one period after
    the later of the slot just taken and ``catch_up`` periods before now. On a steady faster
    stream the output rate is exactly ``rate_hz`` (slots do not drift with the arrival jitter);
    after a stall (a busy core, a burst of queued messages) the slots missed are made up, at
    most ``catch_up`` of them, so the rate over any window of a few periods holds and a burst
    never floods the socket.

    Parameters
    ----------
    rate_hz : float
        Most messages a second (> 0).
    catch_up : int
        Most missed slots made up after a stall (>= 1).
    """

    def __init__(self, rate_hz: float, catch_up: int = 5):
        if catch_up < 1:
            raise ValueError(f'catch_up must be >= 1, not {catch_up}')
        self.catch_up = int(catch_up)
        self.set_rate(rate_hz)
        self.next_s = None

    def set_rate(self, rate_hz: float) -> None:
        """Change the rate (> 0, finite); the next slot is kept."""
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f'decimation rate must be > 0 Hz, not {rate_hz}')
        self.period_s = 1.0 / rate_hz

    def due(self, now_s: float) -> bool:
        """Whether the message arriving at wall time ``now_s`` (s, monotonic) is passed."""
        if self.next_s is not None and now_s < self.next_s:
            return False
        base = now_s if self.next_s is None else \
            max(self.next_s, now_s - self.catch_up * self.period_s)
        self.next_s = base + self.period_s
        return True


class StampPairing:
    """Pairs a joint state with the base sample of its stamp, whichever arrives first.

    :meth:`state` offers a joint state (its stamp, and a payload); :meth:`base` a base sample.
    Each returns the ``(payload, base raw)`` pairs now complete: a state whose base sample is
    here pairs at once; otherwise it waits (one state at a time: a newer one replaces it) for
    a base sample of its stamp, or pairs with the first later one if that sample was dropped
    (best-effort subscriptions drop under load). The last ``keep`` base samples are kept.
    """

    def __init__(self, keep: int = 256):
        self.keep = keep
        self.bases = OrderedDict()  # stamp ns -> raw
        self.pending = None  # (stamp ns, payload)
        self.exact = self.later = 0

    def state(self, stamp_ns: int, payload) -> list:
        """Offer a joint state of stamp ``stamp_ns``; returns the pairs now complete."""
        raw = self.bases.get(stamp_ns)
        if raw is not None:
            self.exact += 1
            return [(payload, raw)]
        self.pending = (stamp_ns, payload)
        return []

    def base(self, stamp_ns: int, raw: bytes) -> list:
        """Offer a base sample of stamp ``stamp_ns``; returns the pairs now complete."""
        self.bases[stamp_ns] = raw
        while len(self.bases) > self.keep:
            self.bases.popitem(last=False)
        if self.pending is None or stamp_ns < self.pending[0]:
            return []
        if stamp_ns == self.pending[0]:
            self.exact += 1
        else:
            self.later += 1
        payload, self.pending = self.pending[1], None
        return [(payload, raw)]


def arrow_orientation_xyzw(direction) -> tuple[float, float, float, float]:
    """The quaternion ``(x, y, z, w)`` that turns :data:`ARROW_AXIS` onto ``direction`` (any
    positive length), by the shortest rotation (scipy's ``align_vectors``).

    Raises
    ------
    ValueError
        ``direction`` is not a finite non-zero 3-vector.
    """
    d = np.asarray(direction, dtype=float).reshape(3)
    norm = float(np.linalg.norm(d))
    if not (math.isfinite(norm) and norm > 0):
        raise ValueError(f'a ray needs a finite non-zero direction, not {d.tolist()}')
    d = d / norm
    if d @ ARROW_AXIS < -1.0 + 1e-12:  # antiparallel: align_vectors' rotation is not unique
        return (0.0, 0.0, 1.0, 0.0)
    rot, _ = Rotation.align_vectors(d[None, :], ARROW_AXIS[None, :])
    return tuple(float(v) for v in rot.as_quat())


def target_direction_world(target_azimuth_rad: float, target_polar_rad: float) -> np.ndarray:
    """The world-frame unit vector of a LOS target given as ``/los/error`` gives it (azimuth,
    polar angle from the world z axis): ``[cos az sin p, sin az sin p, cos p]``, the form of
    eq. (1)'s LOS vector."""
    return los_vector((target_azimuth_rad, target_polar_rad))
