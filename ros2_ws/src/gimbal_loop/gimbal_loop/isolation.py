"""Isolation versus frequency: the stabilization ratio of the LOS against a stepped-sine base
rate, per law and stabilization mode, on the compiled offline loop (issue #15, item 3).

At each frequency ``f`` the base turns about one axis with the rate ``Omega sin(2 pi f t)``
(the ZYX angle ``Omega / (2 pi f) sin(2 pi f t)`` of the ``sinusoid`` profile) while the
stabilizer holds the world LOS target of the standard shake. The **stabilization ratio** is

    S(f) = |omega_LOS(f)| / |omega_B(f)|,    in dB: 20 log10 S,

the amplitude at ``f`` of the LOS's inertial rate (``d u_W / dt`` of the true LOS, rad/s) over
that of the base rate, each from a least-squares fit of ``a cos + b sin + c`` at ``f`` over
whole periods after the settling time (:func:`sine_amplitude`; for a vector, the root sum of
its components' amplitudes, the amplitude of a linearly polarized sinusoid). A gimbal that
holds its joints (``stabilization`` off) carries the LOS with the base: ``S`` is the share of
the base rate that moves the LOS, 0 dB at most; the indirect scheme's isolation is how far it
gets below that.

The **inner loop's closed-loop response** (:func:`inner_loop_response`) is measured from a
chirp: on a static base the law tracks ``q_d(t) = q_0 + A sin(phi(t))`` on one joint, ``phi``
an exponential sweep from ``f0`` to ``f1`` (:func:`chirp`), and ``H(f) = P_xy(f) / P_xx(f)`` (Welch
cross- and auto-spectra of reference ``x`` and position ``y``, :func:`scipy.signal.csd`) gives its
magnitude and phase; the bandwidth is the lowest frequency where ``|H|`` falls 3 dB below
its low-frequency value (NaN if it stays within 3 dB over the band: a computed-torque law
with the reference's acceleration fed forward tracks the reference to well above its
feedback bandwidth, as long as its model holds).

``python -m gimbal_loop.isolation`` (``ros2 run gimbal_loop isolation``) writes
``isolation.csv``, ``isolation.json``, a Bode-style ``isolation.png`` and prints the table at
1, 5, 10 and 20 Hz; ``--inner-loop`` adds ``inner_loop.png`` and its table.

**From a bag** (:func:`bag_isolation`, ``--bag BAG [--frequency F]``): the same ratio from a
recorded run, the true LOS ``R_WB(t) u(q(t))`` of ``/sim/base_truth`` and
``/gimbal/joint_states`` paired by stamp and the base rate of ``/sim/base_truth``, at the
base rate's strongest frequency (or ``F``), over whole periods from ``--settle`` s after the
base starts to move until it stops.
"""
from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import os
import sys

import numpy as np

#: The frequencies of the default sweep (Hz): 0.1-50, log-spaced, with the table's 1, 5, 10, 20.
DEFAULT_FREQUENCIES_HZ = (0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 30.0, 50.0)
TABLE_FREQUENCIES_HZ = (1.0, 5.0, 10.0, 20.0)
AXES = ('roll', 'pitch', 'yaw')
#: The stabilizer's modes (:data:`los_stabilizer.payload_reference.STABILIZATION_MODES`).
MODES = ('off', 'indirect', 'direct', 'hybrid')


class IsolationError(ValueError):
    """Invalid sweep settings."""


def sine_amplitude(t_s, y, frequency_hz: float) -> np.ndarray:
    """Amplitude at ``frequency_hz`` of each column of ``y`` (n, m) sampled at ``t_s`` (n,): the
    least-squares fit ``y ~ a cos(w t) + b sin(w t) + c`` gives ``sqrt(a^2 + b^2)`` (exact for a
    sinusoid of that frequency plus a constant, when ``t_s`` spans whole periods)."""
    t = np.asarray(t_s, dtype=float)
    y = np.asarray(y, dtype=float).reshape(len(t), -1)
    w = 2.0 * math.pi * frequency_hz
    basis = np.column_stack((np.cos(w * t), np.sin(w * t), np.ones_like(t)))
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return np.hypot(coef[0], coef[1])


