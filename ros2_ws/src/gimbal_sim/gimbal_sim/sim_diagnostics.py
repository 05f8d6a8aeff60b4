"""The simulator's ``/diagnostics`` status: level, message and key values (ROS-free)."""
from __future__ import annotations

from gimbal_ros.diagnostics import ERROR, OK, WARN
from gimbal_ros.gc_pauses import process_gc_pauses


def planned_steps(node) -> int | None:
    """The steps of the whole run (``duration_s`` at the step rate), ``None`` without an end."""
    duration = node.values['duration_s']
    return round(duration / node.sim.dt) if duration > 0 else None


def plant_status(node, elapsed_wall_s: float) -> tuple[int, str, dict]:
    """``(level, message, values)`` of the simulator node's state now: ERROR when the run cannot
    be valid real time any more (over its limit at the end, or so far beyond it that the rest
    of the run cannot bring it back; a run without a planned end: over it so far), WARN while
    it is over the limit so far but may still end valid, and after a lockstep or command
    timeout."""
    sim, acc, window = node.sim, node.accounting, node.window
    p50, p99 = node.step_period.percentiles(50, 99)
    valid, fraction = acc.validity(sim.k)
    level = OK if acc.lockstep_timeouts == 0 and not sim.command_timed_out else WARN
    message = 'command timed out' if sim.command_timed_out else 'running'
    if valid is False:
        planned = None if node.finished else planned_steps(node)
        so_far = (f'{100 * fraction:.3f} % of steps so far late or stale (limit '
                  f'{100 * acc.max_invalid_fraction:.3f} %')
        if acc.invalid_whatever_follows(sim.k, planned):
            level = ERROR
            message = f'real time not held: {so_far})'
        else:
            level = WARN
            message = (f'real time at risk: {so_far} of the {planned} steps of the run: '
                       f'{int(acc.max_invalid_fraction * planned)} allowed)')
    if node.finished:
        message = 'done; ' + message
    values = {'mode': node.values['mode'], 'world': node.values['world'],
              'sim_time_s': f'{sim.t_s:.3f}', 'steps': sim.k,
              'sim_per_wall': f'{sim.t_s / max(elapsed_wall_s, 1e-9):.3f}',
              'step_period_p50_s': f'{p50:.6f}', 'step_period_p99_s': f'{p99:.6f}',
              'overruns': acc.overruns, 'lockstep_timeouts': acc.lockstep_timeouts,
              'stale_steps': acc.stale_steps, 'invalid_steps': acc.invalid_steps,
              'recorder_waits': window.waits, 'recorder_timeouts': window.timeouts,
              'invalid_fraction': f'{fraction:.6f}',
              'valid_realtime': 'n/a' if valid is None else str(valid).lower(),
              'finished': str(node.finished).lower(), **process_gc_pauses().values()}
    return level, message, values


def summary(node) -> str:
    """The log line of a finished run."""
    acc, sim = node.accounting, node.sim
    return (f'done: {sim.k} steps, {sim.t_s:.3f} s of sim time, {acc.lockstep_timeouts} lockstep '
            f'timeouts, {acc.overruns} overruns, {acc.stale_steps} stale steps, '
            f'{acc.invalid_steps} late or stale, {node.window.waits} waits for the recorder, '
            f'valid_realtime {acc.validity(sim.k)[0]}')
