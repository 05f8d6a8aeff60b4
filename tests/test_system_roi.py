"""The gimbal manager's region of interest through the whole stack in lockstep: an aircraft
orbits the ROI in a coordinated turn (scenario orbit_roi, the base shaking) and the LOS error to
it, from the bag's truth (base attitude, joint states, vehicle pose), is within 2 mrad RMS
(measured 0.251 mrad ideal, 0.358 mrad realistic, 0.313 mrad realistic with a tactical IMU).

On the ideal world, on the realistic world (its industrial IMU) and on the realistic world with
a tactical-grade IMU (overlay imu_tactical), the attitude estimated by the scenario's GNSS/INS
(imu.estimator gnss_ins, with a ground alignment, a calibration manoeuvre and two turns of
history). Pointing at an absolute place takes the IMU's absolute tilt: in level coordinated
turns the industrial gyro's misalignment would leave a tilt of its own size that no GNSS
velocity separates from an accelerometer bias (3.16 mrad RMS before the calibration
manoeuvre); the calibration's turn the other way round and its heave separate them
(tests/test_gnss_ins.py; over 16 IMU seeds the attitude alone: python -m
gimbal_loop.attitude_study).
"""
import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from gimbal_model.kinematics import los_vector
from gimbal_model.rotations import quaternion_matrix
from gimbal_model.vec3 import angle_between

pytestmark = [pytest.mark.dds, pytest.mark.slow]
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def roi_errors(bag: Path, roi, settle_s: float):
    states, truth, poses = {}, {}, []
    with AnyReader([bag]) as reader:
        for conn, _, raw in reader.messages():
            if conn.topic not in ('/gimbal/joint_states', '/sim/base_truth', '/sim/base_pose'):
                continue
            m = reader.deserialize(raw, conn.msgtype)
            t = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
            if conn.topic == '/gimbal/joint_states':
                states[round(t, 6)] = np.array(m.position)
            elif conn.topic == '/sim/base_truth':
                o = m.orientation
                truth[round(t, 6)] = quaternion_matrix(o.x, o.y, o.z, o.w)
            else:
                p = m.pose.position
                poses.append((t, np.array([p.x, p.y, p.z])))
    assert len(poses) > 100, 'no /sim/base_pose in the bag'
    tp = np.array([t for t, _ in poses])
    pp = np.array([p for _, p in poses])
    out = []
    for t, q in sorted(states.items()):
        if t < settle_s or t not in truth:
            continue
        p = np.array([np.interp(t, tp, pp[:, i]) for i in range(3)])
        d = np.asarray(roi) - p
        out.append(angle_between(truth[t] @ los_vector(q), d / np.linalg.norm(d)))
    return np.array(out)


@pytest.mark.parametrize('world', [(), ('--world', 'realistic'),
                                   ('--world', 'realistic', '--overlay', 'imu_tactical')],
                         ids=['ideal', 'realistic', 'realistic_tactical_imu'])
def test_orbit_with_the_roi_at_its_centre(tmp_path, world):
    proc = subprocess.run(['bash', os.path.join(ROOT, 'scripts', 'run_stack.sh'), '--out',
                           str(tmp_path), '--scenario', 'orbit_roi', '--duration', '8.0',
                           *world],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    errors = roi_errors(tmp_path / 'bag', (0.0, 0.0, 0.0), settle_s=2.0)
    assert len(errors) > 5000
    rms = math.sqrt(float(np.mean(errors ** 2)))
    print(f'\nLOS error to the ROI, orbit r=300 m at 25 m/s, {world or "ideal"}: RMS '
          f'{rms * 1e3:.3f} mrad, max {errors.max() * 1e3:.3f} mrad')
    assert rms <= 2e-3
    log = open(tmp_path / 'stabilizer.log').read()
    assert 'rejected' not in log
