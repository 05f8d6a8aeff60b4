"""gimbal_view over DDS and the Foxglove WebSocket protocol: a client speaking the protocol
(``foxglove.sdk.v1``: serverInfo, advertise, subscribe, binary message data) subscribes to the
joint-state and transform channels, decodes them with the advertised ``ros2msg`` schemas
(mcap-ros2-support's decoder) and finds the stack's values; the decimation holds the rate; the
layout names only advertised channels; the rate is a live parameter with a checked range."""
import asyncio
import json
import re
import struct
import time

import numpy as np
import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from sensor_msgs.msg import Imu, JointState

from dds import RELIABLE, NodeProcess, Probe

pytestmark = [pytest.mark.dds, pytest.mark.slow]
websockets = pytest.importorskip('websockets')
SUBPROTOCOL = 'foxglove.sdk.v1'
OP_MESSAGE_DATA = 0x01


class FoxgloveClient:
    """A minimal Foxglove WebSocket protocol client (what the Foxglove app does)."""

    def __init__(self, port: int):
        self.url = f'ws://127.0.0.1:{port}'
        self.channels = {}  # topic -> advertised channel
        self.server_info = None

    async def collect(self, topics, seconds: float, on_open=None):
        """Subscribe to ``topics`` and return ``[(receive time s, topic, log time ns,
        payload)]`` for ``seconds``."""
        from mcap.records import Schema
        from mcap_ros2.decoder import DecoderFactory
        out = []
        async with websockets.connect(self.url, subprotocols=[SUBPROTOCOL],
                                      max_size=None) as ws:
            deadline = time.monotonic() + 20.0
            while not set(topics) <= set(self.channels):
                assert time.monotonic() < deadline, f'advertised: {list(self.channels)}'
                msg = json.loads(await asyncio.wait_for(ws.recv(), 20.0))
                if msg['op'] == 'serverInfo':
                    self.server_info = msg
                elif msg['op'] == 'advertise':
                    self.channels.update({c['topic']: c for c in msg['channels']})
            subs = {i + 1: self.channels[t] for i, t in enumerate(topics)}
            await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                {'id': i, 'channelId': c['id']} for i, c in subs.items()]}))
            decoders = {}
            for i, c in subs.items():
                if c['encoding'] == 'cdr':
                    assert c['schemaEncoding'] == 'ros2msg'
                    decoders[i] = DecoderFactory().decoder_for('cdr', Schema(
                        id=i, name=c['schemaName'], encoding='ros2msg',
                        data=c['schema'].encode()))
            if on_open is not None:
                on_open()
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                try:
                    frame = await asyncio.wait_for(ws.recv(), max(0.01, end - time.monotonic()))
                except asyncio.TimeoutError:
                    break
                if isinstance(frame, bytes) and frame[0] == OP_MESSAGE_DATA:
                    sub_id, log_time = struct.unpack_from('<IQ', frame, 1)
                    payload = frame[13:]
                    decoded = decoders[sub_id](payload) if sub_id in decoders else payload
                    out.append((time.monotonic(), subs[sub_id]['topic'], log_time, decoded))
        return out


def stamp_key(stamp):
    return (stamp.sec, stamp.nanosec)


@pytest.fixture(scope='module')
def stack():
    """The simulator in real time on a shaking base, the view on a free port, and a probe
    that keeps what the stack published."""
    probe = Probe('view_probe')
    states, bases = {}, {}
    probe.node.create_subscription(
        JointState, '/gimbal/joint_states',
        lambda m: states.__setitem__(stamp_key(m.header.stamp), tuple(m.position)), RELIABLE)
    probe.node.create_subscription(
        Imu, '/sim/base_truth',
        lambda m: bases.__setitem__(stamp_key(m.header.stamp), m.orientation), RELIABLE)
    sim = NodeProcess('gimbal_sim', 'gimbal_sim_node', {
        'mode': 'realtime', 'base_motion.profile': 'sinusoid',
        'base_motion.amplitude_rad': [0.05, 0.04, 0.03], 'min_subscribers': 1})
    view = NodeProcess('gimbal_analysis', 'gimbal_view', {'port': 0, 'rate_hz': 50.0})
    try:
        deadline = time.monotonic() + 60.0
        while not (m := re.search(r'ws://127\.0\.0\.1:(\d+)', view.output())):
            assert view.alive() and time.monotonic() < deadline, view.output()
            time.sleep(0.1)
        probe.wait_for(lambda: len(states) > 200, 120.0, 'joint states from the simulator')
        yield {'port': int(m.group(1)), 'states': states, 'bases': bases, 'probe': probe,
               'view': view}
    finally:
        assert view.stop(10) == 0, view.output()
        sim.stop(10)
        probe.close()


@pytest.fixture(scope='module')
def received(stack):
    client = FoxgloveClient(stack['port'])
    frames = asyncio.run(client.collect(
        ['/gimbal/joint_states', '/tf', '/robot_description', '/gimbal_view/rays'], 5.0))
    return client, frames


