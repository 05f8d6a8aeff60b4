"""What-if over a recorded run: ``ros2 run gimbal_analysis replay_controller BAG [options]``.

Runs the controller's core (:class:`gimbal_control.core.ControllerCore`, the very step the node
takes per joint state; no node, no DDS) open loop over the bag's recorded joint states and
references and writes what that law and those settings would have commanded beside what was
recorded: the torque difference (RMS and max per axis), the saturation of each, a plot and a
JSON summary. Deterministic: the same bag and settings give the same numbers.

Settings: the controller's parameters as the node takes them, from ``--gains`` (``paper``,
``tuned`` or a parameter file), ``--params-file`` (e.g. the run's scenario and world files,
which set ``model.inertia_scale``, ``gravity_compensation``) and ``-p name:=value``, in that
order. ``--law recorded`` (the default when the bag has ``/gimbal/controller_state``) follows the
law the recorded controller ran, switches included (bumpless, as in the node); a law name runs
that law throughout. Parameters changed during the run (``ros2 param set``, the commander's
overlays) are not in the bag, so a replay sees the settings it is given for the whole run.

Pairing of each joint state with the reference and the torque of its step:

* **lockstep** bags (``/diagnostics`` of the simulator says ``mode: lockstep``; the controller
  ran with ``reference_sync``): the k-th state, reference and torque of the bag belong to step
  k (each stream is recorded in publication order, and the loop produced one of each per
  step). With the same settings the replay gives the recorded torques to rounding (1e-9 N m,
  ``tests/test_replay_controller.py``).
* **real-time** bags (references carry no stamp, and the controller answers the states it gets,
  not every one): each torque is paired with the state and the reference that reproduce the
  errors its ``/gimbal/controller_state`` reports (``e = clamp(q_d - q)``, ``e_dot = qd_d -
  qd`` to 1e-12), searched near the recorder's receive order; failing that (no
  controller_state), with the newest state and reference received before it. The replay steps
  on the answered states only (the controller's ``dt`` spans the ones it skipped); where the
  node's state watchdog published its zero torque (a stall longer than ``state_timeout_s``),
  the replay stops the core as the node did, so the next step restarts with the laws reset.
  A torque also depends on the laws' memory (integrals, adaptation, the last stamp), so an
  exact pair replays to the recorded torque only if every core step since the last (re)start
  was replayed with its own state and reference: a torque that no state was paired with (a
  start-up burst, say) was a step that the replay did not take, and one paired by the receive
  order alone may have been fed another state; the pairs after either, up to the next watchdog
  restart, have no exact history (:func:`exact_history`). The summary says how many pairs
  were identified exactly and how many of them have an exact history, how many watchdog stops
  there were and how far the replay is from the record; ``replay_pairs.csv`` lists, per
  state, the reference and torque it was paired with.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

import numpy as np

from gimbal_control.core import imu_sample_for, make_controller_core
from gimbal_control.laws import LAW_NAMES, LAWS, ControllerConfigError
from gimbal_control.laws.settings import GAIN_SETS, gain_file, read_parameter_file
from gimbal_model.rotations import quaternion_matrix

from .bag_io import read_bag

LAW_BY_CODE = {info.code: name for name, info in LAWS.items()}


class ReplayError(ValueError):
    """A bag or a setting the replay cannot use (the message says why)."""


def controller_values(gains: str | None = None, params_files=(), overrides=()) -> dict:
    """The controller's flat parameter values: ``gains`` (a shipped set or a file), then each
    of ``params_files``, then ``overrides`` (``name:=value`` strings, YAML-typed values)."""
    import yaml
    values: dict = {}
    files = ([gain_file(gains) if gains in GAIN_SETS else gains] if gains else []) + \
        list(params_files)
    for path in files:
        try:
            values.update(read_parameter_file(path))
        except ControllerConfigError:
            continue  # a file with no section for the controller (e.g. the simulator's world)
    for item in overrides:
        name, sep, raw = item.partition(':=')
        if not sep or not name:
            raise ReplayError(f'-p {item!r}: expected name:=value')
        values[name] = yaml.safe_load(raw)
    return values


def _imu_samples(path: str) -> dict:
    """``{stamp_ns: (R_hat, specific force)}`` of the bag's ``/gimbal/base_imu``."""
    from rosbags.highlevel import AnyReader
    out = {}
    with AnyReader([Path(path)]) as reader:
        conns = [c for c in reader.connections if c.topic == '/gimbal/base_imu']
        if not conns:
            raise ReplayError(f'{path}: gravity_compensation needs /gimbal/base_imu, not in the '
                              'bag')
        for conn, _, raw in reader.messages(connections=conns):
            m = reader.deserialize(raw, conn.msgtype)
            o, a = m.orientation, m.linear_acceleration
            out[m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec] = (
                quaternion_matrix(o.x, o.y, o.z, o.w), np.array([a.x, a.y, a.z], dtype=float))
    return out


