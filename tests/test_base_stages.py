"""The base state at the integrator's stages, evaluated a control step at a time
(gimbal_sim.base_stages), against the direct evaluation at each instant
(gimbal_sim.base_motion.base_state_kernel); and the plant step that reads it."""
import numpy as np
import pytest

from gimbal_model.params import GimbalParams
from gimbal_sim.base_motion import BaseMotion, BaseMotionConfig, base_state_kernel
from gimbal_sim.base_stages import (base_stage_row, fill_base_stages, make_base_stages,
                                    stage_row)
from gimbal_sim.compiled_plant import CompiledPlant, moving_base_plant, staged_plant
from gimbal_sim.flight_path import FlightPathConfig
from gimbal_sim.joint_world import JointWorld
from gimbal_sim.worlds import world_config

VIBRATION = dict(vibration_rms_m_s2=(3.0, 3.0, 5.0), vibration_band_hz=(10.0, 200.0))
MOTIONS = {
    'sinusoid': BaseMotionConfig(profile='sinusoid', amplitude_rad=(0.05, 0.05, 0.05),
                                 frequency_hz=(1.0, 2.0, 3.0), phase_rad=(0.0, 1.0, 2.0)),
    'shake+vibration': BaseMotionConfig(profile='shake', amplitude_rad=(0.05, 0.05, 0.05),
                                        phase_rad=(0.0, 1.0, 2.0), start_s=0.0, stop_s=30.0,
                                        **VIBRATION),
    'random_swing': BaseMotionConfig(profile='random_swing'),
    'aircraft+vibration': BaseMotionConfig(profile='aircraft', maneuver_start_s=0.0, **VIBRATION),
    'vibration only': BaseMotionConfig(**VIBRATION),
}
# Late instants too: the phase w t is largest there (tens of seconds at 200 Hz: 2.5e4 rad).
STEPS = [0, 1, 2, 777, 12_345, 29_999]


def _direct(t, args):
    rot, w, wd, a = base_state_kernel(t, args)
    return np.asarray(rot), np.asarray(w), np.asarray(wd), np.asarray(a)


def _motions():
    for name, cfg in MOTIONS.items():
        yield pytest.param(BaseMotion(cfg), id=name)
    orbit = FlightPathConfig(profile='orbit', attitude='coordinated', radius_m=300.0)
    yield pytest.param(BaseMotion(MOTIONS['sinusoid'], path=orbit), id='coordinated orbit')


@pytest.mark.parametrize('substeps', [1, 2, 3])
@pytest.mark.parametrize('motion', list(_motions()))
def test_every_stage_row_equals_the_direct_evaluation(motion, substeps):
    """Each row (2 substeps + 1 instants, formed as the integrator forms them) equals
    base_state_kernel at its instant: the angle addition moves the phase by a few ulp of w t
    (<= 1e-11 rad at t = 30 s, 200 Hz), so the tolerances are relative 1e-10."""
    args, dt = motion.kernel_args, 1e-3
    stages = make_base_stages(args, substeps)
    for k in STEPS:
        t = k * dt
        assert fill_base_stages(t, dt, substeps, stages, args)
        n = int(stages.count[0])
        h = dt / substeps
        want_times = sorted({t + i * h for i in range(substeps)} |
                            {t + i * h + 0.5 * h for i in range(substeps)} |
                            {t + i * h + h for i in range(substeps)})
        assert sorted(stages.times[:n]) == want_times  # every stage instant, exactly
        assert n <= 3 * substeps
        for j in range(n):
            rot, w, wd, a = _direct(stages.times[j], args)
            np.testing.assert_allclose(stages.rot[j], rot, rtol=0, atol=1e-12)
            np.testing.assert_allclose(stages.omega[j], w, rtol=1e-10, atol=1e-13)
            np.testing.assert_allclose(stages.alpha[j], wd, rtol=1e-10, atol=1e-11)
            np.testing.assert_allclose(stages.accel[j], a, rtol=1e-10, atol=1e-11)


def test_a_filled_step_is_not_recomputed_and_another_substeps_is_refused():
    motion = BaseMotion(MOTIONS['shake+vibration'])
    args = motion.kernel_args
    stages = make_base_stages(args, 2)
    assert fill_base_stages(0.5, 1e-3, 2, stages, args)
    stages.rot[0, 0, 0] = 42.0  # a marker: a refill would overwrite it
    assert fill_base_stages(0.5, 1e-3, 2, stages, args)
    assert stages.rot[0, 0, 0] == 42.0
    assert not fill_base_stages(0.5, 1e-3, 4, stages, args)  # sized for 2 substeps
    assert stages.count[0] == 0 and stage_row(0.5, stages.times, stages.count) == -1