def test_joint_states_and_transforms_carry_the_stacks_values(stack, received):
    from gimbal_model.frames import FRAME_TREE
    from gimbal_model.kinematics import DH_TABLE, dh_rotation, los_vector
    from gimbal_model.rotations import quaternion_matrix
    client, frames = received
    assert client.server_info['name'] == 'gimbal_view'
    assert client.channels['/gimbal/joint_states']['schemaName'] == 'sensor_msgs/msg/JointState'
    states, bases = stack['states'], stack['bases']
    js = [m for _, t, _, m in frames if t == '/gimbal/joint_states']
    tfs = [m for _, t, _, m in frames if t == '/tf']
    assert len(js) > 150 and len(tfs) > 150
    stack['probe'].wait_for(lambda: stamp_key(js[-1].header.stamp) in states, 10.0, 'probe')
    for m in js:
        assert tuple(m.position) == states[stamp_key(m.header.stamp)]

    def matrix(t):
        r = t.transform.rotation
        return quaternion_matrix(r.x, r.y, r.z, r.w)
    stack['probe'].wait_for(lambda: max(bases) >= stamp_key(tfs[-1].transforms[0].header.stamp),
                            10.0, 'probe')
    base_stamps = sorted(bases)
    same = 0
    for tf in tfs:
        assert [(t.header.frame_id, t.child_frame_id) for t in tf.transforms] == list(FRAME_TREE)
        key = stamp_key(tf.transforms[0].header.stamp)
        q = states[key]
        for t, theta, row in zip(tf.transforms[1:3], q, DH_TABLE):
            np.testing.assert_allclose(matrix(t), dh_rotation(theta, row[1]), atol=1e-12)
        chain = matrix(tf.transforms[0]) @ matrix(tf.transforms[1]) @ \
            matrix(tf.transforms[2]) @ matrix(tf.transforms[3])
        # world -> base_link: the base truth of the state's stamp (or, when the view's
        # best-effort reader dropped that sample, of the first later one it got)
        o = bases[key]
        if np.allclose(matrix(tf.transforms[0]), quaternion_matrix(o.x, o.y, o.z, o.w),
                       atol=1e-12):
            same += 1
        else:
            later = [bases[k] for k in base_stamps if k > key][:50]
            assert any(np.allclose(matrix(tf.transforms[0]),
                                   quaternion_matrix(b.x, b.y, b.z, b.w), atol=1e-12)
                       for b in later), key
        np.testing.assert_allclose(chain[:, 0], matrix(tf.transforms[0]) @ los_vector(q),
                                   atol=1e-12)  # camera_link x: the LOS in world
    assert same >= 0.9 * len(tfs), (same, len(tfs))


def test_robot_description_reaches_a_client_that_subscribes_late(received):
    from gimbal_model.urdf_io import default_urdf_path
    _, frames = received
    descriptions = [m for _, t, _, m in frames if t == '/robot_description']
    assert len(descriptions) >= 1
    assert descriptions[0].data == open(default_urdf_path()).read()
    assert '<visual>' in descriptions[0].data and 'camera_link' in descriptions[0].data


def test_rays_channel_is_a_foxglove_scene_update(received):
    client, frames = received
    rays = client.channels['/gimbal_view/rays']
    assert (rays['schemaName'], rays['encoding']) == ('foxglove.SceneUpdate', 'protobuf')
    assert len([1 for _, t, _, _ in frames if t == '/gimbal_view/rays']) > 150


def test_decimation_holds_the_rate_and_the_rate_is_a_live_parameter(stack, received):
    _, frames = received

    def rate(topic, frames):
        t = [w for w, top, _, _ in frames if top == topic]
        return (len(t) - 1) / (t[-1] - t[0])
    for topic in ('/gimbal/joint_states', '/tf'):
        assert rate(topic, frames) == pytest.approx(50.0, rel=0.05), topic
    node = stack['probe'].node
    client = node.create_client(SetParameters, '/gimbal_view/set_parameters')
    assert client.wait_for_service(timeout_sec=20.0)

    def set_rate(value):
        req = SetParameters.Request(parameters=[Parameter(name='rate_hz', value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=value))])
        future = client.call_async(req)
        stack['probe'].wait_for(future.done, 20.0, 'set_parameters')
        return future.result().results[0]
    bad = set_rate(0.0)
    assert not bad.successful and 'rate_hz' in bad.reason
    assert set_rate(20.0).successful
    slow = asyncio.run(FoxgloveClient(stack['port']).collect(['/gimbal/joint_states'], 4.0))
    assert rate('/gimbal/joint_states', slow) == pytest.approx(20.0, rel=0.05)
    assert stack['view'].alive()


def test_layout_names_only_advertised_channels(received):
    from gimbal_analysis.view_layout import layout_topics, shipped_layout_path
    client, _ = received
    named = layout_topics(open(shipped_layout_path()).read())
    assert named and named <= set(client.channels), named - set(client.channels)
