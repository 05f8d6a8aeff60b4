"""A stream of alike messages read at once (gimbal_analysis.bag_columns, gimbal_ros.cdr
.field_offsets): the per-message decoding's numbers bit for bit, or None when the messages are not
alike; and read_bag gives the same BagData either way, on a bag whose controller switched law
(another layout) part-way. No DDS."""
import dataclasses
import math

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from std_msgs.msg import MultiArrayDimension, MultiArrayLayout

from gimbal_analysis.bag_columns import read_columns
from gimbal_analysis.bag_io import read_bag
from gimbal_ros.cdr import (CdrError, Float64ArrayCodec, ImuCodec, JointStateCodec,
                            decode_float64_array, decode_imu, decode_joint_state, field_offsets)

RNG = np.random.default_rng(7)


def layout(label, n):
    return MultiArrayLayout(dim=[MultiArrayDimension(label=label, size=n, stride=n)],
                            data_offset=0)


def joint_states(n=50, names=('azimuth', 'elevation')):
    codec = JointStateCodec(list(names))
    out = []
    for k in range(n):
        v = RNG.normal(size=6)
        out.append(codec.encode(1_700_000_000_123_456_789 + k * 1_000_000, v[:2], v[2:4], v[4:]))
    return out


def test_field_offsets_name_the_stamp_and_every_run_of_doubles():
    raw = joint_states(1)[0]
    fields = field_offsets(decode_joint_state, raw)
    assert [(kind, count) for kind, _, count in fields] == [
        ('stamp', 1), ('f64', 2), ('f64', 2), ('f64', 2)]
    assert fields[0][1] == 4  # right after the encapsulation header
    assert all((offset - 4) % 8 == 0 for kind, offset, _ in fields if kind == 'f64')
    imu = ImuCodec('base_link', [0.0] * 9, [0.0] * 9, [0.0] * 9).encode(
        5, (0.0, 0.0, 0.0, 1.0), (1.0, 2.0, 3.0), (4.0, 5.0, 6.0))
    assert [c for _, _, c in field_offsets(decode_imu, imu)] == [1, 4, 9, 3, 9, 3]
    with pytest.raises(CdrError):
        field_offsets(decode_joint_state, b'\x00\x00\x00\x00' + raw[4:])  # big-endian flag
    with pytest.raises(CdrError):
        field_offsets(decode_joint_state, raw[:30])  # truncated


def test_joint_states_at_once_equal_one_by_one_bit_for_bit():
    raws = joint_states()
    cols = read_columns(raws, decode_joint_state)
    msgs = [decode_joint_state(r) for r in raws]
    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in msgs])
    assert np.array_equal(cols[0], stamps)  # the same float expression, the same bits
    for col, field in zip(cols[1:], ('position', 'velocity', 'effort')):
        assert np.array_equal(col, np.array([getattr(m, field) for m in msgs]))


def test_imu_and_arrays_at_once_equal_one_by_one():
    codec = ImuCodec('base_link', [0.0] * 9, [0.0] * 9, [0.0] * 9)
    raws = [codec.encode(k * 1_000_000, tuple(RNG.normal(size=4)), tuple(RNG.normal(size=3)),
                         tuple(RNG.normal(size=3))) for k in range(30)]
    cols = read_columns(raws, decode_imu)
    msgs = [decode_imu(r) for r in raws]
    assert np.array_equal(cols[1], [[m.orientation.x, m.orientation.y, m.orientation.z,
                                     m.orientation.w] for m in msgs])
    assert np.array_equal(cols[3], [[m.angular_velocity.x, m.angular_velocity.y,
                                     m.angular_velocity.z] for m in msgs])
    arrays = Float64ArrayCodec(layout('law:a,b,c', 3), 3)
    values = RNG.normal(size=(40, 3))
    values[3, 1] = math.nan  # a NaN is a number like any other here
    raws = [arrays.encode(v) for v in values]
    cols = read_columns(raws, decode_float64_array)
    assert len(cols) == 1 and np.array_equal(cols[0], values, equal_nan=True)


def test_messages_that_are_not_alike_are_left_to_the_caller():
    a = Float64ArrayCodec(layout('law:a,b,c', 3), 3)
    b = Float64ArrayCodec(layout('law:x,y,z', 3), 3)  # same length, other label bytes
    c = Float64ArrayCodec(layout('law:a,b,c,d', 4), 4)
    v = [1.0, 2.0, 3.0]
    assert read_columns([a.encode(v), b.encode(v)], decode_float64_array) is None
    assert read_columns([a.encode(v), c.encode(v + [4.0])], decode_float64_array) is None
    other_names = joint_states(1, names=('yaw_axe', 'pitch_axe'))  # the defaults' lengths
    assert len(other_names[0]) == len(joint_states(1)[0])
    assert read_columns(joint_states(3) + other_names, decode_joint_state) is None
    assert read_columns([b'\x00\x00\x00\x00' * 10] * 3, decode_joint_state) is None
    assert read_columns([], decode_joint_state) is None


def write_bag(path):
    """A bag as the stack writes it, whose controller switched from a 3-field law to a 4-field
    one at step 20, and whose joint states change their frame at step 30."""
    ts = get_typestore(Stores.ROS2_JAZZY)
    js_a, js_b = JointStateCodec(['azimuth', 'elevation']), \
        JointStateCodec(['azimuth', 'elevation'], 'base')
    law_a = Float64ArrayCodec(layout('robust:' + ','.join(f'f{i}' for i in range(12)), 12), 12)
    law_b = Float64ArrayCodec(layout('adaptive:' + ','.join(f'g{i}' for i in range(12)), 12), 12)
    tau = Float64ArrayCodec(layout('torque_nm', 2), 2)
    truth = ImuCodec('world', [0.0] * 9, [0.0] * 9, [0.0] * 9)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {t: writer.add_connection(t, ty, typestore=ts) for t, ty in (
            ('/gimbal/joint_states', 'sensor_msgs/msg/JointState'),
            ('/gimbal/controller_state', 'std_msgs/msg/Float64MultiArray'),
            ('/gimbal/torque_command', 'std_msgs/msg/Float64MultiArray'),
            ('/sim/base_truth', 'sensor_msgs/msg/Imu'))}
        for k in range(50):
            ns = 1_000_000 * k
            v = RNG.normal(size=12)
            writer.write(conns['/gimbal/joint_states'], ns,
                         (js_a if k < 30 else js_b).encode(ns, v[:2], v[2:4], v[4:6]))
            writer.write(conns['/gimbal/controller_state'], ns + 1,
                         (law_a if k < 20 else law_b).encode(v))
            writer.write(conns['/gimbal/torque_command'], ns + 2, tau.encode(v[:2]))
            q = v[:4] / np.linalg.norm(v[:4])
            writer.write(conns['/sim/base_truth'], ns + 3,
                         truth.encode(ns, tuple(q), tuple(v[4:7]), tuple(v[7:10])))
    return path


def assert_same(a, b):
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            assert x.shape == y.shape and x.dtype == y.dtype, f.name
            assert np.array_equal(x, y, equal_nan=True), f.name
        else:
            assert x == y, f.name


def test_read_bag_at_once_equals_message_by_message_with_a_law_switch(tmp_path):
    bag = write_bag(tmp_path / 'bag')
    fast, slow = read_bag(bag, progress=False), read_bag(bag, progress=False, at_once=False)
    assert_same(fast, slow)
    assert len(fast.js_t) == len(fast.ctl) == len(fast.tau) == len(fast.truth_t) == 50
    assert fast.ctl_fields == tuple(f'f{i}' for i in range(10))  # the first message's labels
