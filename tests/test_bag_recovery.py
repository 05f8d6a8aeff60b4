"""reindex_bag on synthetic truncated MCAP files (no DDS): what a killed recorder leaves."""
import shutil

import pytest
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from gimbal_analysis.bag_recovery import BagRecoveryError, flush_chunk, reindex

TS = get_typestore(Stores.ROS2_JAZZY)


def write_bag(path, n_chunks=4, per_chunk=100):
    """A bag with ``n_chunks`` flushed chunks of ``per_chunk`` Float64MultiArray messages each,
    left unclosed like a killed recorder's (no summary, no metadata.yaml)."""
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    conn = writer.add_connection('/gimbal/torque_command', 'std_msgs/msg/Float64MultiArray',
                                 typestore=TS)
    msg_cls = TS.types['std_msgs/msg/Float64MultiArray']
    layout = TS.types['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0)
    import numpy as np
    sizes = []
    for c in range(n_chunks):
        for i in range(per_chunk):
            k = c * per_chunk + i
            raw = TS.serialize_cdr(msg_cls(layout=layout, data=np.array([k, -k], float)),
                                   msg_cls.__msgtype__)
            writer.write(conn, 1_000_000 * (k + 1), raw)
        assert flush_chunk(writer)
        sizes.append(writer.storage.bio.tell())
    writer.storage.bio.flush()
    return sizes  # file size after each flushed chunk (without its trailing message index)


@pytest.mark.parametrize('cut', ['after_chunk_3', 'inside_chunk_4', 'inside_first_chunk'])
def test_reindex_keeps_every_complete_chunk(tmp_path, cut):
    bag = tmp_path / 'bag'
    sizes = write_bag(bag)
    mcap = bag / 'bag.mcap'
    data = mcap.read_bytes()
    end, expected = {'after_chunk_3': (sizes[2], 300),
                     'inside_chunk_4': (sizes[2] + (sizes[3] - sizes[2]) // 2, 300),
                     'inside_first_chunk': (sizes[0] // 2, 0)}[cut]
    mcap.write_bytes(data[:end])
    if expected == 0:
        with pytest.raises(BagRecoveryError, match='no complete message'):
            reindex(bag)
        assert mcap.read_bytes() == data[:end]  # nothing touched
        return
    report = reindex(bag)
    assert report.messages == {'/gimbal/torque_command': expected}
    assert report.last_time_ns == 1_000_000 * expected
    assert (bag / 'bag.mcap.truncated').read_bytes() == data[:end]  # the original is kept
    with AnyReader([bag]) as reader:
        got = [reader.deserialize(raw, c.msgtype).data[0] for c, _, raw in reader.messages()]
    assert got == [float(k) for k in range(expected)]


def test_reindex_of_a_complete_bag_is_a_no_op(tmp_path):
    bag = tmp_path / 'bag'
    write_bag(bag, n_chunks=1)
    report = reindex(bag)
    before = (bag / 'bag.mcap').read_bytes()
    assert reindex(bag).complete
    assert (bag / 'bag.mcap').read_bytes() == before
    assert report.messages == {'/gimbal/torque_command': 100}


def test_reindex_refuses_what_is_not_a_bag(tmp_path):
    with pytest.raises(BagRecoveryError, match='not a bag folder'):
        reindex(tmp_path / 'missing')
    (tmp_path / 'two').mkdir()
    for name in ('a.mcap', 'b.mcap'):
        shutil.copyfile(__file__, tmp_path / 'two' / name)
    with pytest.raises(BagRecoveryError, match='2 .mcap files'):
        reindex(tmp_path / 'two')