def stabilization_ratio(t_s, los_rate, base_rate, frequency_hz: float) -> float:
    """``|omega_LOS(f)| / |omega_B(f)|``: the vector amplitudes (root sum of the components'
    :func:`sine_amplitude`) of the LOS's inertial rate and the base rate, each (n, 3)."""
    a_los = float(np.sqrt(np.sum(sine_amplitude(t_s, los_rate, frequency_hz) ** 2)))
    a_base = float(np.sqrt(np.sum(sine_amplitude(t_s, base_rate, frequency_hz) ** 2)))
    if a_base <= 0.0:
        raise IsolationError('the base does not move at this frequency')
    return a_los / a_base


@dataclasses.dataclass(frozen=True)
class SweepPoint:
    """One stepped-sine run's result."""

    law: str
    mode: str
    axis: str
    frequency_hz: float
    ratio_db: float
    los_rms_mrad: float
    saturated_fraction: float


def run_point(law: str, mode: str, axis: str, frequency_hz: float, *,
              rate_amplitude_rad_s: float = 0.05, periods: int = 4, world: str = 'ideal',
              gains: str = 'tuned') -> SweepPoint:
    """One stepped-sine run (compiled loop): settle for ``max(1, 2 periods)`` s, then measure
    over ``periods`` whole periods (at least 1 s)."""
    from gimbal_loop.experiments import STANDARD_SHAKE, shake_scenario
    from gimbal_sim.base_motion import BaseMotion
    if mode not in MODES or axis not in AXES or not frequency_hz > 0:
        raise IsolationError(f'mode in {MODES}, axis in {AXES}, frequency > 0 required')
    period = 1.0 / frequency_hz
    settle = max(1.0, 2.0 * period)
    measure = period * max(periods, math.ceil(1.0 / period))
    amplitude = [0.0, 0.0, 0.0]
    amplitude[AXES.index(axis)] = rate_amplitude_rad_s / (2.0 * math.pi * frequency_hz)
    motion = dataclasses.replace(STANDARD_SHAKE, amplitude_rad=tuple(amplitude),
                                 frequency_hz=(frequency_hz,) * 3, phase_rad=(0.0, 0.0, 0.0))
    run = shake_scenario(law, gains, mode, settle + measure, motion_cfg=motion,
                         engine='compiled', world=world)
    dt = run.t_s[1] - run.t_s[0]
    keep = run.t_s >= settle - 1e-9
    t = run.t_s[keep]
    los_rate = np.gradient(run.los_error_vector, dt, axis=0)[keep]
    base = BaseMotion(motion)
    base_rate = np.array([base(float(tk)).angular_velocity_base_rad_s for tk in t])
    ratio = stabilization_ratio(t, los_rate, base_rate, frequency_hz)
    los = np.asarray(run.los_error_rad)[keep]
    return SweepPoint(law, mode, axis, float(frequency_hz), 20.0 * math.log10(ratio),
                      1e3 * float(np.sqrt(np.mean(los ** 2))),
                      float(np.mean(np.any(run.saturated[keep], axis=1))))


def bag_isolation(path: str, frequency_hz: float | None = None, settle_s: float = 1.0) -> dict:
    """The stabilization ratio and LOS error of a recorded run (module docstring).

    Returns ``dict(frequency_hz, ratio_db, los_jitter_rms_mrad, start_s, stop_s, samples)``
    (the jitter about the mean LOS of the window); raises
    :class:`IsolationError` if the bag lacks the truth or the joint states, or its base does
    not move."""
    from gimbal_analysis.analyze import true_los_vectors
    from gimbal_analysis.bag_io import read_bag
    d = read_bag(path, progress=False)
    if d.truth_r is None or len(d.js_t) < 10:
        raise IsolationError(f'{path}: needs /sim/base_truth and /gimbal/joint_states')
    _, tr, t, u = true_los_vectors(d)
    if len(t) < 10:
        raise IsolationError(f'{path}: no joint state has a base-truth sample of its stamp')
    base_rate = d.truth_omega[tr]
    moving = np.nonzero(np.linalg.norm(base_rate, axis=1) > 1e-9)[0]
    if len(moving) < 10:
        raise IsolationError(f'{path}: the base does not move')
    if frequency_hz is None:
        # The strongest line of the base rate (uniform 1 kHz stamps in a stack bag).
        seg = base_rate[moving[0]:moving[-1] + 1]
        spec = np.sum(np.abs(np.fft.rfft(seg - seg.mean(axis=0), axis=0)) ** 2, axis=1)
        freqs = np.fft.rfftfreq(len(seg), d=float(np.median(np.diff(t))))
        frequency_hz = float(freqs[1 + int(np.argmax(spec[1:]))])
    start = t[moving[0]] + settle_s
    period = 1.0 / frequency_hz
    whole = math.floor((t[moving[-1]] - start) / period + 1e-9)
    if whole < 1:
        raise IsolationError(f'{path}: less than one period of {frequency_hz:g} Hz after '
                             f'{settle_s:g} s of settling')
    stop = start + whole * period
    los_rate = np.gradient(u, t, axis=0)
    keep = (t >= start - 1e-9) & (t < stop - 1e-9)
    ratio = stabilization_ratio(t[keep], los_rate[keep], base_rate[keep], frequency_hz)
    u_mean = u[keep].mean(axis=0)
    u_mean /= np.linalg.norm(u_mean)
    err = np.arccos(np.clip(u[keep] @ u_mean, -1.0, 1.0))
    return dict(frequency_hz=frequency_hz, ratio_db=20.0 * math.log10(ratio),
                los_jitter_rms_mrad=1e3 * float(np.sqrt(np.mean(err ** 2))),
                start_s=float(start), stop_s=float(stop), samples=int(keep.sum()))


