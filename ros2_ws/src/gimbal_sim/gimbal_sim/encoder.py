"""Joint encoder model: angle quantization and the rate estimated from the quantized angle.

The ideal encoder (``resolution_bits = 0``, the default) passes the true joint angles and rates
through. A real gimbal reads its angles from an incremental or absolute encoder with
``2**bits`` counts per revolution, and its joint rates come from differencing those counts.
This model quantizes each angle to the nearest count (LSB ``2 pi / 2**bits`` rad) and estimates
each rate as the backward difference of the quantized angle through a first-order low-pass:

``v_k = v_{k-1} + dt / (tau + dt) * ((q_m,k - q_m,k-1) / dt - v_{k-1})``,

so the controller sees quantization noise of about ``LSB / sqrt(12)`` rad on the angle and up to
``LSB / dt`` rad/s on the raw rate (softened by ``tau``). The first sample returns the true rate
(the estimator is taken as settled).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gimbal_model.checks import require_positive
from gimbal_model.jit import jitable, kernel


class EncoderConfigError(ValueError):
    """Invalid encoder settings."""


@dataclass(frozen=True)
class EncoderConfig:
    """Encoder settings (the simulator's ``encoder.*`` parameters).

    Attributes
    ----------
    resolution_bits : int
        Counts per revolution ``2**resolution_bits``; 0 = ideal (no quantization, true rates).
    velocity_filter_tau_s : float
        Time constant (s) of the low-pass on the differenced rate; 0 = raw difference.
    """

    resolution_bits: int = 0
    velocity_filter_tau_s: float = 0.002

    def __post_init__(self):
        if not (isinstance(self.resolution_bits, int) and 0 <= self.resolution_bits <= 32):
            raise EncoderConfigError(
                f'encoder.resolution_bits must be an integer in 0..32, got {self.resolution_bits}')
        require_positive(self, ('velocity_filter_tau_s',), EncoderConfigError, allow_zero=True,
                         prefix='encoder.')

    @property
    def lsb_rad(self) -> float:
        """One count (rad); 0 for the ideal encoder."""
        return 2.0 * math.pi / 2 ** self.resolution_bits if self.resolution_bits else 0.0


@jitable
def encoder_kernel(q, qd, dt_s: float, lsb_rad: float, tau_s: float, state) -> tuple:
    """Measured ``(angles, rates)`` of the module docstring's model; ``state = [q_m,prev (2),
    v (2), started]`` advanced in place. ``lsb_rad = 0``: the true angles and rates (the
    arrays given, not copies)."""
    if lsb_rad == 0.0:
        return q, qd
    qm = np.empty(2)
    for i in range(2):
        qm[i] = np.rint(q[i] / lsb_rad) * lsb_rad
    if state[4] == 0.0:
        state[2], state[3] = qd[0], qd[1]
        state[4] = 1.0
    else:
        gain = dt_s / (tau_s + dt_s)
        for i in range(2):
            raw = (qm[i] - state[i]) / dt_s
            state[2 + i] = state[2 + i] + gain * (raw - state[2 + i])
    state[0], state[1] = qm[0], qm[1]
    return qm, np.array([state[2], state[3]])


class Encoder:
    """Stateful encoder of both joints: :meth:`measure` once per sample, in time order
    (:func:`encoder_kernel`)."""

    def __init__(self, cfg: EncoderConfig):
        self.cfg = cfg
        self.state = np.zeros(5)
        self._kernel = kernel(encoder_kernel)

    def reset(self) -> None:
        """Forget the last reading and the rate filter (the next sample starts them again)."""
        self.state[:] = 0.0

    @property
    def kernel_args(self) -> tuple:
        """``(lsb_rad, tau_s, state)``: the arguments of :func:`encoder_kernel` after ``dt``."""
        return float(self.cfg.lsb_rad), float(self.cfg.velocity_filter_tau_s), self.state

    def measure(self, q_rad, qd_rad_s, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Measured ``(angles rad, rates rad/s)`` for the true ones; ``dt_s`` since the last call.

        Raises
        ------
        ValueError
            For ``dt_s <= 0`` after the first sample (the estimator needs time to move forward).
        """
        if self.cfg.lsb_rad and self.state[4] and not dt_s > 0:
            raise ValueError(f'encoder: dt_s must be > 0, got {dt_s}')
        return self._kernel(np.array(q_rad, dtype=float), np.array(qd_rad_s, dtype=float),
                            float(dt_s), *self.kernel_args)
