"""gimbal_ros.reception.ReceptionTaker over DDS (in one process): every message, in order,
stamped with its reception time; what DDS still holds is taken at the stop; a failing handler
is kept and reported, not swallowed."""
import time

import pytest
from rclpy.duration import Duration
from std_msgs.msg import Float64MultiArray

from dds import RELIABLE, Probe
from gimbal_ros.reception import ReceptionTaker

pytestmark = [pytest.mark.dds]


@pytest.fixture
def probe():
    p = Probe('reception_probe')
    yield p
    p.close()


def publish(probe, topic, n):
    pub = probe.node.create_publisher(Float64MultiArray, topic, RELIABLE)
    return pub, [Float64MultiArray(data=[float(k)]) for k in range(n)]


def wait_matched(pub, timeout=20.0):
    t0 = time.monotonic()
    while pub.get_subscription_count() == 0:
        assert time.monotonic() - t0 < timeout, 'the taker was not matched'
        time.sleep(0.01)


def payload_index(raw: bytes) -> int:
    from rclpy.serialization import deserialize_message
    return int(deserialize_message(raw, Float64MultiArray).data[0])


def test_every_message_in_order_stamped_at_reception(probe):
    got = []
    taker = ReceptionTaker('reception_test', probe.node.context)
    try:
        taker.subscribe(Float64MultiArray, '/reception/a', RELIABLE,
                        lambda raw, ns: got.append((payload_index(raw), ns)))
        pub, msgs = publish(probe, '/reception/a', 2000)
        wait_matched(pub)
        t0 = time.time_ns()
        for m in msgs:
            pub.publish(m)
        t1 = time.time_ns()
        probe.wait_for(lambda: len(got) == 2000, what='2000 messages taken')
    finally:
        taker.stop()
    assert [k for k, _ in got] == list(range(2000))
    stamps = [ns for _, ns in got]
    # The middleware's reception time, on the system clock: within the publishing (plus the
    # delivery: 1 s is far more than any DDS delay here) and never decreasing.
    assert t0 <= stamps[0] and stamps[-1] <= t1 + 1_000_000_000
    assert all(b >= a for a, b in zip(stamps, stamps[1:]))
    assert taker.error is None and taker.taken == 2000


def test_stop_takes_what_dds_still_holds(probe):
    """With the thread stopped first, nothing takes the messages while they arrive: stop()
    itself must take all of them."""
    got = []
    taker = ReceptionTaker('reception_test_stop', probe.node.context)
    taker.subscribe(Float64MultiArray, '/reception/b', RELIABLE,
                    lambda raw, ns: got.append(payload_index(raw)))
    taker._running = False
    taker.thread.join(2.0)
    assert not taker.thread.is_alive()
    pub, msgs = publish(probe, '/reception/b', 300)
    wait_matched(pub)
    for m in msgs:
        pub.publish(m)
    assert pub.wait_for_all_acked(Duration(seconds=10))  # in the taker's reader history
    assert got == []
    taker.stop()
    assert got == list(range(300))


def test_a_failing_handler_is_kept_and_reported(probe, capfd):
    taker = ReceptionTaker('reception_test_fail', probe.node.context)

    def broken(raw, ns):
        raise RuntimeError('handler broke')
    taker.subscribe(Float64MultiArray, '/reception/c', RELIABLE, broken)
    pub, msgs = publish(probe, '/reception/c', 1)
    wait_matched(pub)
    pub.publish(msgs[0])
    probe.wait_for(lambda: taker.error is not None, what='the failure kept')
    assert isinstance(taker.error, RuntimeError)
    assert 'reception thread failed' in capfd.readouterr().err
    taker.stop()  # the thread has ended; nothing is left to take
