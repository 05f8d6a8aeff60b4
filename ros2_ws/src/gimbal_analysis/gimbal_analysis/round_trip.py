"""A bag against its played-back copy: payloads in order, and the timing error (ROS-free).

A bag played with ``bag_player`` into a fresh ``bag_recorder`` comes back as a second bag; the
two are compared topic by topic (:func:`compare`): the copy must hold every payload of the
played topics, identical and in order, and its log times must follow the original's at the
played rate up to a constant shift (the player's start and the delivery's median delay).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np


#: The stack's 1 kHz streams that the round-trip test and ``scripts/bench_replay.sh`` play.
ROUND_TRIP_TOPICS = ('/gimbal/joint_states', '/gimbal/base_imu', '/gimbal/torque_command',
                     '/gimbal/joint_reference', '/sim/base_truth', '/los/error')


def messages(bag, topics=None) -> dict:
    """``{topic: [(log time ns, raw bytes), ...]}`` of a rosbag2 bag, in log-time order, for
    ``topics`` (every topic when None)."""
    from rosbags.highlevel import AnyReader
    out: dict = {}
    with AnyReader([Path(bag)]) as reader:
        for conn, t_ns, raw in reader.messages():
            if topics is None or conn.topic in topics:
                out.setdefault(conn.topic, []).append((t_ns, bytes(raw)))
    return out


def timing_error_s(first_ns, second_ns, rate: float = 1.0) -> np.ndarray:
    """The copy's log times against the original's, about the median shift (s).

    .. math:: e_k = (t^{(2)}_k - t^{(2)}_0) - (t^{(1)}_k - t^{(1)}_0)/r
              - \\operatorname{median}_j(\\cdot)

    Parameters
    ----------
    first_ns, second_ns : array_like of int
        Log times (ns) of the same messages in the original and in the copy, in order.
    rate : float
        The playback rate ``r`` (``--rate``).

    Raises
    ------
    ValueError
        If the two differ in length (not the same messages), or ``rate`` is not > 0.
    """
    t1 = np.asarray(first_ns, dtype=np.int64)
    t2 = np.asarray(second_ns, dtype=np.int64)
    if t1.shape != t2.shape or t1.ndim != 1 or t1.size == 0:
        raise ValueError(f'not the same messages: {t1.shape} against {t2.shape}')
    if not rate > 0:
        raise ValueError(f'rate must be > 0, got {rate!r}')
    d = (t2 - t2[0]).astype(float) - (t1 - t1[0]).astype(float) / rate
    return (d - np.median(d)) * 1e-9


def compare(first_bag, second_bag, topics, rate: float = 1.0) -> dict:
    """:func:`compare_messages` of two bags (read with :func:`messages`)."""
    return compare_messages(messages(first_bag, topics), messages(second_bag, topics), topics,
                            rate)


def compare_messages(first: dict, second: dict, topics, rate: float = 1.0) -> dict:
    """Per topic of ``topics``: ``identical`` (every payload, in order), ``count`` and the
    absolute timing error's ``p50_ms``, ``p99_ms``, ``max_ms`` (:func:`timing_error_s`; None
    where the payloads differ). ``first`` and ``second``: :func:`messages` of the original and
    of the copy."""
    out = {}
    for topic in topics:
        a, b = first.get(topic, []), second.get(topic, [])
        identical = [r for _, r in a] == [r for _, r in b]
        row = {'identical': identical, 'count': len(b), 'expected': len(a),
               'p50_ms': None, 'p99_ms': None, 'max_ms': None}
        if identical and a:
            e = np.abs(timing_error_s([t for t, _ in a], [t for t, _ in b], rate)) * 1e3
            row['p50_ms'], row['p99_ms'], row['max_ms'] = (
                float(v) for v in np.percentile(e, [50, 99, 100]))
        out[topic] = row
    return out