#: Receive-order window (messages) searched for a torque's state and reference in real time.
PAIR_WINDOW = 60


def _controller_state_per_torque(d):
    """``/gimbal/controller_state`` row per torque (NaN rows where none), or None.

    The controller publishes both per step, torque first; the state only while it has a
    subscriber (a recorder may miss the first few), and the watchdog's zero torques have none.
    Rows are aligned by the torque they carry (their ``tau_*`` fields are the very values of
    the torque message), in order."""
    if not len(d.ctl) or not len(d.tau):
        return None
    out = np.full((len(d.tau), d.ctl.shape[1]), np.nan)
    i = 0
    for row in d.ctl:
        while i < len(d.tau) and not np.array_equal(d.tau[i], row[5:7]):
            i += 1
        if i == len(d.tau):
            break
        out[i] = row
        i += 1
    return out


def watchdog_stops(d, ctl) -> np.ndarray:
    """Per torque of the bag ``d``: was it the state watchdog's zero torque (the node's
    ``state_timeout_s``: zero torque, the core stopped; its next step restarts with ``dt = 0``
    and the laws reset)? Such a torque is exactly zero and has no controller_state (``ctl``,
    from :func:`_controller_state_per_torque`) although an earlier torque had one (before the
    first, the recorder may simply not have been subscribed yet)."""
    stops = np.zeros(len(d.tau), dtype=bool)
    if ctl is None:
        return stops
    has_state = np.all(np.isfinite(ctl), axis=1)
    if not has_state.any():
        return stops
    first = int(np.argmax(has_state))
    stops[first:] = ~has_state[first:] & np.all(d.tau[first:] == 0.0, axis=1)
    return stops


def pair_steps(d, lockstep: bool, max_error_rad: float = math.inf):
    """``(reference index, torque index, exact, stops)``: per joint state of the bag ``d`` the
    reference and the torque of its step (-1: none; ``exact``: the pair was identified from the
    controller's own output, see below); per torque, :func:`watchdog_stops` (real time)."""
    n = len(d.js_t)
    if lockstep:
        if len(d.ref) < n or len(d.tau) < n:
            raise ReplayError(f'lockstep bag with {n} joint states but {len(d.ref)} references '
                              f'and {len(d.tau)} torques: not one per step')
        # In lockstep the watchdog runs on sim time, which waits for the loop: it never trips.
        return (np.arange(n), np.arange(n), np.ones(n, dtype=bool),
                np.zeros(len(d.tau), dtype=bool))
    # Real time. First guess by the recorder's receive times: the torque answers the newest
    # state received before it, computed with the newest reference received before it. Then,
    # where /gimbal/controller_state (published with each torque) is in the bag, the pair that
    # reproduces its errors exactly: e = clamp(q_d - q) and e_dot = qd_d - qd of one state and
    # one reference within PAIR_WINDOW messages of the guess.
    tau_idx, ref_idx, exact = np.full(n, -1), np.full(n, -1), np.zeros(n, dtype=bool)
    k_guess = np.searchsorted(d.js_rx, d.tau_t, side='right') - 1
    j_guess = np.searchsorted(d.ref_t, d.tau_t, side='right') - 1
    ctl = _controller_state_per_torque(d)
    stops = watchdog_stops(d, ctl)
    refs = np.vstack((np.concatenate((d.q[0], np.zeros(4)))[None, :], d.ref.reshape(-1, 6)))
    last_k = -1
    for i in range(len(d.tau)):
        if stops[i]:
            continue  # the watchdog's zero torque answers no state
        k, j, found = k_guess[i], j_guess[i], False
        if ctl is not None and np.all(np.isfinite(ctl[i])):
            ks = np.arange(max(last_k + 1, k - PAIR_WINDOW), min(n, k + PAIR_WINDOW + 1))
            # Candidates: the references near the guess, and -1, the hold of the first state's
            # position that the node commands before its first reference.
            js = np.arange(max(-1, j - PAIR_WINDOW), min(len(d.ref), j + PAIR_WINDOW + 1))
            if len(ks) and len(js):
                ref = refs[js + 1]
                e = np.clip(ref[None, :, 0:2] - d.q[ks][:, None, :], -max_error_rad,
                            max_error_rad)
                e_dot = ref[None, :, 2:4] - d.qd[ks][:, None, :]
                hit = (np.abs(e - ctl[i, 1:3]).max(axis=2) <= 1e-12) & \
                    (np.abs(e_dot - ctl[i, 3:5]).max(axis=2) <= 1e-12)
                where = np.argwhere(hit)
                if len(where):
                    a, b = where[0]
                    k, j, found = ks[a], js[b], True
        if k < 0 or k <= last_k or tau_idx[k] >= 0:
            continue  # no state for this torque (or already answered)
        tau_idx[k], ref_idx[k], exact[k] = i, j, found
        last_k = k
    return ref_idx, tau_idx, exact, stops