def test_an_instant_off_the_table_is_evaluated_directly_in_the_spare_row():
    motion = BaseMotion(MOTIONS['aircraft+vibration'])
    args = motion.kernel_args
    stages = make_base_stages(args, 2)
    fill_base_stages(1.0, 1e-3, 2, stages, args)
    t = 1.0 + 0.3e-3  # not a stage instant
    j = base_stage_row(t, stages, args)
    assert j == stages.times.shape[0] - 1 and stage_row(t, stages.times, stages.count) == -1
    rot, w, wd, a = _direct(t, args)
    np.testing.assert_array_equal(stages.rot[j], rot)
    np.testing.assert_array_equal(stages.accel[j], a)
    assert base_stage_row(1.0, stages, args) == 0  # the step's start: the table's first row


def test_the_staged_plant_is_undefined_off_its_instants():
    """NaN, never a stale row: a caller's finiteness check stops the run."""
    params = GimbalParams.from_urdf()
    plant = CompiledPlant(params, BaseMotion(MOTIONS['sinusoid']), substeps=2)
    m, limit, stages, w, state, base_args = plant.params
    fill_base_stages(0.0, 1e-3, 2, stages, base_args)
    staged = (m, limit, w, state, stages.times, stages.count, stages.rot, stages.omega,
              stages.alpha, stages.accel)
    x, u = np.array([0.3, 1.2, 0.1, -0.2]), np.array([0.05, -0.02])
    np.testing.assert_array_equal(
        staged_plant(0.5e-3, x, u, staged),
        moving_base_plant(0.5e-3, x, u, (m, limit, w, state, base_args)))
    assert np.isnan(staged_plant(0.3e-3, x, u, staged)).all()


@pytest.mark.parametrize('world', ['ideal', 'realistic'])
def test_the_plant_step_on_the_table_follows_the_direct_one(world):
    """Realistic world (friction, cable, drive, 16 vibration sines per axis): 5 s of a held
    torque pattern through the staged plant step and through the same step with the base
    evaluated at every stage (a table sized for another substeps count): the trajectories agree
    to 1e-11 rad (measured: 5e-14)."""
    params = GimbalParams.from_urdf()
    cfg = world_config(world)
    motion_cfg = BaseMotionConfig(profile='shake', amplitude_rad=(0.05, 0.05, 0.05),
                                  phase_rad=(0.0, 1.0, 2.0),
                                  vibration_rms_m_s2=cfg.base_motion.vibration_rms_m_s2,
                                  vibration_band_hz=cfg.base_motion.vibration_band_hz)
    runs = []
    for table_substeps in (2, 3):  # 3: refused for 2-substep steps, so evaluated directly
        world_elements = JointWorld(params, cfg.friction, cfg.cable, cfg.drive)
        plant = CompiledPlant(params, BaseMotion(motion_cfg), world_elements, table_substeps)
        x = np.array([0.3, 1.2, 0.0, 0.0])
        xs = []
        for k in range(5000):
            u = np.array([0.2 * np.sin(2 * np.pi * k / 700), 0.1 * np.cos(2 * np.pi * k / 300)])
            x = plant.step(k * 1e-3, x, u, 1e-3, 2)  # compiled
            xs.append(x)
        runs.append(np.array(xs))
    assert np.isfinite(runs[0]).all()
    print(f'{world}: max |dq| {np.abs(runs[0][:, :2] - runs[1][:, :2]).max():.2e} rad, '
          f'max |dqd| {np.abs(runs[0][:, 2:] - runs[1][:, 2:]).max():.2e} rad/s')
    np.testing.assert_allclose(runs[0][:, :2], runs[1][:, :2], rtol=0, atol=1e-11)
    np.testing.assert_allclose(runs[0][:, 2:], runs[1][:, 2:], rtol=0, atol=1e-10)


def test_consecutive_steps_rotate_the_anchor_and_stay_on_the_direct_evaluation():
    """3000 consecutive steps (the anchor rotated by dt between exact evaluations every
    ANCHOR_EVERY_STEPS): the rows of steps 1000 (1000 rotations), 1001 (exact again) and 2999
    equal the direct evaluation; the phase drift stays far below 1e-11 rad."""
    from gimbal_sim.base_stages import ANCHOR_EVERY_STEPS
    motion = BaseMotion(MOTIONS['aircraft+vibration'])
    args, dt = motion.kernel_args, 1e-3
    stages = make_base_stages(args, 2)
    checked = 0
    for k in range(3000):
        fill_base_stages(k * dt, dt, 2, stages, args)
        assert stages.carried[0] == k % (ANCHOR_EVERY_STEPS + 1)
        if k in (ANCHOR_EVERY_STEPS, ANCHOR_EVERY_STEPS + 1, 2999):
            for j in range(int(stages.count[0])):
                rot, w, wd, a = _direct(stages.times[j], args)
                np.testing.assert_allclose(stages.rot[j], rot, rtol=0, atol=1e-12)
                np.testing.assert_allclose(stages.omega[j], w, rtol=1e-10, atol=1e-13)
                np.testing.assert_allclose(stages.alpha[j], wd, rtol=1e-10, atol=1e-11)
                np.testing.assert_allclose(stages.accel[j], a, rtol=1e-10, atol=1e-11)
                checked += 1
    assert checked == 15
    # A step that does not follow the one held is anchored exactly.
    fill_base_stages(5.0, dt, 2, stages, args)
    assert stages.carried[0] == 0
