"""Run metrics on plain arrays (no ROS): tracking, LOS pointing, torque activity, timing."""
from __future__ import annotations

import numpy as np


def rms(x, axis=0):
    """Root mean square along ``axis``."""
    return np.sqrt(np.mean(np.square(x), axis=axis))


def total_variation(x, axis=0):
    """Total variation ``sum |x_k+1 - x_k|`` along ``axis`` (a chattering measure)."""
    return np.sum(np.abs(np.diff(x, axis=axis)), axis=axis)


def high_frequency_rms(x, window: int = 50):
    """RMS of ``x`` minus its centred moving average over ``window`` samples, per column.

    At 1 kHz and ``window = 50`` this keeps roughly the content above 20 Hz: the torque's
    high-frequency activity (chattering), independent of its slow, useful part.
    """
    x = np.asarray(x, dtype=float)
    if len(x) <= window:
        return np.zeros(x.shape[1:])
    kernel = np.ones(window) / window
    smooth = np.column_stack([np.convolve(x[:, i], kernel, mode='same') for i in
                              range(x.shape[1])])
    half = window // 2
    return rms((x - smooth)[half:-half])


def settling_time(t, error_norm, t_command, band):
    """Time from ``t_command`` until ``error_norm`` stays within ``band`` (nan if never)."""
    t, e = np.asarray(t), np.asarray(error_norm)
    after = t >= t_command
    if not np.any(after):
        return float('nan')
    outside = np.where(after & (e > band))[0]
    if len(outside) == 0:
        return 0.0
    last = outside[-1]
    return float('nan') if last + 1 >= len(t) else float(t[last + 1] - t_command)


def error_stats(x) -> dict:
    """RMS, max |.|, p95 |.| (per column for 2-D input)."""
    a = np.abs(np.asarray(x, dtype=float))
    return {'rms': rms(x).tolist() if a.ndim > 1 else float(rms(x)),
            'max': a.max(axis=0).tolist() if a.ndim > 1 else float(a.max()),
            'p95': np.percentile(a, 95, axis=0).tolist() if a.ndim > 1 else
            float(np.percentile(a, 95))}


def los_jitter_rms(error_vectors) -> float:
    """RMS of the LOS error vector about its mean (rad): the stabilization error without the
    constant pointing offset (e.g. an attitude-estimate bias). ``error_vectors``: (n, 3), true
    LOS minus target, unit vectors (small angles)."""
    e = np.asarray(error_vectors, dtype=float)
    d = e - e.mean(axis=0)
    return float(np.sqrt(np.mean(np.sum(d * d, axis=1))))
