"""gimbal_analysis.round_trip: the timing error of a played-back copy against its original (no
DDS; the round trip over DDS is tests/test_bag_player.py)."""
import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from gimbal_analysis.round_trip import compare, timing_error_s


def test_a_constant_shift_is_no_error_and_a_late_message_is_its_lateness():
    t1 = np.arange(1000, dtype=np.int64) * 1_000_000 + 5_000_000_000
    t2 = t1 + 123_456_789  # played later, delivered with a constant delay
    t2[500] += 700_000     # one message 0.7 ms late
    e = timing_error_s(t1, t2)
    assert e[500] == pytest.approx(0.7e-3, abs=1e-12)
    assert np.abs(np.delete(e, 500)).max() == pytest.approx(0.0, abs=1e-12)


def test_at_rate_two_the_copy_runs_at_half_the_intervals():
    t1 = np.arange(200, dtype=np.int64) * 1_000_000
    t2 = 7_000_000_000 + np.arange(200, dtype=np.int64) * 500_000
    assert np.abs(timing_error_s(t1, t2, rate=2.0)).max() == pytest.approx(0.0, abs=1e-12)
    # read at the wrong rate, the error grows along the copy: 0.5 ms a message
    e = timing_error_s(t1, t2, rate=1.0)
    assert e[-1] - e[0] == pytest.approx(-199 * 0.5e-3, rel=1e-12)


@pytest.mark.parametrize('first, second, rate', [([1, 2], [1], 1.0), ([], [], 1.0),
                                                 ([1, 2], [1, 2], 0.0)])
def test_mismatched_times_or_a_bad_rate_are_rejected(first, second, rate):
    with pytest.raises(ValueError):
        timing_error_s(first, second, rate)


def write(path, times_ns, payloads):
    ts = get_typestore(Stores.ROS2_JAZZY)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection('/x', 'std_msgs/msg/Float64MultiArray', typestore=ts)
        for t, p in zip(times_ns, payloads):
            w.write(conn, int(t), p)
    return path


def test_compare_reads_both_bags_and_flags_a_changed_payload(tmp_path):
    payloads = [bytes([0, 1, 0, 0, k % 256]) for k in range(100)]
    t = np.arange(100) * 1_000_000
    a = write(tmp_path / 'a', t, payloads)
    b = write(tmp_path / 'b', t + 3_000_000 + (np.arange(100) == 10) * 400_000, payloads)
    row = compare(a, b, ['/x'])['/x']
    assert row['identical'] and row['count'] == row['expected'] == 100
    assert row['max_ms'] == pytest.approx(0.4, abs=1e-9)
    c = write(tmp_path / 'c', t, [*payloads[:99], b'\x00\x01\x00\x00\xff'])
    assert compare(a, c, ['/x'])['/x'] == {'identical': False, 'count': 100, 'expected': 100,
                                           'p50_ms': None, 'p99_ms': None, 'max_ms': None}
