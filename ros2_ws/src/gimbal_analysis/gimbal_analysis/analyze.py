"""Bag analysis CLI: ``ros2 run gimbal_analysis analyze_bag BAG [BAG ...] [--out DIR]``.

For each bag: per-axis tracking error (RMS, max, p95), the true LOS pointing error from
``/sim/base_truth`` and the joint states, settling time after the last command, torque RMS,
total variation and high-frequency RMS (chattering), saturation fraction, loop rate, stamp gaps,
controller compute time; writes ``metrics.json``, PNG plots in the style of the paper's figures
and ``report.md``. With several bags it also writes one comparison table (``comparison.md``).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

from gimbal_model.kinematics import los_vector
from gimbal_control.laws import LAWS
from gimbal_model.vec3 import angles_between

from .bag_io import BagData, read_bag
from .metrics import error_stats, high_frequency_rms, rms, settling_time, \
    total_variation

LAW_BY_CODE = {info.code: name for name, info in LAWS.items()}


def _los_vectors(q) -> np.ndarray:
    c1, s1, c2, s2 = np.cos(q[:, 0]), np.sin(q[:, 0]), np.cos(q[:, 1]), np.sin(q[:, 1])
    return np.stack([c1 * s2, s1 * s2, c2], axis=1)


def true_los_vectors(d: BagData):
    """``(ks, ts, t, u_true)``: the joint states that have a base-truth sample of their stamp
    (indices ``ks`` into the joint states, ``ts`` into the truth), their stamps and the true LOS
    ``R_WB(t) u(q(t))`` (world frame) at each."""
    stamps = {round(t, 6): i for i, t in enumerate(d.truth_t)}
    idx = [(k, stamps.get(round(t, 6))) for k, t in enumerate(d.js_t)]
    idx = [(k, i) for k, i in idx if i is not None]
    ks = np.array([k for k, _ in idx], dtype=int)
    ts = np.array([i for _, i in idx], dtype=int)
    if not len(ks):
        return ks, ts, np.zeros(0), np.zeros((0, 3))
    return ks, ts, d.js_t[ks], np.einsum('nij,nj->ni', d.truth_r[ts], _los_vectors(d.q[ks]))


def true_los_error(d: BagData):
    """``(t, error_rad)``: angle between the true LOS ``R_WB(t) u(q(t))`` and the world target."""
    if d.truth_r is None or not len(d.los):
        return np.zeros(0), np.zeros(0)
    _, _, t, u_true = true_los_vectors(d)
    if d.los_stamp is not None:
        # The target of the same instant: /los/error carries its stamp.
        by_stamp = {round(s, 6): i for i, s in enumerate(d.los_stamp)}
        j = np.array([by_stamp.get(round(x, 6), -1) for x in t])
        valid = j >= 0
        j = np.where(valid, j, 0)
    else:  # bags from before stamp_s: the latest /los/error received by then (can be 1 step off)
        j = np.clip(np.searchsorted(d.los_t, t + 5e-4, side='right') - 1, 0, len(d.los_t) - 1)
        valid = t >= d.los_t[0]
    u_goal = np.array([los_vector(g) for g in d.los[j, 3:5]])
    return t[valid], angles_between(u_true[valid], u_goal[valid])


def bag_metrics(d: BagData) -> dict:
    """Metrics of one recorded run: tracking error, true LOS error (from the truth topics),
    settling time after the last command, torque RMS, high-frequency RMS and total
    variation, saturation, loop rate and missing steps, message counts, run validity.
    """
    fields = d.ctl_fields
    col = {name: i for i, name in enumerate(fields)}
    ctl = d.ctl
    err = ctl[:, [col['e_az_rad'], col['e_el_rad']]] if len(ctl) else np.zeros((0, 2))
    m: dict = {'bag': d.path}
    if len(ctl):
        law_idx = int(round(np.median(ctl[:, col['law_index']])))
        m['law'] = LAW_BY_CODE[law_idx]
    tstats = error_stats(err * 1e3)
    m['tracking_error_mrad'] = {'rms': tstats['rms'], 'max': tstats['max'], 'p95': tstats['p95']}
    t_los, los = true_los_error(d)
    if len(los):
        m['los_error_true_mrad'] = error_stats(los * 1e3)
    last_cmd = max((c[0] for c in d.commands), default=float('nan'))
    m['settling_time_s'] = (settling_time(d.ctl_t, np.linalg.norm(err, axis=1), last_cmd, 1e-3)
                            if d.commands else None)
    tau = d.tau
    m['torque'] = {'rms_nm': rms(tau).tolist(),
                   'total_variation_nm': total_variation(tau).tolist(),
                   'hf_rms_nm': high_frequency_rms(tau).tolist(),
                   'max_abs_nm': np.abs(tau).max(axis=0).tolist()}
    sat = ctl[:, [col['sat_az'], col['sat_el']]] if len(ctl) else np.zeros((0, 2))
    m['saturation_fraction'] = float(np.mean(np.any(sat > 0.5, axis=1))) if len(sat) else 0.0
    st = d.js_t
    gaps = np.diff(st)
    dt = float(np.median(gaps)) if len(gaps) else float('nan')
    expected = int(round((st[-1] - st[0]) / dt)) + 1 if len(st) > 1 else len(st)
    comp = ctl[:, col['compute_time_s']] * 1e6 if len(ctl) else np.zeros(1)
    m['loop'] = {'state_rate_hz': float((len(st) - 1) / (st[-1] - st[0])) if len(st) > 1 else 0,
                 'step_s': dt, 'max_stamp_gap_ms': float(gaps.max() * 1e3) if len(gaps) else 0,
                 'missing_steps': int(expected - len(st)),
                 'torque_per_state': float(len(tau) / max(len(st), 1)),
                 'compute_time_us_p50': float(np.percentile(comp, 50)),
                 'compute_time_us_p99': float(np.percentile(comp, 99))}
    m['message_counts'] = d.counts
    m['metadata_counts_match'] = all(d.counts.get(k, 0) == v for k, v in
                                     d.metadata_counts.items())
    m['duration_s'] = float(st[-1] - st[0]) if len(st) > 1 else 0.0
    m['run_validity'] = run_validity(d)
    return m


def run_validity(d: BagData) -> dict:
    """What the run says of itself: the simulator's last diagnostics (mode, late and stale
    steps, ``valid_realtime``) and the recorder's gaps; ``valid`` is False when real time was
    not held or the recorder saw samples missing."""
    st = d.sim_status
    missing = {t: a['missing'] for t, a in d.recording.items() if a.get('missing')}
    valid_rt = st.get('valid_realtime', 'unknown')
    return {'mode': st.get('mode', 'unknown'), 'world': st.get('world', 'ideal'),
            'valid_realtime': valid_rt,
            'late_steps': int(st['overruns']) if 'overruns' in st else None,
            'stale_steps': int(st['stale_steps']) if 'stale_steps' in st else None,
            'invalid_fraction': float(st['invalid_fraction']) if 'invalid_fraction' in st
            else None,
            'recorder_accounting': bool(d.recording), 'missing': missing,
            'valid': valid_rt in ('true', 'n/a') and not missing}


def validity_line(name: str, v: dict) -> str:
    """One line of what run ``name`` says of itself (:func:`run_validity` result ``v``)."""
    missing = ', '.join(f'{t} {n}' for t, n in v['missing'].items()) or 'none'
    late = '?' if v['late_steps'] is None else v['late_steps']
    stale = '?' if v['stale_steps'] is None else v['stale_steps']
    return (f"{name}: mode {v['mode']}, valid_realtime {v['valid_realtime']} (late {late}, "
            f"stale {stale}), missing in the recording: {missing}"
            + ('' if v['valid'] else '  <-- NOT VALID'))


def plot_bag(d: BagData, out_dir: str, title: str) -> list[str]:
    """Paper-style figures: reference vs actual, tracking error, torque, LOS error."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    files = []
    axes_names = ('azimuth', 'elevation')

    def save(fig, name):
        path = os.path.join(out_dir, name)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        files.append(name)

    fig, axs = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for i, ax in enumerate(axs):
        if len(d.ref):
            ax.plot(d.ref_t, d.ref[:, i], 'r--', lw=1.2, label='reference')
        ax.plot(d.js_t, d.q[:, i], 'b-', lw=1.0, label='actual')
        ax.set_ylabel(f'{axes_names[i]} (rad)')
        ax.grid(True, alpha=0.3)
        ax.legend(loc='best', fontsize=8)
    axs[0].set_title(f'{title}: tracking')
    axs[-1].set_xlabel('time (s)')
    save(fig, 'tracking.png')

    col = {n: i for i, n in enumerate(d.ctl_fields)}
    fig, axs = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for i, (ax, key) in enumerate(zip(axs, ('e_az_rad', 'e_el_rad'))):
        if len(d.ctl):
            ax.plot(d.ctl_t, d.ctl[:, col[key]] * 1e3, 'k-', lw=0.8)
        ax.set_ylabel(f'{axes_names[i]} error (mrad)')
        ax.grid(True, alpha=0.3)
    axs[0].set_title(f'{title}: tracking error')
    axs[-1].set_xlabel('time (s)')
    save(fig, 'error.png')

    fig, axs = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for i, ax in enumerate(axs):
        ax.plot(d.tau_t, d.tau[:, i], 'g-', lw=0.6)
        ax.set_ylabel(f'{axes_names[i]} torque (N m)')
        ax.grid(True, alpha=0.3)
    axs[0].set_title(f'{title}: torque command')
    axs[-1].set_xlabel('time (s)')
    save(fig, 'torque.png')

    t_los, los = true_los_error(d)
    if len(los):
        fig, ax = plt.subplots(figsize=(8, 3.2))
        ax.plot(t_los, los * 1e3, 'm-', lw=0.8, label='true LOS error (base truth)')
        if len(d.los):
            t_est = d.los_t if d.los_stamp is None else d.los_stamp
            ax.plot(t_est, d.los[:, 0] * 1e3, 'c-', lw=0.6, alpha=0.7,
                    label='estimated (/los/error, from IMU)')
        ax.set_ylabel('LOS error (mrad)')
        ax.set_xlabel('time (s)')
        ax.set_title(f'{title}: line-of-sight pointing error')
        ax.grid(True, alpha=0.3)
        ax.legend(loc='best', fontsize=8)
        save(fig, 'los_error.png')
    return files