def exact_history(tau_idx, exact, stops, n_torques: int) -> np.ndarray:
    """Per torque: was every core step since the node's last (re)start replayed with its own
    state and reference? A torque that is not a watchdog stop (``stops``,
    :func:`watchdog_stops`) was a step of the node's core; unless a state was paired with it
    exactly (``tau_idx``: per state the torque it was paired with, -1 none; ``exact`` per state)
    the replay did not take that step as the node did, and the laws' memory may differ from
    there to the next stop."""
    paired = np.zeros(n_torques, dtype=bool)
    paired[tau_idx[(tau_idx >= 0) & exact]] = True
    ok = np.zeros(n_torques, dtype=bool)
    broken = False
    for i in range(n_torques):
        if stops[i]:
            broken = False  # the core restarts: no memory
        elif not paired[i]:
            broken = True
        else:
            ok[i] = not broken
    return ok


def replay(path: str, law: str = 'recorded', values: dict | None = None) -> dict:
    """Replay the bag at ``path`` (module docstring); returns the arrays and the summary."""
    d = read_bag(path, progress=False)
    if not len(d.js_t):
        raise ReplayError(f'{path}: no /gimbal/joint_states')
    if not len(d.ref):
        raise ReplayError(f'{path}: no /gimbal/joint_reference to replay against')
    mode = d.sim_status.get('mode', 'unknown')
    lockstep = mode == 'lockstep'
    values = dict(values or {})
    recorded_law = None
    if law == 'recorded':
        if not len(d.ctl):
            raise ReplayError(f'{path}: no /gimbal/controller_state to take the recorded law '
                              f'from; give --law one of {LAW_NAMES}')
        recorded_law = np.rint(d.ctl[:, 0]).astype(int)
        values['controller'] = LAW_BY_CODE[int(recorded_law[0])]
    elif law not in LAW_NAMES:
        raise ReplayError(f'--law {law!r}: one of {LAW_NAMES} or recorded')
    else:
        values['controller'] = law
    try:
        core = make_controller_core(values)
    except ControllerConfigError as exc:
        raise ReplayError(f'invalid controller settings: {exc}') from None
    imu = _imu_samples(path) if core.gravity.active else {}
    limit = float(core.selector.settings.common.max_position_error_rad)
    ref_idx, tau_idx, exact, stops = pair_steps(d, lockstep, limit)
    n = len(d.js_t)
    # Real time: the controller stepped only on the states it answered (its dt spans the
    # skipped ones), so the replay steps on those; lockstep answers every state.
    steps = np.flatnonzero(tau_idx >= 0) if not lockstep else np.arange(n)
    tau = np.zeros((n, 2))
    sat = np.zeros((n, 2), dtype=bool)
    laws_run = []
    held = None
    last_i = -1
    for k in steps:
        law_at = tau_idx[k] if not lockstep else k
        if stops[last_i + 1:law_at].any():
            core.stop()  # the node's watchdog stopped the core between these steps
        last_i = law_at
        if recorded_law is not None and 0 <= law_at < len(recorded_law):
            name = LAW_BY_CODE[int(recorded_law[law_at])]
            if name != core.selector.active_name:
                core.selector.select(name)
        laws_run.append(core.selector.active_name)
        j = ref_idx[k]
        state = (d.q[k], d.qd[k])
        if j < 0:  # no reference yet: the node holds the position of its first state
            if held is None:
                held = (d.q[k].copy(), np.zeros(2), np.zeros(2))
            reference = held
        else:
            r = d.ref[j]
            reference = (r[0:2], r[2:4], r[4:6])
        sample = imu_sample_for(imu, int(round(d.js_t[k] * 1e9)))[0] if imu else None
        step = core.step(float(d.js_t[k]), state, reference, sample)
        tau[k] = step.torque_nm
        sat[k] = step.output.saturated
    have = tau_idx >= 0
    tau[~have] = np.nan
    recorded = np.full((n, 2), np.nan)
    recorded[have] = d.tau[tau_idx[have]]
    diff = tau[have] - recorded[have]
    effort = np.asarray(core.selector.settings.common.torque_limit_nm, dtype=float)
    rec_sat = np.abs(recorded[have]) >= effort - 1e-12
    summary = {
        'bag': str(path), 'mode': mode, 'law': law if recorded_law is None else 'recorded',
        'laws_run': sorted(set(laws_run)), 'states': int(n), 'paired': int(have.sum()),
        'torque_difference_rms_nm': np.sqrt(np.mean(diff ** 2, axis=0)).tolist() if len(diff)
        else [float('nan')] * 2,
        'torque_difference_max_nm': np.abs(diff).max(axis=0).tolist() if len(diff)
        else [float('nan')] * 2,
        'replay_saturation_fraction': float(sat[have].any(axis=1).mean()) if have.any() else 0.0,
        'recorded_saturation_fraction': float(rec_sat.any(axis=1).mean()) if len(diff) else 0.0,
        'pairing': 'step index (lockstep)' if lockstep else
        "the controller_state's errors, near the recorder's receive order (real time)",
    }
    if not lockstep:
        ok = (ref_idx >= 0) & have
        age = (d.js_rx[ok] - d.ref_t[ref_idx[ok]]) * 1e3
        summary['reference_age_ms_p50_p99'] = (np.percentile(age, [50, 99]).tolist()
                                               if len(age) else [float('nan')] * 2)
        summary['states_without_torque'] = int(n - have.sum())
        summary['pairs_identified_exactly'] = int(exact.sum())
        summary['watchdog_stops'] = int(stops.sum())
        history = np.zeros(n, dtype=bool)
        history[have] = exact_history(tau_idx, exact, stops, len(d.tau))[tau_idx[have]]
        history &= exact
        summary['exact_pairs_with_exact_history'] = int(history.sum())
        if exact.any():
            ex = exact[have]
            summary['torque_difference_max_nm_exact_pairs'] = np.abs(diff[ex]).max(
                axis=0).tolist()
        if history.any():
            summary['torque_difference_max_nm_exact_history'] = np.abs(
                diff[history[have]]).max(axis=0).tolist()
    pairs = np.column_stack((d.js_t, d.js_rx, exact, ref_idx,
                             np.where(ref_idx >= 0, d.ref_t[np.maximum(ref_idx, 0)], np.nan),
                             tau_idx,
                             np.where(tau_idx >= 0, d.tau_t[np.maximum(tau_idx, 0)], np.nan)))
    return {'summary': summary, 't_s': d.js_t, 'replayed_nm': tau, 'recorded_nm': recorded,
            'replay_saturated': sat, 'pairs': pairs}


