"""Honest real time, ROS-free: which steps were late or stale, and whether the run was valid.

A step is *late* when it ended after the next step's slot (``lag > 0``; a slot the stepping
skipped is a late step too) and *stale* when it was integrated with no torque received since
the previous joint state. A run is valid real time when the late-or-stale steps (a step that
is both counts once) are at most ``max_invalid_fraction`` of all steps. Lockstep runs have no
deadlines: their validity is ``None``.

Stepped from an executor's periodic timer, the slots are the timer's own: rcl skips the slots
a late dispatch has passed and keeps the timer's phase (``rcl_timer_call``), which
:class:`TimerSlots` follows from the timer's next-call times.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

#: A reading of a timer's next call whose clock bracket is this tight is taken at once (s).
TIGHT_BRACKET_S = 20e-6


@dataclass
class StepAccounting:
    """Counters of one run (updated by the simulator node's stepping paths)."""

    max_invalid_fraction: float = 0.001
    lockstep: bool = False
    stale_steps: int = 0
    overruns: int = 0          #: late steps
    invalid_steps: int = 0     #: late or stale steps
    lockstep_timeouts: int = 0
    last_step_stale: bool = False

    def count_step(self, stale: bool) -> None:
        """A step was integrated; ``stale``: with no torque since the last joint state."""
        self.last_step_stale = stale
        if stale:
            self.stale_steps += 1

    def count_lateness(self, lag_s: float, missed: int = 0) -> None:
        """The step just taken ended ``lag_s`` after the next slot (late if > 0); ``missed``
        further slots were skipped (late steps too). Invalid when late or stale."""
        if lag_s > 0 or self.last_step_stale:
            self.invalid_steps += 1 + missed
        if lag_s > 0:
            self.overruns += 1 + missed

    def validity(self, steps: int) -> tuple[bool | None, float]:
        """``(valid, invalid fraction)`` after ``steps`` steps; valid is None in lockstep."""
        fraction = self.invalid_steps / max(steps, 1)
        if self.lockstep:
            return None, fraction
        return fraction <= self.max_invalid_fraction, fraction

    def invalid_whatever_follows(self, steps: int, planned_steps: int | None = None) -> bool:
        """True once a run that has taken ``steps`` steps of ``planned_steps`` in all cannot end
        valid: its late or stale steps already exceed ``max_invalid_fraction`` of the whole
        run. A run that is over its limit so far but may still end within it (a late start-up
        burst early in a long run) is not. Without a planned end (``None``), or once it is
        over, the whole run is the steps taken so far. Never in lockstep."""
        if self.lockstep:
            return False
        whole = steps if planned_steps is None else max(steps, planned_steps)
        return self.invalid_steps > self.max_invalid_fraction * whole


@dataclass
class TimerSlots:
    """The slots of a periodic rcl timer, from the time its next call is due after each
    dispatch (``now + Timer.time_until_next_call()``, read in the callback).

    A dispatch at ``t`` serves the slot that was due, and rcl moves the next call to the first
    slot after ``t``: the slots in between are skipped, never called. A step that follows a
    skip is on the timer's schedule again, not late.

    Attributes
    ----------
    period_s : float
        The timer's period (s).
    due_s : float
        When the first call is due (s, the clock of the readings).
    """

    period_s: float
    due_s: float

    def tick(self, next_due_s: float) -> tuple[float, int]:
        """A call was dispatched, after which the next call is due at ``next_due_s``.

        Returns
        -------
        slot_s : float
            The slot this call served (when it was due).
        skipped : int
            The slots rcl skipped after it: ``round((next_due_s - slot_s) / period_s) - 1``,
            at least 0.
        """
        slot = self.due_s
        skipped = max(0, round((next_due_s - slot) / self.period_s) - 1)
        self.due_s = next_due_s
        return slot, skipped


def timer_next_due_s(time_until_next_call_ns: Callable[[], int | None],
                     clock_s: Callable[[], float] = time.perf_counter,
                     tries: int = 3) -> float:
    """When a timer's next call is due, on ``clock_s`` (``time.perf_counter``: CLOCK_MONOTONIC,
    the steady clock rcl's timer reads).

    rcl gives only the time left, ``r = next_call - now_rcl``, read at some instant inside the
    bracket ``[t_0, t_1]`` of two readings of ``clock_s``, so

    ``due = t_0 + r + (t_1 - t_0) / 2``, with an error of at most ``(t_1 - t_0) / 2``.

    A preemption inside the bracket widens it (seen: a single reading 145 µs early on a loaded
    machine, just after the node's creation, which shifted every later slot of the timer);
    of up to ``tries`` readings the tightest is used, the first under
    :data:`TIGHT_BRACKET_S` at once.

    Parameters
    ----------
    time_until_next_call_ns : callable
        ``Timer.time_until_next_call`` (ns; None for a cancelled timer, read as 0).
    clock_s : callable
        The clock of the result (s).
    tries : int
        Readings at most (>= 1).

    Returns
    -------
    float
        The next call's due time (s, on ``clock_s``).
    """
    if tries < 1:
        raise ValueError(f'tries must be at least 1, got {tries}')
    best_bracket, best_due = float('inf'), 0.0
    for _ in range(tries):
        t0 = clock_s()
        left_ns = time_until_next_call_ns() or 0
        t1 = clock_s()
        if t1 - t0 < best_bracket:
            best_bracket, best_due = t1 - t0, t0 + 1e-9 * left_ns + 0.5 * (t1 - t0)
        if best_bracket <= TIGHT_BRACKET_S:
            break
    return best_due