def _fmt_pair(v, f='{:.4f}'):
    return '/'.join(f.format(x) for x in v)


def summary_row(name: str, m: dict) -> dict:
    """The comparison-table row of run ``name`` from its :func:`bag_metrics` ``m``."""
    los = m.get('los_error_true_mrad', {})
    return {'run': name, 'world': m['run_validity'].get('world', '?'),
            'law': m.get('law', '?'),
            'track_rms_mrad': m['tracking_error_mrad']['rms'],
            'track_max_mrad': m['tracking_error_mrad']['max'],
            'los_rms_mrad': los.get('rms'), 'los_max_mrad': los.get('max'),
            'settling_s': m['settling_time_s'], 'torque_rms_nm': m['torque']['rms_nm'],
            'torque_hf_rms_nm': m['torque']['hf_rms_nm'],
            'torque_tv_nm': m['torque']['total_variation_nm'], 'sat': m['saturation_fraction'],
            'rate_hz': m['loop']['state_rate_hz'], 'missing': m['loop']['missing_steps'],
            'validity': m['run_validity']}


def markdown_table(rows: list[dict]) -> str:
    """The comparison table (``comparison.md``) of :func:`summary_row` rows."""
    head = ('| run | world | law | track RMS az/el (mrad) | track max az/el (mrad) '
            '| LOS RMS (mrad) | LOS max (mrad) | settle (s) | torque RMS az/el (N m) '
            '| torque HF RMS az/el (N m) | torque TV az/el (N m) | sat | rate (Hz) | missing |')
    lines = [head, '|' + '---|' * 14]
    for r in rows:
        los = '-' if r['los_rms_mrad'] is None else f"{r['los_rms_mrad']:.3f}"
        los_max = '-' if r['los_max_mrad'] is None else f"{r['los_max_mrad']:.3f}"
        settle = '-' if r['settling_s'] is None or r['settling_s'] != r['settling_s'] else \
            f"{r['settling_s']:.3f}"
        lines.append(f"| {r['run']} | {r['world']} | {r['law']} | "
                     f"{_fmt_pair(r['track_rms_mrad'])} | "
                     f"{_fmt_pair(r['track_max_mrad'], '{:.3f}')} | {los} | {los_max} | "
                     f"{settle} | {_fmt_pair(r['torque_rms_nm'])} | "
                     f"{_fmt_pair(r['torque_hf_rms_nm'], '{:.5f}')}"
                     f" | {_fmt_pair(r['torque_tv_nm'], '{:.2f}')}"
                     f" | {r['sat']:.3f} | {r['rate_hz']:.1f} | {r['missing']} |")
    return '\n'.join(lines)


