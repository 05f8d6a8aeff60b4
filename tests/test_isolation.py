"""Isolation versus frequency (gimbal_loop.isolation): the sinusoid-fit estimator on synthetic
signals of known amplitude and attenuation, and the stepped-sine run against the closed form of
a LOS carried by the base."""
import math

import numpy as np
import pytest

from gimbal_loop.isolation import (IsolationError, run_point, sine_amplitude,
                                   stabilization_ratio)


def test_the_fit_gives_the_amplitude_of_a_sinusoid_with_an_offset():
    t = np.arange(0, 3.0, 1e-3)  # 3 whole periods at 1 Hz
    y = np.column_stack((0.3 * np.cos(2 * math.pi * t + 0.4) + 2.0,
                         0.02 * np.sin(2 * math.pi * t - 1.0),
                         0.05 * np.sin(2 * math.pi * 3 * t)))  # another frequency: rejected
    np.testing.assert_allclose(sine_amplitude(t, y, 1.0), [0.3, 0.02, 0.0], atol=1e-12)


def test_the_ratio_of_a_synthetic_sinusoid_of_known_attenuation():
    """A LOS rate 40 dB below the base rate, phase-shifted and on other axes, with white noise
    at 10 % of its amplitude: -40 dB within 0.1 dB."""
    rng = np.random.default_rng(3)
    t = np.arange(0, 4.0, 1e-3)
    w = 2 * math.pi * 2.0
    base = np.column_stack((np.zeros_like(t), 0.05 * np.sin(w * t), np.zeros_like(t)))
    a = 0.05 * 1e-2
    los = np.column_stack((a * 0.6 * np.sin(w * t + 1.0), np.zeros_like(t),
                           a * 0.8 * np.sin(w * t + 1.0)))
    los += 0.1 * a * rng.standard_normal(los.shape)
    ratio = stabilization_ratio(t, los, base, 2.0)
    assert 20 * math.log10(ratio) == pytest.approx(-40.0, abs=0.1)
    with pytest.raises(IsolationError):
        stabilization_ratio(t, los, np.zeros_like(base), 2.0)


@pytest.mark.slow
@pytest.mark.parametrize('axis, unit', [('pitch', (0.0, 1.0, 0.0)), ('yaw', (0.0, 0.0, 1.0))])
def test_without_stabilization_the_los_moves_with_the_base(axis, unit):
    """Stabilization off at 1 Hz (the servo holds its joints): the LOS turns with the base, so
    its rate is the base rate's part across the LOS, |e_axis x u_B| (u_B the LOS of the
    standard target, az 0.3, polar 1.2, in the base frame): the closed form within 0.15 dB. The
    indirect scheme holds it at least 30 dB below."""
    u = np.array([math.cos(0.3) * math.sin(1.2), math.sin(0.3) * math.sin(1.2), math.cos(1.2)])
    want_db = 20 * math.log10(np.linalg.norm(np.cross(unit, u)))
    off = run_point('robust', 'off', axis, 1.0)
    assert off.ratio_db == pytest.approx(want_db, abs=0.15)
    indirect = run_point('robust', 'indirect', axis, 1.0)
    assert indirect.ratio_db < want_db - 30.0
    assert indirect.saturated_fraction == 0.0


@pytest.mark.slow
@pytest.mark.parametrize('law', ['robust', 'adaptive'])
def test_hybrid_meets_the_isolation_goal_and_direct_beats_indirect(law):
    """The goal of #15 for hybrid, >= 40 dB at 1 Hz and >= 20 dB at 10 Hz (pitch, the harder
    axis; measured 54-63 and 23-26 dB), and direct more than 3 dB below indirect at 10 Hz
    (measured 3.7 dB adaptive, 18.9 dB robust)."""
    assert run_point(law, 'hybrid', 'pitch', 1.0).ratio_db <= -40.0
    hybrid = run_point(law, 'hybrid', 'pitch', 10.0)
    assert hybrid.ratio_db <= -20.0 and hybrid.saturated_fraction == 0.0
    direct = run_point(law, 'direct', 'pitch', 10.0).ratio_db
    assert direct < run_point(law, 'indirect', 'pitch', 10.0).ratio_db - 3.0


def test_the_frequency_response_of_a_known_first_order_lag():
    """A discrete first-order lag (pole at 5 Hz) driven by a chirp: the estimate's magnitude is
    the exact discrete response within 0.3 dB over 1-40 Hz."""
    from scipy.signal import freqz, lfilter

    from gimbal_loop.isolation import chirp, frequency_response
    rate, T = 1000.0, 30.0
    x = np.array([chirp(k / rate, 0.5, 60.0, T)[0] for k in range(int(T * rate))])
    alpha = 1.0 - math.exp(-2 * math.pi * 5.0 / rate)
    y = lfilter([alpha], [1.0, alpha - 1.0], x)
    f, h = frequency_response(x, y, rate)
    band = (f >= 1.0) & (f <= 40.0)
    _, want = freqz([alpha], [1.0, alpha - 1.0], worN=f[band], fs=rate)
    np.testing.assert_allclose(20 * np.log10(np.abs(h[band])), 20 * np.log10(np.abs(want)),
                               atol=0.3)


@pytest.mark.slow
def test_the_inner_loop_tracks_at_low_frequency():
    """Tuned robust law, elevation, model 30 % off, 0.2 mrad chirp: |H| within 0.1 dB of 0 dB
    at 1 Hz and within 1 dB at 5 Hz (the reference's acceleration is fed forward), no
    saturation; the response is finite over the band."""
    from gimbal_loop.isolation import inner_loop_response
    r = inner_loop_response('robust', duration_s=20.0)
    f, mag = np.array(r['frequency_hz']), np.array(r['magnitude_db'])
    assert np.all(np.isfinite(mag)) and f.max() > 40.0
    assert abs(np.interp(1.0, f, mag)) < 0.1
    assert abs(np.interp(5.0, f, mag)) < 1.0
    assert r['saturated_fraction'] == 0.0
