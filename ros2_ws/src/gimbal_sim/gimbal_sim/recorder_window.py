"""Lossless lockstep, ROS-free: the simulator never runs more than a window ahead of the bag
recorder.

The recorder reports the stamp of the newest joint state it has taken
(``/bag_recorder/progress``). While a recorder is present, step ``k + 1`` may be published only
if ``k + 1 - recorded_k <= window_steps``. Every stream of the loop is produced at the step
rate in answer to the joint states, so no queue on the way (writer history 1000, recorder
reader 5000) holds more than about the window: nothing is overwritten however slow the
recorder is, and the window costs nothing while it keeps up. A recorder that takes nothing for
``timeout_s`` (wall) is given up (an error, counted): never a deadlock.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class RecorderWindow:
    """The window's state; ``now`` arguments are wall-clock seconds (monotonic)."""

    window_steps: int = 100
    timeout_s: float = 10.0
    present: bool = False
    recorded_k: int = -1        #: newest step whose joint state the recorder has taken
    blocked: bool = False
    blocked_since: float = 0.0
    waits: int = 0              #: times the window made the simulator wait
    timeouts: int = 0           #: times it stopped waiting (``timeout_s``)
    given_up: bool = False

    def may_step(self, k_next: int, now: float) -> bool:
        """Whether step ``k_next`` may go out; if not, the window is blocked until
        :meth:`progress` or :meth:`supervise` says to resume."""
        if self.present and k_next - self.recorded_k > self.window_steps:
            if not self.blocked:
                self.blocked, self.blocked_since = True, now
                self.waits += 1
            return False
        self.blocked = False
        return True

    def progress(self, k: int) -> bool:
        """The recorder has taken step ``k``; returns whether a blocked simulator may retry."""
        self.recorded_k = max(self.recorded_k, k)
        self.present = not self.given_up
        return self.blocked

    def supervise(self, publisher_present: bool, now: float) -> str:
        """Periodic check; returns ``'appeared'``, ``'gone'`` (retry: not waited for),
        ``'timeout'`` (given up: retry), ``'waiting'`` (blocked for over 1 s) or ``''``."""
        present = publisher_present and not self.given_up
        event = 'appeared' if present and not self.present else ''
        self.present = present
        if not self.blocked:
            return event
        waited = now - self.blocked_since
        if not present:
            return 'gone'
        if waited > self.timeout_s:
            self.timeouts += 1
            self.present, self.given_up, self.blocked = False, True, False
            return 'timeout'
        return 'waiting' if waited > 1.0 else event
