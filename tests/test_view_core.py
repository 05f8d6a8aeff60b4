"""The live view's ROS-free parts and the 3D scene's geometry: wall-time decimation, ray
orientation, the frame tree (camera_link's x axis is the LOS of eq. (1)), the URDF's visual
geometry, the PNG rendering and the shipped Foxglove layout."""
import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gimbal_analysis.view_streams import (ARROW_AXIS, StampPairing, WallDecimator,
                                          arrow_orientation_xyzw, target_direction_world)
from gimbal_model.errors import InvalidParameterError
from gimbal_model.frames import FRAME_TREE, GimbalFrames
from gimbal_model.kinematics import los_vector
from gimbal_model.rotations import quaternion_matrix
from gimbal_model.urdf_io import default_urdf_path, read_urdf, read_visuals


def passed(decimator, times):
    return [t for t in times if decimator.due(t)]


def test_decimator_gives_the_set_rate_of_a_steady_stream():
    out = passed(WallDecimator(50.0), (np.arange(10_000) + 0.5) * 1e-3)  # 10 s at 1 kHz
    assert len(out) == 500
    # Each interval is the period within one arrival interval (the slots fall on arrivals).
    np.testing.assert_allclose(np.diff(out), 0.02, atol=1e-3 + 1e-9)
    out = passed(WallDecimator(47.0), (np.arange(10_000) + 0.5) * 1e-3)
    assert len(out) == pytest.approx(470, abs=1)


def test_decimator_slots_do_not_drift_with_jitter(rng):
    t = np.arange(20_000) * 1e-3 + rng.uniform(0.0, 0.8e-3, 20_000)  # 20 s, 0.8 ms jitter
    out = passed(WallDecimator(50.0), np.sort(t))
    assert len(out) == pytest.approx(1000, abs=1)


def test_decimator_makes_up_a_stall_but_at_most_catch_up_slots():
    ms = (np.arange(1000) + 0.5) * 1e-3
    out = passed(WallDecimator(50.0), [*ms, *(1.08 + ms)])  # 2.08 s with an 80 ms gap
    assert len(out) == 104  # 50 Hz over the whole 2.08 s: the 4 missed slots made up
    assert len([t for t in out if 1.08 < t < 1.086]) == 5  # the slot due and the 4 missed
    out = passed(WallDecimator(50.0, catch_up=5), [*ms, *(3.0 + ms)])  # a 2 s gap
    assert len([t for t in out if 3.0 < t < 3.0065]) == 6  # 5 made up, not the gap's 100
    assert len(out) == 50 + 6 + 49


def test_decimator_rate_change_and_bad_rates():
    d = WallDecimator(50.0)
    first = passed(d, (np.arange(1000) + 0.5) * 1e-3)
    d.set_rate(10.0)
    second = passed(d, 1.0 + (np.arange(1000) + 0.5) * 1e-3)
    assert (len(first), len(second)) == (50, 10)
    for bad in (0.0, -1.0, float('nan'), float('inf')):
        with pytest.raises(ValueError, match='rate must be > 0'):
            d.set_rate(bad)
    with pytest.raises(ValueError, match='catch_up'):
        WallDecimator(50.0, catch_up=0)


def test_pairing_gives_each_state_the_base_sample_of_its_stamp():
    p = StampPairing(keep=4)
    assert p.base(1, b'b1') == []
    assert p.state(1, 's1') == [('s1', b'b1')]  # base first
    assert p.state(2, 's2') == []  # state first: waits
    assert p.base(2, b'b2') == [('s2', b'b2')]
    assert p.state(3, 's3') == [] and p.state(4, 's4') == []  # a newer state replaces it
    assert p.base(3, b'b3') == []
    assert p.base(5, b'b5') == [('s4', b'b5')]  # base 4 dropped: the first later one
    assert (p.exact, p.later) == (2, 1)
    for k in range(6, 12):
        p.base(k, b'x')
    assert len(p.bases) == 4 and p.state(5, 's5') == []  # only the last 4 are kept


def test_arrow_orientation_turns_the_shaft_onto_the_direction(rng):
    dirs = [*rng.normal(size=(50, 3)), [1, 0, 0], [-1, 0, 0], [0, 0, 3.0], [-1, 1e-9, 0]]
    for d in dirs:
        d = np.asarray(d, float)
        r = quaternion_matrix(*arrow_orientation_xyzw(d))
        np.testing.assert_allclose(r @ ARROW_AXIS, d / np.linalg.norm(d), atol=1e-9)
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
    for bad in ([0, 0, 0], [np.nan, 0, 1]):
        with pytest.raises(ValueError, match='finite non-zero'):
            arrow_orientation_xyzw(bad)


