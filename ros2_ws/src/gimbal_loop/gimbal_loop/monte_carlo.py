"""Monte Carlo campaigns of the standard shake on the compiled offline loop, run as tasks on
dask.distributed (a ``LocalCluster`` on this machine, or a running cluster) or on a local
process pool.

One run (:func:`run_draw`) is :func:`gimbal_loop.experiments.shake_scenario` on the compiled
loop (LOS held while the base shakes, tuned gains, the controller's model 30 % off) for one
:class:`MonteCarloDraw`: the truth's inertia (+-20 %), the two centres of mass (+-3 mm per
axis: the imbalance), the friction (the URDF's Coulomb level 0.02-0.06 N m on a world with
``friction.model: nominal``, else the world's Coulomb and static levels x0.7-1.3), the gyro
noise density (x0.5-2) and the seeds of the IMU's draws and of the base vibration, all drawn
from ``numpy.random.default_rng(seed)``: a run is a pure function of ``(law, mode, world,
seed, duration)``, so any executor gives the same numbers. ``--modes`` runs the same draws in
each ``stabilization`` mode (``direct`` and ``hybrid`` with the world's payload gyro).

A run that raises (a diverging plant, an invalid draw) comes back as a failure with its seed,
its draw and the error; the campaign goes on. :func:`summarize` gives per law and mode the LOS RMS
median, p95 and max, the runs that saturated and the failures.

``ros2 run gimbal_loop monte_carlo --runs 1000 --duration 10`` (see ``--help``); a cluster:
``--scheduler tcp://HOST:8786`` (its workers need this workspace installed and sourced, as
the local ones have).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass

import numpy as np

#: What :func:`run_draw` returns for each run, beside the draw's fields.
RESULT_FIELDS = ('los_rms_mrad', 'los_max_mrad', 'tracking_rms_mrad', 'saturated_fraction',
                 'wall_s', 'error')


class MonteCarloError(ValueError):
    """Invalid campaign settings."""


@dataclass(frozen=True)
class MonteCarloDraw:
    """One run's perturbations (see the module docstring for the ranges).

    Attributes
    ----------
    law, world : str
        Control law (:data:`gimbal_control.laws.LAW_NAMES`) and world preset
        (:data:`gimbal_sim.worlds.WORLDS`).
    seed : int
        The run's seed: the draws below and the IMU's, the payload gyro's (``seed + 1``) and
        the vibration's seeds.
    inertia_scale : float
        Factor on every inertia and mass of the truth.
    com_offset_m : tuple
        Centre-of-mass offsets ``((x, y, z) azimuth link, (x, y, z) elevation link)`` (m, link
        frames).
    coulomb_nm : tuple
        URDF Coulomb friction per joint (N m; used by a ``nominal`` friction world).
    friction_scale : float
        Factor on the world's Coulomb and static friction levels (other friction models).
    gyro_noise_scale : float
        Factor on the gyro's white-noise density.
    mode : str
        The ``stabilization`` mode (:data:`los_stabilizer.payload_reference.STABILIZATION_MODES`).
    """

    law: str
    world: str
    seed: int
    inertia_scale: float
    com_offset_m: tuple
    coulomb_nm: tuple
    friction_scale: float
    gyro_noise_scale: float
    mode: str = 'indirect'


def draw(law: str, world: str, seed: int, mode: str = 'indirect') -> MonteCarloDraw:
    """The draw of run ``seed`` (``numpy.random.default_rng(seed)``; the same for every law
    and mode)."""
    rng = np.random.default_rng(seed)
    return MonteCarloDraw(
        law=law, world=world, seed=int(seed), mode=mode,
        inertia_scale=float(rng.uniform(0.8, 1.2)),
        com_offset_m=tuple(tuple(float(v) for v in rng.uniform(-0.003, 0.003, 3))
                           for _ in range(2)),
        coulomb_nm=tuple(float(v) for v in rng.uniform(0.02, 0.06, 2)),
        friction_scale=float(rng.uniform(0.7, 1.3)),
        gyro_noise_scale=float(rng.uniform(0.5, 2.0)))


def draws(laws, world: str, runs: int, first_seed: int = 1000,
          modes=('indirect',)) -> list[MonteCarloDraw]:
    """``runs`` draws per law and mode, seeds ``first_seed ..`` (the same seeds for every law
    and mode)."""
    return [draw(law, world, first_seed + i, mode) for mode in modes for law in laws
            for i in range(runs)]


def _scenario_inputs(d: MonteCarloDraw):
    """The truth and the world configuration of a draw."""
    from gimbal_model.params import GimbalParams
    from gimbal_sim.worlds import world_config
    truth = GimbalParams.from_urdf().scaled_inertia(d.inertia_scale)
    for i in range(2):
        truth = truth.with_link(i, com_m=np.array(d.com_offset_m[i]))
        truth = truth.with_joint(i, coulomb_friction_nm=d.coulomb_nm[i])
    cfg = world_config(d.world)
    fr = cfg.friction
    if fr.model != 'nominal':
        fr = dataclasses.replace(fr, coulomb_nm=tuple(d.friction_scale * v for v in fr.coulomb_nm),
                                 static_nm=tuple(d.friction_scale * v for v in fr.static_nm))
    imu = dataclasses.replace(cfg.imu, seed=d.seed, grade='custom',
                              gyro_noise_density_rad_s_sqrt_hz=d.gyro_noise_scale
                              * cfg.imu.gyro_noise_density_rad_s_sqrt_hz)
    motion = dataclasses.replace(cfg.base_motion, vibration_seed=d.seed)
    payload = dataclasses.replace(cfg.payload_imu, seed=d.seed + 1)
    return truth, dataclasses.replace(cfg, friction=fr, imu=imu, base_motion=motion,
                                      payload_imu=payload)


def run_draw(d: MonteCarloDraw, duration_s: float) -> dict:
    """One run of the standard shake for ``d`` (compiled loop): the draw's fields plus
    :data:`RESULT_FIELDS`; a run that raises has ``error`` set (the type and message) and NaN
    figures, and does not raise."""
    from gimbal_loop.experiments import shake_scenario
    out = dataclasses.asdict(d)
    out.update(los_rms_mrad=math.nan, los_max_mrad=math.nan, tracking_rms_mrad=math.nan,
               saturated_fraction=math.nan, wall_s=math.nan, error='')
    t0 = time.perf_counter()
    try:
        truth, world = _scenario_inputs(d)
        r = shake_scenario(d.law, 'tuned', d.mode, duration_s, truth=truth, engine='compiled',
                           world=world)
        los = np.asarray(r.los_error_rad)
        err = np.asarray(r.error_rad)
        out.update(los_rms_mrad=1e3 * float(np.sqrt(np.mean(los ** 2))),
                   los_max_mrad=1e3 * float(np.max(np.abs(los))),
                   tracking_rms_mrad=1e3 * float(np.max(np.sqrt(np.mean(err ** 2, axis=0)))),
                   saturated_fraction=float(np.mean(np.any(r.saturated, axis=1))))
    except Exception as exc:  # noqa: BLE001 - a failed run is a result, reported with its seed
        out['error'] = f'{type(exc).__name__}: {exc}'
    out['wall_s'] = time.perf_counter() - t0
    return out


def _progress(total: int, label: str):
    """A progress bar (tqdm) on a terminal, else a line every 10 %."""
    if sys.stderr.isatty():
        from tqdm import tqdm
        bar = tqdm(total=total, desc=label, unit='run')
        return bar.update, bar.close
    state = {'done': 0, 'next': 0.1}

    def update(n=1):
        state['done'] += n
        if state['done'] >= state['next'] * total or state['done'] == total:
            print(f'{label}: {state["done"]}/{total} runs', file=sys.stderr, flush=True)
            state['next'] += 0.1
    return update, lambda: None


def run_campaign(campaign: list[MonteCarloDraw], duration_s: float, *, executor: str = 'dask',
                 workers: int = 2, scheduler: str | None = None,
                 progress: bool = True) -> list[dict]:
    """Every draw of ``campaign`` as one task; results in the campaign's order.

    ``executor``: ``'dask'`` (dask.distributed: ``scheduler`` the address of a running
    scheduler, else a ``LocalCluster`` of ``workers`` single-threaded worker processes) or
    ``'local'`` (a ``concurrent.futures`` process pool of ``workers``).
    """
    if executor not in ('dask', 'local'):
        raise MonteCarloError(f"executor must be 'dask' or 'local', got {executor!r}")
    if workers < 1 or duration_s <= 0:
        raise MonteCarloError('workers >= 1 and duration_s > 0 required')
    results: list[dict | None] = [None] * len(campaign)
    update, close = _progress(len(campaign), f'monte carlo ({executor})') if progress else \
        (lambda n=1: None, lambda: None)
    if executor == 'local':
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(run_draw, d, duration_s): i for i, d in enumerate(campaign)}
            for fut in as_completed(futures):
                results[futures[fut]] = fut.result()
                update()
        close()
        return results
    from dask.distributed import Client, LocalCluster
    from dask.distributed import as_completed as dask_as_completed
    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=40)
        client = Client(cluster)
    try:
        futures = client.map(run_draw, campaign, duration_s=duration_s, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        for fut in dask_as_completed(futures):
            results[index[fut.key]] = fut.result()
            update()
    finally:
        close()
        client.close()
        if cluster is not None:
            cluster.close()
    return results


def summarize(results: list[dict]) -> list[dict]:
    """Per law and mode: runs, LOS RMS median/p95/max (mrad), runs saturating, failures (with
    seeds)."""
    rows = []
    for law, mode in dict.fromkeys((r['law'], r.get('mode', 'indirect')) for r in results):
        mine = [r for r in results if r['law'] == law and r.get('mode', 'indirect') == mode]
        ok = [r for r in mine if not r['error']]
        los = np.array([r['los_rms_mrad'] for r in ok])
        rows.append(dict(
            law=law, mode=mode, runs=len(mine), failed=len(mine) - len(ok),
            failed_seeds=[r['seed'] for r in mine if r['error']],
            los_rms_median_mrad=float(np.median(los)) if len(los) else math.nan,
            los_rms_p95_mrad=float(np.percentile(los, 95)) if len(los) else math.nan,
            los_rms_max_mrad=float(los.max()) if len(los) else math.nan,
            saturating_runs=int(sum(r['saturated_fraction'] > 0 for r in ok)),
            wall_per_run_s=float(np.median([r['wall_s'] for r in mine]))))
    return rows


def table(rows: list[dict]) -> str:
    """The summary as a Markdown table."""
    lines = ['| law | mode | runs | LOS RMS median / p95 / max (mrad) | saturating | '
             'failed (seeds) | compute per run |', '|---|---|---:|---|---:|---|---:|']
    for r in rows:
        seeds = ', '.join(str(s) for s in r['failed_seeds'][:10])
        lines.append(f"| {r['law']} | {r.get('mode', 'indirect')} | {r['runs']} | "
                     f"{r['los_rms_median_mrad']:.3f} / "
                     f"{r['los_rms_p95_mrad']:.3f} / {r['los_rms_max_mrad']:.3f} | "
                     f"{r['saturating_runs']} | {r['failed']}{f' ({seeds})' if seeds else ''} | "
                     f"{r['wall_per_run_s']:.2f} s |")
    return '\n'.join(lines)


def write_outputs(results: list[dict], rows: list[dict], out_dir: str, meta: dict) -> None:
    """``monte_carlo.csv`` (one line per run), ``monte_carlo.json`` (summary, failures with
    their draws, ``meta``) and ``monte_carlo_hist.png`` (LOS RMS per law) in ``out_dir``."""
    import csv
    os.makedirs(out_dir, exist_ok=True)
    fields = list(results[0].keys())
    with open(os.path.join(out_dir, 'monte_carlo.csv'), 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for r in results:
            w.writerow({k: json.dumps(v) if isinstance(v, tuple) else v for k, v in r.items()})
    failures = [r for r in results if r['error']]
    with open(os.path.join(out_dir, 'monte_carlo.json'), 'w') as f:
        json.dump(dict(meta=meta, summary=rows, failures=failures), f, indent=2)
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4))
    for law, mode in dict.fromkeys((r['law'], r['mode']) for r in results):
        v = [r['los_rms_mrad'] for r in results
             if (r['law'], r['mode']) == (law, mode) and not r['error']]
        if v:
            ax.hist(v, bins=30, histtype='step', linewidth=1.5, label=f'{law}, {mode}')
    ax.set_xlabel('LOS error RMS (mrad)')
    ax.set_ylabel('runs')
    ax.set_title(f"Monte Carlo, {meta['world']} world, {meta['runs_per_law']} runs x "
                 f"{meta['duration_s']} s per law and mode")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, 'monte_carlo_hist.png'), dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    """Command line of ``ros2 run gimbal_loop monte_carlo``; returns the exit status."""
    from gimbal_control.laws import LAW_NAMES
    from gimbal_sim.worlds import WORLDS
    from los_stabilizer.payload_reference import STABILIZATION_MODES
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--runs', type=int, default=100, help='runs per law (default 100)')
    ap.add_argument('--duration', type=float, default=10.0, help='simulated seconds per run')
    ap.add_argument('--laws', nargs='+', default=list(LAW_NAMES), choices=LAW_NAMES)
    ap.add_argument('--world', default='ideal', choices=WORLDS)
    ap.add_argument('--modes', nargs='+', default=['indirect'], choices=STABILIZATION_MODES,
                    help='stabilization modes (default indirect)')
    ap.add_argument('--first-seed', type=int, default=1000)
    ap.add_argument('--executor', choices=('dask', 'local'), default='dask',
                    help='dask.distributed (default) or a local process pool')
    ap.add_argument('--workers', type=int, default=os.cpu_count() or 1,
                    help='worker processes of the LocalCluster or pool (default: the cores)')
    ap.add_argument('--scheduler', default=None,
                    help='address of a running dask scheduler (e.g. tcp://HOST:8786)')
    ap.add_argument('--out', default='analysis/monte_carlo', help='output directory')
    args = ap.parse_args(argv)
    if args.runs < 1 or args.duration <= 0 or args.workers < 1:
        ap.error('--runs >= 1, --duration > 0 and --workers >= 1 required')
    campaign = draws(args.laws, args.world, args.runs, args.first_seed, args.modes)
    t0 = time.perf_counter()
    results = run_campaign(campaign, args.duration, executor=args.executor,
                           workers=args.workers, scheduler=args.scheduler)
    wall = time.perf_counter() - t0
    rows = summarize(results)
    meta = dict(world=args.world, modes=args.modes, runs_per_law=args.runs,
                duration_s=args.duration,
                executor=args.executor, scheduler=args.scheduler, workers=args.workers,
                wall_s=wall, wall_per_run_s=wall / len(campaign))
    write_outputs(results, rows, args.out, meta)
    print(table(rows))
    print(f'{len(campaign)} runs of {args.duration:g} s ({args.executor}'
          f'{", " + args.scheduler if args.scheduler else f", {args.workers} workers"}): '
          f'{wall:.1f} s wall, {wall / len(campaign):.3f} s per run, '
          f'{len(campaign) * args.duration / wall:.0f}x real time in all; outputs in {args.out}')
    for r in results:
        if r['error']:
            print(f"failed: law {r['law']} mode {r['mode']} seed {r['seed']}: {r['error']}",
                  file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