def plain_table(rows: list[dict]) -> str:
    """The comparison table as fixed-width text (printed at the end of a run)."""
    w = max([3] + [len(r['run']) for r in rows])
    head = (f"{'run':{w}s} {'world':10s} {'law':17s} {'trk rms az/el mrad':>20s} "
            f"{'LOS rms mrad':>12s} "
            f"{'tau HF rms az/el N m':>22s} {'tau TV az/el N m':>18s} {'sat':>6s}")
    out = [head, '-' * len(head)]
    for r in rows:
        los = '-' if r['los_rms_mrad'] is None else f"{r['los_rms_mrad']:.3f}"
        out.append(f"{r['run']:{w}s} {r['world']:10s} {r['law']:17s} "
                   f"{_fmt_pair(r['track_rms_mrad']):>20s} "
                   f"{los:>12s} {_fmt_pair(r['torque_hf_rms_nm'], '{:.5f}'):>22s} "
                   f"{_fmt_pair(r['torque_tv_nm'], '{:.2f}'):>18s} {r['sat']:6.3f}")
    return '\n'.join(out)


def _run_name(bag: str) -> str:
    """A run's name: the folder holding its ``bag`` folder, else the bag folder's own."""
    path = os.path.abspath(bag)
    return os.path.basename(os.path.dirname(path)) if os.path.basename(path) == 'bag' \
        else os.path.basename(bag)


