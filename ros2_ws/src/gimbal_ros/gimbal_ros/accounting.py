"""Message accounting: what a node published, and what a stamped stream is missing.

Two halves of one guarantee. Every node of the loop counts what it publishes and prints the
counts when it stops (:func:`format_published`, one line ``published: /topic=N ...``); the bag
recorder counts what it stored and, for each stream that carries a stamp, the gaps it can see
in the stamps (:class:`StampGapCounter`). In lockstep the two must agree exactly; in real time
the gaps say how much the recorder (or the machine) lost, instead of losing it silently.

ROS-free: plain integers and bytes.
"""
from __future__ import annotations

import re
import struct

#: The bag recorder's progress (rosgraph_msgs/Clock): the stamp of the newest joint state it has
#: taken. The lockstep simulator keeps within a window of it (lossless recording).
PROGRESS_TOPIC = '/bag_recorder/progress'
#: ``custom_data`` key of the recorder's accounting in a bag's ``metadata.yaml`` (JSON).
ACCOUNTING_KEY = 'gimbal_servo/stream_accounting'
#: The prefix of the line a node prints at shutdown with its published counts.
PUBLISHED_PREFIX = 'published:'
_PUBLISHED_RE = re.compile(r'published:((?: \S+=\d+)+)')

_STAMP = struct.Struct('<iI')       # builtin_interfaces/Time: int32 sec, uint32 nanosec
_LAST_DOUBLE = struct.Struct('<d')


def format_published(counts: dict[str, int]) -> str:
    """``published: /a=1 /b=2`` (sorted by topic)."""
    return PUBLISHED_PREFIX + ''.join(f' {t}={n}' for t, n in sorted(counts.items()))


def parse_published(text: str) -> dict[str, int]:
    """Every ``published:`` line in ``text`` (a node's log), merged into ``{topic: count}``."""
    out: dict[str, int] = {}
    for match in _PUBLISHED_RE.finditer(text):
        for item in match.group(1).split():
            topic, _, n = item.rpartition('=')
            out[topic] = out.get(topic, 0) + int(n)
    return out


def header_stamp_ns(raw: bytes) -> int:
    """Stamp (ns) of a CDR-serialized message that starts with a ``builtin_interfaces/Time``
    (``std_msgs/Header`` first, as JointState and Imu, or ``rosgraph_msgs/Clock``).

    The 4-byte CDR encapsulation header is followed by ``int32 sec, uint32 nanosec``
    (little-endian, the only encoding rmw_fastrtps writes here).
    """
    sec, nanosec = _STAMP.unpack_from(raw, 4)
    return sec * 1_000_000_000 + nanosec


def last_double_stamp_ns(raw: bytes) -> int:
    """Stamp (ns) carried as the last ``float64`` of a ``Float64MultiArray`` (``/los/error``'s
    ``stamp_s``): the array's data sequence ends the message."""
    return int(round(_LAST_DOUBLE.unpack_from(raw, len(raw) - 8)[0] * 1e9))


class StampGapCounter:
    """Counts the samples missing from a periodic stamped stream, from the stamps alone.

    The period is the smallest positive stamp step seen so far (the stream's own rate: no
    configuration). A step of ``n`` periods (``n >= 2``, rounded) counts ``n - 1`` missing
    samples; a stamp that does not advance counts as out of order. Counts found before the
    period is known (the first steps) are re-evaluated when a smaller period appears.
    """

    __slots__ = ('count', 'missing', 'out_of_order', 'first_ns', 'last_ns', 'period_ns',
                 '_steps')

    def __init__(self) -> None:
        self.count = 0
        self.missing = 0
        self.out_of_order = 0
        self.first_ns: int | None = None
        self.last_ns: int | None = None
        self.period_ns: int | None = None
        self._steps: list[int] = []   # steps seen while the period could still shrink

    def add(self, stamp_ns: int) -> int:
        """Account one sample; return how many samples this one shows to be missing."""
        self.count += 1
        last, self.last_ns = self.last_ns, stamp_ns
        if last is None:
            self.first_ns = stamp_ns
            return 0
        step = stamp_ns - last
        if step <= 0:
            self.out_of_order += 1
            self.last_ns = last
            return 0
        if self.period_ns is None or step < self.period_ns:
            self.period_ns = step
            if len(self._steps) < 64:  # early steps: recount with the smaller period
                self._steps.append(step)
                self.missing = sum(self._gap(s) for s in self._steps)
                return 0
        elif len(self._steps) < 64:
            self._steps.append(step)
        gap = self._gap(step)
        self.missing += gap
        return gap

    def _gap(self, step: int) -> int:
        return max(int(round(step / self.period_ns)) - 1, 0)

    def summary(self) -> dict:
        """Plain-data summary (JSON-able)."""
        return {'stored': self.count, 'missing': self.missing,
                'out_of_order': self.out_of_order,
                'period_s': None if self.period_ns is None else self.period_ns * 1e-9,
                'first_stamp_s': None if self.first_ns is None else self.first_ns * 1e-9,
                'last_stamp_s': None if self.last_ns is None else self.last_ns * 1e-9}