def sweep(laws, modes, axes, frequencies_hz, **kwargs) -> list[SweepPoint]:
    """:func:`run_point` over every combination."""
    return [run_point(law, mode, axis, f, **kwargs) for law in laws for mode in modes
            for axis in axes for f in frequencies_hz]


def table(points: list[SweepPoint], frequencies_hz=TABLE_FREQUENCIES_HZ) -> str:
    """Markdown: the stabilization ratio (dB) per law, mode and axis at ``frequencies_hz``."""
    keys = list(dict.fromkeys((p.law, p.mode, p.axis) for p in points))
    head = '| law | mode | axis | ' + ' | '.join(f'{f:g} Hz' for f in frequencies_hz) + ' |'
    lines = [head, '|---|---|---|' + '---:|' * len(frequencies_hz)]
    for law, mode, axis in keys:
        cells = []
        for f in frequencies_hz:
            p = [q for q in points if (q.law, q.mode, q.axis) == (law, mode, axis)
                 and abs(q.frequency_hz - f) < 1e-9]
            cells.append(f'{p[0].ratio_db:.1f} dB' if p else '-')
        lines.append(f'| {law} | {mode} | {axis} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def plot(points: list[SweepPoint], path: str) -> None:
    """Bode-style magnitude plot of the stabilization ratio: a panel per mode, a colour per law,
    a marker per axis."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    modes = [m for m in MODES if any(p.mode == m for p in points)]
    cols = min(2, len(modes))
    rows = math.ceil(len(modes) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 3.6 * rows), sharex=True,
                             sharey=True, squeeze=False)
    laws = list(dict.fromkeys(p.law for p in points))
    markers = dict(zip(AXES, ('o', 's', '^')))
    for ax, mode in zip(axes.flat, modes):
        for law, axis in dict.fromkeys((p.law, p.axis) for p in points if p.mode == mode):
            pts = sorted((p for p in points if (p.law, p.mode, p.axis) == (law, mode, axis)),
                         key=lambda p: p.frequency_hz)
            ax.semilogx([p.frequency_hz for p in pts], [p.ratio_db for p in pts],
                        color=f'C{laws.index(law)}', marker=markers[axis], markersize=4,
                        linestyle='-' if axis != 'yaw' else '--', label=f'{law}, {axis}')
        ax.set_title(f'stabilization: {mode}', fontsize=10)
        ax.grid(True, which='both', alpha=0.3)
        ax.axhline(-40.0, color='k', lw=0.6, ls=':')
        ax.axhline(-20.0, color='k', lw=0.6, ls=':')
    for ax in axes[-1]:
        ax.set_xlabel('base rate frequency (Hz)')
    for ax in axes[:, 0]:
        ax.set_ylabel('|w_LOS| / |w_base| (dB)')
    for ax in list(axes.flat)[len(modes):]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def chirp(t_s: float, f0_hz: float, f1_hz: float, duration_s: float) -> tuple:
    """``(sin phi, cos phi, phi_dot, phi_ddot)`` of the exponential chirp from ``f0`` to ``f1``
    over ``T`` (equal time per octave, so the low frequencies get their share):
    ``phi(t) = 2 pi f0 T / ln(k) (k^(t/T) - 1)``, ``k = f1 / f0``; ``phi_dot = 2 pi f0 k^(t/T)``,
    ``phi_ddot = phi_dot ln(k) / T``."""
    lk = math.log(f1_hz / f0_hz)
    g = math.exp(lk * t_s / duration_s)
    phi = 2.0 * math.pi * f0_hz * duration_s / lk * (g - 1.0)
    phi_dot = 2.0 * math.pi * f0_hz * g
    return math.sin(phi), math.cos(phi), phi_dot, phi_dot * lk / duration_s


def frequency_response(x, y, rate_hz: float, nperseg: int = 4096):
    """``(f, H)``: the transfer function estimate ``P_xy / P_xx`` from input ``x`` to output
    ``y`` (Welch, Hann windows of ``nperseg`` samples, half overlap)."""
    from scipy.signal import csd, welch
    f, pxy = csd(x, y, fs=rate_hz, nperseg=nperseg)
    _, pxx = welch(x, fs=rate_hz, nperseg=nperseg)
    return f, pxy / pxx


def inner_loop_response(law_name: str, joint: int = 1, *, f0_hz: float = 0.5,
                        f1_hz: float = 50.0, duration_s: float = 30.0,
                        amplitude_rad: float = 2e-4, gains: str = 'tuned') -> dict:
    """The law's closed-loop response from joint reference to joint position (static base,
    the controller's model 30 % off, the Python loop on the closed-form plant): frequencies
    in the chirp's band, ``|H|`` (dB), phase (deg), the -3 dB bandwidth (Hz) and the share of
    saturated steps."""
    from gimbal_control.laws import make_law
    from gimbal_control.laws.settings import load_gain_set
    from gimbal_loop.closed_loop import simulate
    from gimbal_loop.experiments import plant_and_model
    truth, nominal = plant_and_model()
    q0 = np.array([0.3, 1.2])
    a = amplitude_rad

    def reference(t, _x):
        s, c, pd, pdd = chirp(t, f0_hz, f1_hz, duration_s)
        q, qd, qdd = q0.copy(), np.zeros(2), np.zeros(2)
        q[joint] += a * s
        qd[joint] = a * c * pd
        qdd[joint] = -a * s * pd * pd + a * c * pdd
        return q, qd, qdd

    law = make_law(law_name, nominal, load_gain_set(gains))
    run = simulate(truth, law, reference, duration_s, plant_backend='closed_form')
    rate = 1.0 / (run.t_s[1] - run.t_s[0])
    f, h = frequency_response(run.q_ref_rad[:, joint] - q0[joint],
                              run.q_rad[:, joint] - q0[joint], rate)
    band = (f >= 1.5 * f0_hz) & (f <= 0.9 * f1_hz)
    mag = 20.0 * np.log10(np.abs(h[band]))
    low = float(np.median(mag[f[band] <= max(2.0 * f0_hz, 1.0)]))
    below = np.nonzero(mag < low - 3.0)[0]
    return dict(law=law_name, joint=joint, frequency_hz=f[band].tolist(),
                magnitude_db=mag.tolist(),
                phase_deg=np.degrees(np.unwrap(np.angle(h[band]))).tolist(),
                bandwidth_hz=float(f[band][below[0]]) if len(below) else math.nan,
                saturated_fraction=float(np.mean(np.any(run.saturated, axis=1))))


def inner_loop_table(responses: list[dict], frequencies_hz=TABLE_FREQUENCIES_HZ) -> str:
    """Markdown: -3 dB bandwidth and ``|H|`` at ``frequencies_hz`` per law."""
    columns = ' | '.join(f'|H| {f:g} Hz' for f in frequencies_hz)
    lines = [f'| law | joint | -3 dB bandwidth | {columns} |',
             '|---|---|---:|' + '---:|' * len(frequencies_hz)]
    for r in responses:
        f = np.array(r['frequency_hz'])
        cells = [f"{np.interp(q, f, r['magnitude_db']):+.1f} dB" for q in frequencies_hz]
        lines.append(f"| {r['law']} | {('azimuth', 'elevation')[r['joint']]} | "
                     f"{r['bandwidth_hz']:.1f} Hz | " + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def plot_inner_loop(responses: list[dict], path: str) -> None:
    """Bode plot (magnitude and phase) of each law's closed-loop response."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, (am, ap) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for r in responses:
        am.semilogx(r['frequency_hz'], r['magnitude_db'], label=r['law'])
        ap.semilogx(r['frequency_hz'], r['phase_deg'], label=r['law'])
    am.set_ylabel('|q / q_d| (dB)')
    ap.set_ylabel('phase (deg)')
    ap.set_xlabel('frequency (Hz)')
    for ax in (am, ap):
        ax.grid(True, which='both', alpha=0.3)
    am.legend(fontsize=8)
    am.set_title('inner loop, joint reference to position (chirp, static base)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    """Command line of ``ros2 run gimbal_loop isolation``; returns the exit status."""
    from gimbal_control.laws import LAW_NAMES
    from gimbal_sim.worlds import WORLDS
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--laws', nargs='+', default=list(LAW_NAMES), choices=LAW_NAMES)
    ap.add_argument('--modes', nargs='+', default=list(MODES), choices=MODES)
    ap.add_argument('--axes', nargs='+', default=['pitch'], choices=AXES)
    ap.add_argument('--frequencies', nargs='+', type=float, default=list(DEFAULT_FREQUENCIES_HZ),
                    help='Hz (default 0.1-50)')
    ap.add_argument('--rate-amplitude', type=float, default=0.05,
                    help='base rate amplitude (rad/s)')
    ap.add_argument('--world', default='ideal', choices=WORLDS)
    ap.add_argument('--gains', default='tuned')
    ap.add_argument('--out', default='analysis/isolation')
    ap.add_argument('--inner-loop', action='store_true',
                    help="also each law's closed-loop response from a chirp (elevation joint)")
    ap.add_argument('--bag', nargs='+', default=None,
                    help='measure recorded runs instead (their base motion, their modes)')
    ap.add_argument('--frequency', type=float, default=None,
                    help='--bag: the frequency to measure at (default the base rate\'s peak)')
    ap.add_argument('--settle', type=float, default=1.0,
                    help='--bag: seconds after the base starts moving before measuring')
    args = ap.parse_args(argv)
    if args.bag:
        print('| bag | frequency | stabilization ratio | LOS jitter RMS | window |')
        print('|---|---:|---:|---:|---|')
        for path in args.bag:
            try:
                r = bag_isolation(path, args.frequency, args.settle)
            except (IsolationError, OSError) as exc:
                print(f'isolation: {exc}', file=sys.stderr)
                return 1
            print(f"| {path} | {r['frequency_hz']:g} Hz | {r['ratio_db']:.1f} dB | "
                  f"{r['los_jitter_rms_mrad']:.3f} mrad | "
                  f"{r['start_s']:.2f}-{r['stop_s']:.2f} s |")
        return 0
    if args.rate_amplitude <= 0 or any(f <= 0 for f in args.frequencies):
        ap.error('--rate-amplitude and every frequency must be > 0')
    points = sweep(args.laws, args.modes, args.axes, args.frequencies,
                   rate_amplitude_rad_s=args.rate_amplitude, world=args.world, gains=args.gains)
    os.makedirs(args.out, exist_ok=True)
    rows = [dataclasses.asdict(p) for p in points]
    with open(os.path.join(args.out, 'isolation.json'), 'w') as f:
        json.dump(dict(world=args.world, gains=args.gains,
                       rate_amplitude_rad_s=args.rate_amplitude, points=rows), f, indent=2)
    with open(os.path.join(args.out, 'isolation.csv'), 'w', newline='') as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    plot(points, os.path.join(args.out, 'isolation.png'))
    print(table(points, [f for f in TABLE_FREQUENCIES_HZ if f in args.frequencies]
                or args.frequencies))
    print(f'{len(points)} runs ({args.world} world, base rate amplitude {args.rate_amplitude} '
          f'rad/s); outputs in {args.out}')
    if args.inner_loop:
        responses = [inner_loop_response(law, gains=args.gains) for law in args.laws]
        with open(os.path.join(args.out, 'inner_loop.json'), 'w') as f:
            json.dump(responses, f)
        plot_inner_loop(responses, os.path.join(args.out, 'inner_loop.png'))
        print(inner_loop_table(responses))
    return 0


if __name__ == '__main__':
    sys.exit(main())