def analyze_one(bag: str, run_dir: str, plots: bool = True, progress: bool = True):
    """Read one bag, write its ``metrics.json``, ``report.md`` and plots into ``run_dir``;
    returns ``(name, summary row, metrics)``."""
    name = _run_name(bag)
    t0 = time.perf_counter()
    data = read_bag(bag, progress=progress)
    m = bag_metrics(data)
    m['analysis_time_s'] = time.perf_counter() - t0
    os.makedirs(run_dir, exist_ok=True)
    files = plot_bag(data, run_dir, name) if plots else []
    with open(os.path.join(run_dir, 'metrics.json'), 'w') as fh:
        json.dump(m, fh, indent=2)
    row = summary_row(name, m)
    with open(os.path.join(run_dir, 'report.md'), 'w') as fh:
        fh.write(f'# {name}\n\nBag: `{bag}`\n\n{markdown_table([row])}\n\n')
        fh.write(f"Loop: {json.dumps(m['loop'])}\n\nMessage counts: "
                 f"{json.dumps(m['message_counts'])} (metadata matches: "
                 f"{m['metadata_counts_match']})\n\n")
        fh.write(''.join(f'![{f}]({f})\n\n' for f in files))
    return name, row, m


def default_jobs(n_bags: int) -> int:
    """Worker processes for ``n_bags`` bags: one per core this process may run on, at most
    one per bag."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else os.cpu_count()
    return max(1, min(n_bags, cores or 1))


def analyze(bags: list[str], out: str, plots: bool = True, progress: bool = True,
            jobs: int = 1) -> list[dict]:
    """Analyse ``bags`` into ``out`` (a folder per run when there are several, and the
    comparison); returns the summary rows in the order of ``bags``.

    ``jobs > 1`` analyses that many bags at a time, each in a worker process (the bags are
    independent; each one's figures are what one process gives: the same files, rows in the same
    order). The progress bar is then replaced by a line per bag done.
    """
    if jobs < 1:
        raise ValueError(f'jobs must be >= 1, got {jobs}')
    os.makedirs(out, exist_ok=True)
    dirs = [os.path.join(out, _run_name(bag)) if len(bags) > 1 else out for bag in bags]
    if jobs == 1 or len(bags) == 1:
        results = [analyze_one(bag, d, plots, progress) for bag, d in zip(bags, dirs)]
    else:
        import concurrent.futures
        import multiprocessing
        # spawn: a worker starts from a clean interpreter (no fork of this process's threads).
        with concurrent.futures.ProcessPoolExecutor(
                max_workers=min(jobs, len(bags)),
                mp_context=multiprocessing.get_context('spawn')) as pool:
            futures = [pool.submit(analyze_one, bag, d, plots, False)
                       for bag, d in zip(bags, dirs)]
            if progress:
                for i, f in enumerate(concurrent.futures.as_completed(futures), 1):
                    print(f'  analysed {f.result()[0]} ({i}/{len(bags)})', file=sys.stderr,
                          flush=True)
            results = [f.result() for f in futures]
    rows = [row for _, row, _ in results]
    if len(bags) > 1:
        with open(os.path.join(out, 'comparison.md'), 'w') as fh:
            fh.write('# Comparison\n\n' + markdown_table(rows) + '\n')
        with open(os.path.join(out, 'metrics.json'), 'w') as fh:
            json.dump({name: m for name, _, m in results}, fh, indent=2)
    return rows


def main(argv=None) -> int:
    """Command line of ``ros2 run gimbal_analysis analyze_bag``; returns the exit status."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('bags', nargs='+', help='bag folders (with metadata.yaml)')
    ap.add_argument('--out', default=None, help='output folder (default: next to the bag)')
    ap.add_argument('--no-plots', action='store_true')
    ap.add_argument('--quiet', action='store_true', help='no progress bar')
    ap.add_argument('--jobs', type=int, default=None, metavar='N',
                    help='bags analysed at a time, each in a process of its own (default: '
                         'the cores, at most one per bag; 1: all in this process)')
    ap.add_argument('--expect-laws', nargs='+', metavar='LAW',
                    help='fail (exit 3) unless bag i was recorded with law i')
    ap.add_argument('--strict', action='store_true',
                    help='fail (exit 4) if a run did not hold real time (valid_realtime false) '
                         'or its recorder saw samples missing')
    args = ap.parse_args(argv)
    for bag in args.bags:
        if not os.path.isfile(os.path.join(bag, 'metadata.yaml')):
            hint = (' (an .mcap without metadata.yaml: the recorder was killed? run '
                    f'`reindex_bag {bag}` first)'
                    if os.path.isdir(bag) and any(f.endswith('.mcap') for f in os.listdir(bag))
                    else '')
            print(f'analyze_bag: {bag} is not a rosbag2 folder (no metadata.yaml){hint}',
                  file=sys.stderr)
            return 2
    out = args.out or (os.path.join(os.path.dirname(os.path.abspath(args.bags[0])), 'analysis'))
    jobs = default_jobs(len(args.bags)) if args.jobs is None else args.jobs
    if jobs < 1:
        print(f'analyze_bag: --jobs must be >= 1, got {jobs}', file=sys.stderr)
        return 2
    rows = analyze(args.bags, out, plots=not args.no_plots, progress=not args.quiet,
                   jobs=jobs)
    print(plain_table(rows))
    invalid = []
    for r in rows:
        print(validity_line(r['run'], r['validity']))
        if not r['validity']['valid']:
            invalid.append(r['run'])
    print(f'\nwrote {out}')
    if args.strict and invalid:
        print(f'analyze_bag: --strict: runs not valid: {invalid}', file=sys.stderr)
        return 4
    if args.expect_laws:
        wrong = [(r['run'], r['law'], want) for r, want in zip(rows, args.expect_laws)
                 if r['law'] != want]
        if wrong or len(args.expect_laws) != len(rows):
            print(f'analyze_bag: runs recorded with the wrong law (run, got, wanted): {wrong}',
                  file=sys.stderr)
            return 3
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
