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
        if not (math.isfinite(self.velocity_filter_tau_s) and self.velocity_filter_tau_s >= 0):
            raise EncoderConfigError('encoder.velocity_filter_tau_s must be finite and >= 0, got '
                                     f'{self.velocity_filter_tau_s}')

    @property
    def lsb_rad(self) -> float:
        """One count (rad); 0 for the ideal encoder."""
        return 2.0 * math.pi / 2 ** self.resolution_bits if self.resolution_bits else 0.0


class Encoder:
    """Stateful encoder of both joints: :meth:`measure` once per sample, in time order."""

    def __init__(self, cfg: EncoderConfig):
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        self._q_prev = None
        self._v = np.zeros(2)

    def measure(self, q_rad, qd_rad_s, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Measured ``(angles rad, rates rad/s)`` for the true ones; ``dt_s`` since the last call.

        Raises
        ------
        ValueError
            For ``dt_s <= 0`` after the first sample (the estimator needs time to move forward).
        """
        q, qd = np.asarray(q_rad, dtype=float), np.asarray(qd_rad_s, dtype=float)
        lsb = self.cfg.lsb_rad
        if not lsb:
            return q.copy(), qd.copy()
        qm = np.round(q / lsb) * lsb
        if self._q_prev is None:
            self._v = qd.copy()
        else:
            if not dt_s > 0:
                raise ValueError(f'encoder: dt_s must be > 0, got {dt_s}')
            raw = (qm - self._q_prev) / dt_s
            self._v = self._v + dt_s / (self.cfg.velocity_filter_tau_s + dt_s) * (raw - self._v)
        self._q_prev = qm
        return qm, self._v.copy()
