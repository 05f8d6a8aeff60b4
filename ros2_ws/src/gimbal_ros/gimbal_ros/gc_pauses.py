"""Pauses of Python's cyclic garbage collector as a node's callbacks see them (ROS-free).

A collection runs with the GIL held: while it runs, no callback of the process runs. A 1 kHz
loop therefore misses a cycle per millisecond of collection. :func:`process_gc_pauses` installs
one ``gc.callbacks`` hook per process (composed nodes share it) that times every collection;
the nodes put its figures into their ``/diagnostics`` (:meth:`GcPauses.values`), so that a run
that lost cycles says whether the collector took them. :func:`gimbal_ros.runtime.freeze_heap`
is what keeps the collections short.
"""
from __future__ import annotations

import gc
import time

#: A pause at least this long (s) is counted: a 1 kHz cycle's budget.
LONG_PAUSE_S = 1e-3


class GcPauses:
    """Counts and times the collections of this process (after :meth:`install`).

    Attributes: ``collections`` per generation (0, 1, 2), ``max_s`` the longest pause,
    ``long_pauses`` the pauses of at least ``long_pause_s`` and ``long_total_s`` their sum;
    ``frozen_objects``, what :func:`gimbal_ros.runtime.freeze_heap` froze (set by its caller,
    once). It is not asked of ``gc.get_freeze_count()`` at each report: CPython counts the
    frozen objects by walking their list, 0.5 ms for 150 000 objects, and the walk ran in
    every node's diagnostics, 2.6 % of the composed stack's main thread in lockstep (py-spy).
    """

    def __init__(self, long_pause_s: float = LONG_PAUSE_S):
        if not long_pause_s > 0:
            raise ValueError(f'long_pause_s must be > 0, got {long_pause_s!r}')
        self.long_pause_s = long_pause_s
        self.collections = [0, 0, 0]
        self.max_s = 0.0
        self.long_pauses = 0
        self.long_total_s = 0.0
        self.frozen_objects = 0
        self._t0 = None
        self._installed = False

    def install(self) -> 'GcPauses':
        """Hook into ``gc.callbacks`` (once)."""
        if not self._installed:
            gc.callbacks.append(self._on_gc)
            self._installed = True
        return self

    def uninstall(self) -> None:
        """Stop timing the collections (remove the ``gc.callbacks`` hook)."""
        if self._installed:
            gc.callbacks.remove(self._on_gc)
            self._installed = False

    def _on_gc(self, phase: str, info: dict) -> None:
        if phase == 'start':
            self._t0 = time.perf_counter()
            return
        if self._t0 is None:  # installed during a collection
            return
        pause = time.perf_counter() - self._t0
        self._t0 = None
        self.collections[min(info.get('generation', 0), 2)] += 1
        self.max_s = max(self.max_s, pause)
        if pause >= self.long_pause_s:
            self.long_pauses += 1
            self.long_total_s += pause

    def values(self) -> dict:
        """The diagnostics key values: collections per generation, the longest pause, the long
        pauses' count and total, and the objects frozen out of the collector's reach."""
        return {'gc_collections': '/'.join(str(n) for n in self.collections),
                'gc_pause_max_ms': f'{1e3 * self.max_s:.3f}',
                'gc_pauses_over_1ms': self.long_pauses,
                'gc_pauses_over_1ms_total_ms': f'{1e3 * self.long_total_s:.1f}',
                'gc_frozen_objects': self.frozen_objects}


_process = None


def process_gc_pauses() -> GcPauses:
    """This process's :class:`GcPauses`, installed at the first call."""
    global _process
    if _process is None:
        _process = GcPauses().install()
    return _process