def test_target_direction_is_azimuth_and_polar_angle_in_world():
    np.testing.assert_allclose(target_direction_world(0.0, 0.0), [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(target_direction_world(np.pi / 2, np.pi / 2), [0, 1, 0],
                               atol=1e-15)
    np.testing.assert_allclose(target_direction_world(np.pi, np.pi / 4),
                               [-np.sqrt(0.5), 0, np.sqrt(0.5)], atol=1e-15)


def test_camera_link_x_axis_is_the_line_of_sight_in_world(rng):
    """x of camera_link = R_WB u(q) (eq. (1)); z of camera_link points to the base's z when
    the LOS is horizontal (REP 103 camera body frame)."""
    frames = GimbalFrames.from_urdf()
    for _ in range(50):
        q = rng.uniform([-6.0, 0.0], [6.0, 2.9])
        r_wb = Rotation.random(random_state=rng.integers(1 << 31)).as_matrix()
        poses = frames.world_poses(q, r_wb)
        _, r_cam = poses['camera_link']
        np.testing.assert_allclose(r_cam[:, 0], r_wb @ los_vector(q), atol=1e-12)
        np.testing.assert_allclose(r_cam.T @ r_cam, np.eye(3), atol=1e-12)
        assert np.linalg.det(r_cam) == pytest.approx(1.0, abs=1e-12)
    _, r_cam = frames.world_poses([0.3, np.pi / 2], np.eye(3))['camera_link']
    np.testing.assert_allclose(r_cam[:, 2], [0, 0, 1], atol=1e-12)
    assert [(t.parent, t.child) for t in frames.transforms([0, 1], np.eye(3))] == \
        list(FRAME_TREE)
    # The camera sits at the lens, 95 mm along the LOS from the axes' intersection.
    p_cam, _ = frames.world_poses([0.3, 1.0], np.eye(3))['camera_link']
    np.testing.assert_allclose(p_cam, 0.095 * los_vector([0.3, 1.0]), atol=1e-12)


def test_urdf_visuals_are_on_every_link_and_leave_the_dynamics_alone(tmp_path):
    visuals = read_visuals()
    assert {v.link for v in visuals} == {'base_link', 'azimuth_link', 'elevation_link'}
    assert {v.kind for v in visuals} == {'box', 'cylinder'}
    assert all(len(v.rgba) == 4 and 0 <= min(v.rgba) and max(v.rgba) <= 1 for v in visuals)
    # The dynamics read from the URDF are those of the URDF without visuals or camera link.
    text = open(default_urdf_path()).read()
    p = read_urdf(text)
    bare = read_urdf(p.to_urdf())
    for a, b in zip(p.links, bare.links):
        assert a.mass_kg == b.mass_kg
        np.testing.assert_array_equal(a.inertia_com_kgm2, b.inertia_com_kgm2)
    mesh = text.replace('<box size="0.04 0.02 0.17"/>', '<mesh filename="yoke.stl"/>')
    with pytest.raises(InvalidParameterError, match="box, cylinder or sphere, not 'mesh'"):
        read_visuals(mesh)
    with pytest.raises(InvalidParameterError, match='no fixed joint'):
        GimbalFrames.from_urdf(p.to_urdf())


def test_render_writes_a_png_of_the_urdf(tmp_path):
    from gimbal_analysis.urdf_render import main, world_faces
    faces = world_faces([0.6, 1.9])
    assert len(faces) > 30
    # Every face of the camera body lies within its half-diagonal of the axes' intersection.
    assert max(np.linalg.norm(f, axis=1).max() for f, _ in faces) < 0.2
    out = tmp_path / 'gimbal.png'
    assert main(['--out', str(out), '--q', '0.6', '1.9']) == 0
    data = out.read_bytes()
    assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 20_000


def test_shipped_layout_is_the_generated_one_and_names_served_channels():
    pytest.importorskip('foxglove')
    from gimbal_analysis.view_layout import layout_json, layout_topics, shipped_layout_path
    from gimbal_analysis.view_node import DEFAULT_TOPICS
    from gimbal_analysis.view_streams import RAYS_TOPIC
    text = open(shipped_layout_path()).read()
    assert text == layout_json(), 'regenerate: python -m gimbal_analysis.view_layout --write'
    data = json.loads(text)
    panels = json.dumps(data)
    for kind in ('"ThreeDee"', '"Plot"'):
        assert kind in panels
    served = set(DEFAULT_TOPICS) | {'/tf', '/robot_description', RAYS_TOPIC}
    named = layout_topics(text)
    assert named <= served, named - served
    assert {'/robot_description', RAYS_TOPIC, '/los/error', '/gimbal/torque_command',
            '/gimbal/joint_states', '/gimbal/joint_reference'} <= named
