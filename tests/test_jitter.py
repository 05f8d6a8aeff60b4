"""Robust to jitter (#12): the estimators run on message stamps, so a sample that is late,
missing or a burst of missing ones cannot make a spike in the reference or the torque."""
import numpy as np

from gimbal_control.laws import make_law
from gimbal_control.laws.settings import load_gain_set
from gimbal_model.params import load_params
from gimbal_sim.base_motion import BaseMotionConfig, make_base_motion
from los_stabilizer.outer_loop import OuterLoop
from los_stabilizer.stabilization import StabilizerConfig

DT = 1e-3
SHAKE = BaseMotionConfig(profile='sinusoid', amplitude_rad=(0.05, 0.05, 0.05),
                         frequency_hz=(1.0, 1.0, 1.0), phase_rad=(0.0, 1.0, 2.0))


def references(keep):
    """Joint references of the outer loop over the standard shake, at the kept steps only."""
    motion = make_base_motion(SHAKE)
    loop = OuterLoop(StabilizerConfig())
    base = motion(0.0)
    loop.initialize(0.0, (0.3, 1.2), base.rotation_world_from_base)
    out = {}
    for k in range(1, 3000):
        if not keep(k):
            continue
        b = motion(k * DT)
        out[k] = np.concatenate(loop.step(k * DT, b.rotation_world_from_base,
                                          b.angular_velocity_base_rad_s))
    return out


def test_missing_imu_samples_make_no_spike_in_the_reference():
    full = references(lambda k: True)
    qdd_peak = max(np.abs(r[4:6]).max() for r in full.values())
    # Every 7th sample lost, and a burst of 50 lost (50 ms) in the middle of the shake.
    gappy = references(lambda k: k % 7 != 0 and not 1500 <= k < 1550)
    diff = np.array([np.abs(gappy[k] - full[k]) for k in gappy if k > 100])
    # Position and rate identical to the full stream's. The acceleration feedforward (a dirty
    # derivative of the gyro over the stamps' dt) differs after the burst by what 50 ms of
    # lost samples explain (the mean acceleration over the gap, against the full stream's
    # 10 ms-lagged estimate), and stays within 15 % of the full stream's peak. Before dt
    # entered the output (alpha = delta omega / tau whatever the gap) the burst gave
    # 7.3 rad/s^2 against a 2.5 rad/s^2 peak: a 3x spike.
    assert diff[:, 0:4].max() < 1e-9, diff[:, 0:4].max()
    assert diff[:, 4:6].max() < 0.6 * qdd_peak, (diff[:, 4:6].max(), qdd_peak)
    assert max(np.abs(r[4:6]).max() for r in gappy.values()) <= 1.15 * qdd_peak


def test_missing_joint_states_make_no_torque_spike():
    """The law integrates over the stamps' dt: a state lost (the controller sees a 2 ms or
    20 ms step) changes the torque by no more than the error dynamics explain."""
    params = load_params()
    settings = load_gain_set('tuned')
    for name in ('inverse_dynamics', 'robust', 'adaptive'):
        law = make_law(name, params, settings)
        ref = (np.array([0.3, 1.2]), np.zeros(2), np.zeros(2))
        state = (np.array([0.3 + 1e-4, 1.2 - 1e-4]), np.zeros(2))
        taus = []
        for k, dt in enumerate([DT] * 50 + [2 * DT] + [DT] * 50 + [20 * DT] + [DT] * 50):
            taus.append(law.compute(state, ref, dt).torque_nm.copy())
        taus = np.array(taus)
        steady = np.abs(np.diff(taus[:50], axis=0)).max()
        jumps = np.abs(np.diff(taus, axis=0)).max()
        assert np.all(np.isfinite(taus))
        # The biggest step is the integral's 20 ms of a 0.1 mrad error: K_I e dt scaled by D.
        assert jumps < 1e-2 and jumps <= max(100 * steady, 1e-3), (name, jumps, steady)
