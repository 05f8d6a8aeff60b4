"""base_motion.profile: recorded (gimbal_sim.recorded_motion): a bag's attitude record
resampled with a rotation spline. Analytic: a recorded sinusoid against the sinusoid profile
itself; errors with the reason; and over DDS, a run driven by the record of another run
reproduces its LOS error."""
import os
import subprocess

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from gimbal_model.rotations import quaternion_xyzw
from gimbal_sim.base_motion import BaseMotion, BaseMotionConfig, BaseMotionError
from gimbal_sim.imu import specific_force

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
G = 9.80665
SINE = BaseMotionConfig(profile='sinusoid', amplitude_rad=(0.05, 0.04, 0.03),
                        frequency_hz=(1.0, 2.0, 0.5), phase_rad=(0.0, 1.0, 2.0))


def write_record(path, motion, duration_s=2.0, rate_hz=1000.0, topic='/sim/base_truth',
                 orientation=True):
    """The base truth of ``motion`` as the simulator records it (sensor_msgs/Imu)."""
    ts = get_typestore(Stores.ROS2_JAZZY)
    Imu = ts.types['sensor_msgs/msg/Imu']
    Header = ts.types['std_msgs/msg/Header']
    Time = ts.types['builtin_interfaces/msg/Time']
    Quaternion = ts.types['geometry_msgs/msg/Quaternion']
    Vector3 = ts.types['geometry_msgs/msg/Vector3']
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection(topic, 'sensor_msgs/msg/Imu', typestore=ts)
        for k in range(int(duration_s * rate_hz) + 1):
            t = k / rate_hz
            base = motion(t)
            q = quaternion_xyzw(base.rotation_world_from_base) if orientation else (0, 0, 0, 0)
            f = specific_force(base, G)
            ns = int(round(t * 1e9)) + 5_000_000_000  # not starting at 0: shifted to it
            msg = Imu(Header(Time(ns // 1_000_000_000, ns % 1_000_000_000), 'base_link'),
                      Quaternion(*q), np.zeros(9), Vector3(*base.angular_velocity_base_rad_s),
                      np.zeros(9), Vector3(*f), np.zeros(9))
            writer.write(conn, ns, ts.serialize_cdr(msg, 'sensor_msgs/msg/Imu'))
    return str(path)


def test_a_recorded_sinusoid_gives_the_sinusoid_rate_and_acceleration(tmp_path):
    """Recorded at 1 kHz, resampled every 0.25 ms: attitude within 1e-9 rad, body rate within
    1e-6 rad/s and angular acceleration within 1e-3 rad/s^2 of the analytic profile (its
    amplitudes: 0.3 rad/s, 2.4 rad/s^2); the specific force gives back a static base."""
    truth = BaseMotion(SINE, G)
    rec = BaseMotion(BaseMotionConfig(profile='recorded',
                                      bag=write_record(tmp_path / 'b', truth)), G)
    err = np.zeros(4)
    for t in np.arange(0.1, 1.9, 0.00025):
        a, b = truth(t), rec(t)
        d = a.rotation_world_from_base.T @ b.rotation_world_from_base
        err = np.maximum(err, [np.abs(d - np.eye(3)).max(),
                               np.abs(a.angular_velocity_base_rad_s -
                                      b.angular_velocity_base_rad_s).max(),
                               np.abs(a.angular_acceleration_base_rad_s2 -
                                      b.angular_acceleration_base_rad_s2).max(),
                               np.abs(b.linear_acceleration_world_m_s2).max()])
    assert err[0] < 1e-9 and err[1] < 1e-6 and err[2] < 1e-3 and err[3] < 1e-9, err
    # After the record's end: its last attitude, at rest.
    end = rec(5.0)
    assert np.allclose(end.angular_velocity_base_rad_s, 0.0)
    np.testing.assert_allclose(end.rotation_world_from_base,
                               truth(2.0).rotation_world_from_base, atol=1e-9)


@pytest.mark.parametrize('kwargs, reason', [
    ({}, 'needs base_motion.bag'), ({'bag': '/nonexistent'}, 'not a rosbag2 folder'),
    ({'topic': '/gimbal/base_imu'}, "has no topic '/gimbal/base_imu'"),
    ({'orientation': False}, 'without orientation')])
def test_bad_records_are_rejected_with_the_reason(tmp_path, kwargs, reason):
    bag = write_record(tmp_path / 'b', BaseMotion(SINE, G), 0.1,
                       orientation=kwargs.pop('orientation', True))
    cfg = {'bag': bag, **kwargs} if kwargs or reason != 'needs base_motion.bag' else {}
    with pytest.raises(BaseMotionError, match=reason):
        BaseMotion(BaseMotionConfig(profile='recorded', **cfg), G)


@pytest.mark.dds
@pytest.mark.slow
def test_a_run_driven_by_the_record_of_another_reproduces_its_los_error(tmp_path):
    """shake_hold, 3 s, lockstep; then the same driven by the first run's /sim/base_truth:
    the true LOS error RMS within 2 %."""
    from gimbal_analysis.analyze import bag_metrics
    from gimbal_analysis.bag_io import read_bag

    def run(out, *args):
        proc = subprocess.run(['bash', os.path.join(ROOT, 'scripts', 'run_stack.sh'), '--out',
                               str(out), '--scenario', 'shake_hold', '--duration', '3.0',
                               '--law', 'robust', *args], capture_output=True, text=True,
                              timeout=300)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        return bag_metrics(read_bag(str(out / 'bag'), progress=False))['los_error_true_mrad']

    original = run(tmp_path / 'original')
    world = tmp_path / 'recorded.yaml'
    world.write_text('gimbal_sim:\n  ros__parameters:\n    base_motion.profile: recorded\n'
                     f"    base_motion.bag: {tmp_path / 'original' / 'bag'}\n")
    replayed = run(tmp_path / 'replayed', '--world', str(world))
    print(f"\nLOS RMS: original {original['rms']:.4f} mrad, from its record "
          f"{replayed['rms']:.4f} mrad")
    assert original['rms'] > 0.05  # the base shook the LOS
    assert replayed['rms'] == pytest.approx(original['rms'], rel=0.02)
