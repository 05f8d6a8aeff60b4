"""Message accounting (gimbal_ros.accounting): stamp gaps and published counts, analytic."""
import struct

from gimbal_ros.accounting import (StampGapCounter, format_published, header_stamp_ns,
                                   last_double_stamp_ns, parse_published)
from gimbal_ros.cdr import ClockCodec, Float64ArrayCodec, JointStateCodec
from gimbal_ros.messages import JOINT_NAMES, labelled_array

MS = 1_000_000


def counter_over(stamps):
    c = StampGapCounter()
    for s in stamps:
        c.add(s)
    return c


def test_a_complete_stream_has_no_gaps():
    c = counter_over([k * MS for k in range(1000)])
    assert (c.count, c.missing, c.out_of_order, c.period_ns) == (1000, 0, 0, MS)


def test_gaps_count_the_missing_samples_exactly():
    kept = [k for k in range(2000) if not (100 <= k < 117 or k in (500, 1999 - 1))]
    c = counter_over([k * MS for k in kept])
    assert c.missing == 17 + 1 + 1
    assert c.count + c.missing == 2000


def test_a_gap_before_the_period_is_known_is_recounted():
    # Step 0 -> 3 ms comes first; the 1 ms period is only seen afterwards.
    c = counter_over([0, 3 * MS, 4 * MS, 5 * MS])
    assert (c.missing, c.period_ns) == (2, MS)


def test_repeated_or_backward_stamps_are_out_of_order_not_gaps():
    c = counter_over([0, MS, MS, 2 * MS, MS // 2, 3 * MS])
    assert (c.out_of_order, c.missing, c.count) == (2, 0, 6)
    assert c.summary()['stored'] == 6 and c.summary()['period_s'] == 1e-3


def test_stamps_are_read_from_the_serialized_messages():
    assert header_stamp_ns(JointStateCodec(JOINT_NAMES).encode(
        3 * 10**9 + 250, (0, 0), (0, 0), (0, 0))) == 3 * 10**9 + 250
    assert header_stamp_ns(ClockCodec().encode(42 * MS)) == 42 * MS
    layout = labelled_array(('a', 'stamp_s'), []).layout
    assert last_double_stamp_ns(Float64ArrayCodec(layout, 2).encode((9.0, 1.234))) == \
        1_234_000_000
    assert struct.calcsize('<d') == 8


def test_published_counts_round_trip_through_a_log():
    log = ('[INFO] starting\n[gimbal_sim] ' + format_published({'/b': 2, '/a': 10}) +
           '\nnoise\n[x] ' + format_published({'/a': 1}) + '\n')
    assert parse_published(log) == {'/a': 11, '/b': 2}
    assert format_published({'/b': 2, '/a': 10}) == 'published: /a=10 /b=2'
