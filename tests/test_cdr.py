"""The serialized forms of gimbal_ros.cdr against rclpy's own serialization, both ways."""
import math

import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

from gimbal_ros.cdr import (CdrError, ClockCodec, Float64ArrayCodec, ImuCodec, JointStateCodec,
                            StreamDecoder, decode_float64_array, decode_imu, decode_joint_state,
                            encode_diagnostic_array)
from gimbal_ros.messages import (JOINT_NAMES, REFERENCE_LAYOUT, TORQUE_LAYOUT, MessageError,
                                 labelled_array, s_to_ns)

STAMP_NS = 1_234_567_890_123


def test_joint_state_encodes_what_rclpy_reads_and_decodes_what_rclpy_writes():
    raw = JointStateCodec(JOINT_NAMES).encode(STAMP_NS, (0.1, -0.2), (0.3, 0.4), (1.5, -1.5))
    msg = deserialize_message(raw, JointState)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1234, 567_890_123)
    assert msg.header.frame_id == ''
    assert list(msg.name) == list(JOINT_NAMES)
    assert list(msg.position) == [0.1, -0.2] and list(msg.velocity) == [0.3, 0.4]
    assert list(msg.effort) == [1.5, -1.5]
    other = JointState(name=['elevation', 'azimuth', 'roll'], position=[1.0, 2.0, 3.0],
                       velocity=[], effort=[4.0])
    other.header.frame_id = 'base_link'
    other.header.stamp.sec = 7
    view = decode_joint_state(serialize_message(other))
    assert view.name == ('elevation', 'azimuth', 'roll') and view.header.frame_id == 'base_link'
    assert view.position == (1.0, 2.0, 3.0) and view.velocity == () and view.effort == (4.0,)
    assert view.header.stamp.sec == 7


@pytest.mark.parametrize('layout, n', [(TORQUE_LAYOUT, 2), (REFERENCE_LAYOUT, 6),
                                       (labelled_array(('a', 'bb', 'ccc'), []).layout, 3)])
def test_float64_array_both_ways(layout, n):
    values = [math.pi * (i + 1) * (-1) ** i for i in range(n)]
    msg = deserialize_message(Float64ArrayCodec(layout, n).encode(values), Float64MultiArray)
    assert list(msg.data) == values
    assert [(d.label, d.size, d.stride) for d in msg.layout.dim] == \
        [(d.label, d.size, d.stride) for d in layout.dim]
    ref = Float64MultiArray(layout=layout, data=values)
    assert decode_float64_array(serialize_message(ref)).data == tuple(values)


def test_imu_both_ways():
    codec = ImuCodec('base_link', [1e-10] * 9, [2e-8, 0, 0, 0, 2e-8, 0, 0, 0, 2e-8], [3e-6] * 9)
    raw = codec.encode(5_000_000_007, (0.1, 0.2, 0.3, 0.927), (1.0, -2.0, 3.0), (0.0, 0.5, 9.8))
    msg = deserialize_message(raw, Imu)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (5, 7)
    assert msg.header.frame_id == 'base_link'
    o = msg.orientation
    assert (o.x, o.y, o.z, o.w) == (0.1, 0.2, 0.3, 0.927)
    assert list(msg.orientation_covariance) == [1e-10] * 9
    assert msg.angular_velocity_covariance[4] == 2e-8
    assert list(msg.linear_acceleration_covariance) == [3e-6] * 9
    assert (msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z) == \
        (1.0, -2.0, 3.0)
    assert msg.linear_acceleration.z == 9.8
    view = decode_imu(serialize_message(msg))
    assert (view.orientation.x, view.orientation.w) == (0.1, 0.927)
    assert (view.angular_velocity.y, view.linear_acceleration.z) == (-2.0, 9.8)
    assert view.header.stamp.nanosec == 7
    assert view.orientation_covariance0 == 1e-10


def test_clock():
    msg = deserialize_message(ClockCodec().encode(s_to_ns(12.000_5)), Clock)
    assert (msg.clock.sec, msg.clock.nanosec) == (12, 500_000)


@pytest.mark.parametrize('decode, msg', [(decode_joint_state, JointState(name=['azimuth'])),
                                         (decode_imu, Imu()),
                                         (decode_float64_array, Float64MultiArray(data=[1.0]))])
