"""Start-up gate of a loop node: take inputs only once the outputs reach their readers.

A DDS writer sends a sample only to the readers it has *matched*; a reader matched later never
gets it (volatile durability). A loop node that starts consuming its inputs (and so publishing)
before its own publisher is matched to the next node of the loop loses its first output: seen
as the stabilizer's reference 0 reaching the bag recorder but not the controller, which then
waited for it until the simulator's lockstep timeout (a loaded 2-core machine, about one run
in fifty).

:class:`StartGate` holds a node's input subscriptions back until each of its loop publishers
has the number of matched subscriptions it must have (``Publisher.get_subscription_count()``
counts matched readers, not graph entries). Since the simulator in turn waits for those input
subscriptions (``min_subscribers``) before its state 0, the whole loop is matched, end to end,
before its first step.
"""
from __future__ import annotations

import time
from typing import Callable, Sequence

from gimbal_ros.runtime import steady_clock


class StartGate:
    """Calls ``on_open()`` once every ``(publisher, minimum)`` has ``minimum`` matched readers.

    Parameters
    ----------
    node : rclpy.node.Node
        The node (its steady-clock timer polls the counts every 10 ms until the gate opens,
        then is destroyed).
    outputs : sequence of (Publisher, int)
        Each loop publisher and the matched subscriptions it needs.
    on_open : callable
        Creates the node's input subscriptions.
    warn_after_s : float
        Wall time after which a closed gate says, every 5 s, what it still waits for.
    """

    def __init__(self, node, outputs: Sequence[tuple], on_open: Callable[[], None],
                 warn_after_s: float = 2.0):
        self.node, self.outputs, self.on_open = node, tuple(outputs), on_open
        self.warn_after_s = warn_after_s
        self.since = time.monotonic()
        self.last_warn = None
        self.is_open = False
        self.timer = None
        if not self._poll():
            self.timer = node.create_timer(0.01, self._poll, clock=steady_clock())

    def missing(self) -> list[str]:
        """``'topic (have n of m)'`` for each publisher still short of its readers."""
        return [f'{p.topic_name} (have {p.get_subscription_count()} of {m})'
                for p, m in self.outputs if p.get_subscription_count() < m]

    def _poll(self) -> bool:
        if self.is_open:
            return True
        missing = self.missing()
        if missing:
            now = time.monotonic()
            if now - self.since >= self.warn_after_s and (
                    self.last_warn is None or now - self.last_warn >= 5.0):
                self.last_warn = now
                self.node.get_logger().warning('waiting for subscribers before taking inputs: '
                                               + ', '.join(missing))
            return False
        self.is_open = True
        if self.timer is not None:
            self.node.destroy_timer(self.timer)
            self.timer = None
        self.on_open()
        return True