def plot(result: dict, out_png: str) -> None:
    """Replayed against recorded torque per axis, and their difference, saved to ``out_png``."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    t, rep, rec = result['t_s'], result['replayed_nm'], result['recorded_nm']
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for i, axis in enumerate(('azimuth', 'elevation')):
        axes[i].plot(t, rec[:, i], 'k-', lw=1.0, label='recorded')
        axes[i].plot(t, rep[:, i], 'r--', lw=0.8, label='replayed')
        axes[i].set_ylabel(f'{axis} torque (N m)')
        axes[i].legend(loc='upper right')
        axes[i].grid(True, alpha=0.3)
    axes[2].plot(t, (rep - rec) * 1e3, lw=0.8)
    axes[2].set_ylabel('replayed - recorded (mN m)')
    axes[2].set_xlabel('joint-state stamp (s)')
    axes[2].grid(True, alpha=0.3)
    s = result['summary']
    fig.suptitle(f"replay of {Path(s['bag']).name}: law {s['law']} ({', '.join(s['laws_run'])})")
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    """Command line of ``ros2 run gimbal_analysis replay_controller``; returns the status."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog='\n'.join(__doc__.splitlines()[2:]))
    ap.add_argument('bag', help='rosbag2 folder (MCAP or sqlite3)')
    ap.add_argument('--law', default='recorded',
                    help=f"recorded (follow the bag's controller_state) or one of {LAW_NAMES}")
    ap.add_argument('--gains', default='tuned',
                    help='paper | tuned (default, as run_stack.sh) | a parameter file')
    ap.add_argument('--params-file', action='append', default=[],
                    help='ROS 2 parameter file (repeatable), e.g. the scenario and world')
    ap.add_argument('-p', dest='overrides', action='append', default=[], metavar='NAME:=VALUE',
                    help='a controller parameter (repeatable), e.g. -p robust.rho:=20.0')
    ap.add_argument('--out', default=None, help='output folder (default BAG/../replay)')
    ap.add_argument('--no-plot', action='store_true')
    args = ap.parse_args(argv)
    try:
        values = controller_values(args.gains, args.params_file, args.overrides)
        result = replay(args.bag, args.law, values)
    except (ReplayError, FileNotFoundError) as exc:
        print(f'replay_controller: {exc}', file=sys.stderr)
        return 2
    out = args.out or os.path.join(os.path.dirname(os.path.abspath(args.bag)), 'replay')
    os.makedirs(out, exist_ok=True)
    s = result['summary']
    s['settings'] = values
    with open(os.path.join(out, 'replay.json'), 'w', encoding='utf-8') as fh:
        json.dump(s, fh, indent=2, default=str)
    if not args.no_plot:
        plot(result, os.path.join(out, 'replay.png'))
    rms, mx = s['torque_difference_rms_nm'], s['torque_difference_max_nm']
    print(f"replay {s['bag']} ({s['mode']}, pairing by {s['pairing']}): law {s['law']} "
          f"{s['laws_run']}, {s['paired']} of {s['states']} states paired")
    print(f'  replayed - recorded torque: RMS az {rms[0]:.3e} el {rms[1]:.3e} N m, max az '
          f'{mx[0]:.3e} el {mx[1]:.3e} N m')
    print(f"  saturated: replay {100 * s['replay_saturation_fraction']:.2f} %, recorded "
          f"{100 * s['recorded_saturation_fraction']:.2f} % of the states")
    if 'reference_age_ms_p50_p99' in s:
        age = s['reference_age_ms_p50_p99']
        print(f"  real time: {s['pairs_identified_exactly']} of {s['paired']} pairs identified "
              f"exactly from the controller's output (max difference there "
              f"{s.get('torque_difference_max_nm_exact_pairs', ['-', '-'])} N m; "
              f"{s['exact_pairs_with_exact_history']} of them with every core step before "
              f"them replayed: max difference "
              f"{s.get('torque_difference_max_nm_exact_history', ['-', '-'])} N m); "
              f"{s['states_without_torque']} states without a torque (skipped by the "
              f"controller); reference age at the state p50 {age[0]:.2f} ms, p99 "
              f"{age[1]:.2f} ms (per state: replay_pairs.csv)")
    np.savetxt(os.path.join(out, 'replay_pairs.csv'), result['pairs'], delimiter=',',
               fmt='%.9f', header='state_stamp_s,state_received_s,exact,reference_index,'
               'reference_received_s,torque_index,torque_received_s', comments='')
    print(f'  wrote {out}/replay.json, replay_pairs.csv' + ('' if args.no_plot else
                                                            ' and replay.png'))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