def test_truncated_or_garbage_bytes_are_rejected_with_a_reason(decode, msg):
    raw = serialize_message(msg)
    for bad in (raw[:len(raw) // 2], raw[:3], b'\x00\x00\x00\x00' + raw[4:], b''):
        with pytest.raises(CdrError, match='malformed serialized message'):
            decode(bad)
    assert issubclass(CdrError, MessageError)  # the nodes' message validation catches it


def test_s_to_ns_never_rounds_the_seconds_up():
    assert s_to_ns(0.999_999_999_9) == 999_999_999
    assert s_to_ns(3.25) == 3_250_000_000


def view_values(view):
    """Every value of a decoded view, nested views flattened (for equality)."""
    out = []
    for name in type(view).__slots__:
        value = getattr(view, name)
        if hasattr(value, '__slots__'):
            out.append(view_values(value))
        else:
            out.append((name, type(value), value))
    return out


def stream_of_joint_states(n, names=JOINT_NAMES, frame='', velocity=True):
    codec = JointStateCodec(list(names), frame)
    out = []
    for k in range(n):
        msg = JointState(name=list(names), position=[0.1 * k, -0.2], effort=[1.0, 1e-300 * k],
                         velocity=[math.nan, 0.4 * k] if velocity else [])
        msg.header.stamp.sec, msg.header.stamp.nanosec = k, 999_999_999 - k
        msg.header.frame_id = frame
        out.append(serialize_message(msg) if not velocity else
                   codec.encode(k * 1_000_000_007, msg.position, msg.velocity, msg.effort))
    return out


def test_stream_decoder_gives_the_decoders_views_for_every_stream_and_layout_change():
    """A stream of alike messages, then one of another layout of the same length (other names),
    then one of another length, then back: every view is the full decoder's, value for value
    (NaN compared as the same object's repr)."""
    stream = (stream_of_joint_states(5) + stream_of_joint_states(3, ('yaw_axe', 'pitch_axe'))
              + stream_of_joint_states(3, ('azimuth', 'elevation', 'roll')[:2], 'base_link')
              + stream_of_joint_states(2, velocity=False) + stream_of_joint_states(4))
    decode = StreamDecoder(decode_joint_state)
    for raw in stream:
        assert repr(view_values(decode(raw))) == repr(view_values(decode_joint_state(raw)))
    imu = ImuCodec('base_link', [0.1] * 9, [0.2] * 9, [0.3] * 9)
    other = ImuCodec('base_link', [0.5] * 9, [0.2] * 9, [0.3] * 9)  # another covariance
    decode = StreamDecoder(decode_imu)
    for k, codec in enumerate([imu] * 4 + [other] * 2 + [imu]):
        raw = codec.encode(k * 1_000_000, (0.1 * k, 0.2, 0.3, 0.9), (1.0, 2.0, -k),
                           (4.0, 5.0, 6.0 + k))
        assert repr(view_values(decode(raw))) == repr(view_values(decode_imu(raw)))
    decode = StreamDecoder(decode_float64_array)
    for layout, n in [(TORQUE_LAYOUT, 2)] * 3 + [(REFERENCE_LAYOUT, 6), (TORQUE_LAYOUT, 0),
                                                 (TORQUE_LAYOUT, 1), (TORQUE_LAYOUT, 2)]:
        raw = Float64ArrayCodec(layout, n).encode([0.5 * i for i in range(n)])
        assert decode(raw).data == decode_float64_array(raw).data


def test_stream_decoder_rejects_what_the_decoder_rejects_and_goes_on():
    decode = StreamDecoder(decode_joint_state)
    good = stream_of_joint_states(3)
    decode(good[0])
    bad = bytearray(good[1])
    bad[24:28] = (1000).to_bytes(4, 'little')  # the first name's length, past the message
    with pytest.raises(CdrError):
        decode(bytes(bad))  # same length as the layout learnt, other structure: decoded in full
    with pytest.raises(CdrError):
        decode(good[1][:40])
    assert decode(good[2]).position == decode_joint_state(good[2]).position
    with pytest.raises(ValueError, match='no stream form'):
        StreamDecoder(len)


@pytest.mark.parametrize('values', [{}, {'steps': 12, 'valid_realtime': 'n/a', 'x': 1.5},
                                    {f'key_{i}': 'é' * i for i in range(23)}])
@pytest.mark.parametrize('level', [DiagnosticStatus.OK, DiagnosticStatus.WARN,
                                   DiagnosticStatus.ERROR, DiagnosticStatus.STALE])
def test_diagnostic_array_bytes_are_rclpy_s_to_the_byte(level, values):
    """The diagnostics' CDR form is rclpy's serialization of the same message: the same length
    (every string length and alignment: a level byte, then 4-aligned lengths), the same bytes
    but for padding (rclpy leaves its padding uninitialized; ours is zero), the same message
    read back."""
    stamp = Time(sec=STAMP_NS // 1_000_000_000, nanosec=STAMP_NS % 1_000_000_000)
    msg = DiagnosticArray()
    msg.header.stamp = stamp
    msg.status = [DiagnosticStatus(level=level, name='gimbal_sim: plant', message='running',
                                   hardware_id='gimbal',
                                   values=[KeyValue(key=k, value=str(v))
                                           for k, v in values.items()])]
    raw = encode_diagnostic_array(STAMP_NS, level, 'gimbal_sim: plant', 'running', 'gimbal',
                                  values)
    theirs = serialize_message(msg)
    assert len(raw) == len(theirs)
    assert all(x == y or x == 0 for x, y in zip(raw, theirs))
    back = deserialize_message(raw, DiagnosticArray)
    assert back == msg
    assert [(kv.key, kv.value) for kv in back.status[0].values] == \
        [(k, str(v)) for k, v in values.items()]


@pytest.mark.parametrize('level', [0, b'', b'\x00\x01', '0'])
def test_diagnostic_array_rejects_a_level_that_is_not_one_byte(level):
    with pytest.raises(ValueError, match='level must be one byte'):
        encode_diagnostic_array(0, level, 'n', 'm', 'h', {})
