"""Honest real time, ROS-free: which steps were late or stale, and whether the run was valid.

A step is *late* when it ended after the next step's slot (``lag > 0``; a slot the stepping
skipped is a late step too) and *stale* when it was integrated with no torque received since
the previous joint state. A run is valid real time when the late-or-stale steps (a step that
is both counts once) are at most ``max_invalid_fraction`` of all steps. Lockstep runs have no
deadlines: their validity is ``None``.
"""
from __future__ import annotations

from dataclasses import dataclass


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
