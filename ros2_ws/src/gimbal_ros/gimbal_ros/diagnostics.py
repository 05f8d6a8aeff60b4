"""Rolling statistics and DiagnosticStatus construction."""
from __future__ import annotations

from collections import deque

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue


class RollingStats:
    """Last ``n`` samples of a quantity; percentiles on demand (allocation only when asked)."""

    def __init__(self, n: int = 2000):
        self.values = deque(maxlen=n)

    def add(self, value: float) -> None:
        self.values.append(value)

    def percentiles(self, *ps) -> list[float]:
        if not self.values:
            return [float('nan')] * len(ps)
        return [float(v) for v in np.percentile(np.fromiter(self.values, float), ps)]


def diagnostic_array(stamp, name: str, hardware_id: str, level: bytes, message: str,
                     values: dict) -> DiagnosticArray:
    status = DiagnosticStatus(level=level, name=name, message=message,
                              hardware_id=hardware_id,
                              values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
    arr = DiagnosticArray()
    arr.header.stamp = stamp
    arr.status = [status]
    return arr


OK, WARN, ERROR, STALE = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR,
                          DiagnosticStatus.STALE)
