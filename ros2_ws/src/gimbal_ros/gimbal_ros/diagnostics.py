"""Rolling statistics and the ``/diagnostics`` levels (the messages go out as bytes:
:func:`gimbal_ros.cdr.encode_diagnostic_array`)."""
from __future__ import annotations

import math

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus


class RollingStats:
    """The last ``n`` samples of a quantity in a ring buffer; percentiles on demand.

    :meth:`percentiles` gives what ``np.percentile`` (its default ``linear`` method) gives on
    those samples, from ``np.partition`` at the two ranks around each percentile: 20-40 us on
    5000 samples where ``np.percentile`` over a copied deque took about 250 us. It runs in a
    node's 1 s diagnostics, on the loop's thread, so it is part of some 1 kHz cycle's budget.
    """

    def __init__(self, n: int = 2000):
        if n < 1:
            raise ValueError(f'n must be >= 1, got {n!r}')
        self._buf = np.empty(n)
        self._next = 0       # where the next sample goes
        self._count = 0

    def __len__(self) -> int:
        return self._count

    def add(self, value: float) -> None:
        """Append ``value``, dropping the oldest sample once ``n`` are held."""
        i = self._next
        self._buf[i] = value
        self._next = i + 1 if i + 1 < len(self._buf) else 0
        if self._count < len(self._buf):
            self._count += 1

    def percentiles(self, *ps) -> list[float]:
        """The ``ps`` percentiles (0-100) of the samples held (NaN while there are none)."""
        n = self._count
        if n == 0:
            return [float('nan')] * len(ps)
        ranks = []  # np.percentile's: virtual index (n - 1) q, the ranks below and above it
        for p in ps:
            if not 0.0 <= p <= 100.0:  # NaN too
                raise ValueError(f'percentiles must be within [0, 100], got {list(ps)}')
            position = (p / 100.0) * (n - 1)
            lo = math.floor(position)
            ranks.append((position - lo, lo, min(lo + 1, n - 1)))
        part = np.partition(self._buf[:n], sorted({r for _, lo, hi in ranks for r in (lo, hi)}))
        out = []
        for t, lo, hi in ranks:  # numpy's own interpolation (_lerp), in the same float ops
            a, b = float(part[lo]), float(part[hi])
            diff = b - a
            out.append(b - diff * (1.0 - t) if t >= 0.5 else a + diff * t)
        return out


OK, WARN, ERROR, STALE = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR,
                          DiagnosticStatus.STALE)
