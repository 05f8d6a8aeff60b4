"""A recorded stream of fixed-layout messages read at once, as numpy columns (ROS-free).

The analysis reads seven 1 kHz streams of every bag (about 120 000 messages for 15 s). Decoding
them one by one (rosbags, 10-15 us a message, plus building a row each) took most of the
analysis of a run. The messages of one stream of this stack are all alike: the same names,
frame, layout labels and sequence lengths, only the stamp and the numbers change. So:

1. :func:`gimbal_ros.cdr.message_runs` reads the first message and says where its stamp and
   its runs of doubles lie; every other byte is structure (lengths, strings, padding);
2. if every message has that length and those structure bytes, every message has its numbers
   at those offsets: they are gathered for all messages at once (a byte matrix, one view each);
3. otherwise :func:`read_columns` returns ``None`` and the caller decodes message by message.

So the result is the per-message decoding's, bit for bit, or nothing (tested against rosbags in
``tests/test_bag_columns.py``). No rclpy.
"""
from __future__ import annotations

import numpy as np

from gimbal_ros.cdr import CdrError, message_runs


def read_columns(raws: list, decoder) -> list | None:
    """The numbers of every message of ``raws`` (serialized messages of one type, in order),
    field by field as ``decoder`` reads them (:func:`gimbal_ros.cdr.message_runs`): a stamp
    as an ``(N,)`` array of ``sec + 1e-9 * nanosec`` (s), a run of ``k`` doubles as ``(N, k)``.

    Returns ``None`` when the messages are not all alike (another length, other structure
    bytes, or not a message ``decoder`` reads): decode them one by one then.
    """
    if not raws:
        return None
    first = bytes(raws[0])
    size = len(first)
    if any(len(r) != size for r in raws):
        return None
    try:
        runs = message_runs(decoder, first)
    except CdrError:
        return None
    rows = np.frombuffer(b''.join(raws), dtype=np.uint8).reshape(len(raws), size)
    structure = np.zeros(size, dtype=bool)
    for kind, offset, count in runs:
        if kind == 'structure':
            structure[offset:offset + count] = True
    if not (rows[:, structure] == rows[0, structure]).all():
        return None
    columns = []
    for kind, offset, count in runs:
        if kind == 'structure':
            continue
        block = np.ascontiguousarray(rows[:, offset:offset + 8 * count])
        if kind == 'stamp':
            sec = block[:, :4].copy().view('<i4')[:, 0].astype(float)
            nanosec = block[:, 4:].copy().view('<u4')[:, 0].astype(float)
            columns.append(sec + 1e-9 * nanosec)  # the order of the per-message expression
        else:
            columns.append(block.view('<f8').astype(float))
    return columns
