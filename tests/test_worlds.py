"""World presets (issue #14): the files are the simulator's parameters, the ideal world is the
simulator's defaults, and the offline loops run the realistic world the same way (Python loop
on the nodes' cores and compiled loop, to 1e-9)."""
import numpy as np
import pytest

from gimbal_loop.experiments import shake_scenario
from gimbal_sim.simulator import SimulatorConfig
from gimbal_sim.worlds import WORLDS, WorldError, world_config, world_file, world_values


@pytest.mark.parametrize('world', WORLDS)
def test_world_files_are_simulator_parameters(world):
    values = world_values(world)
    assert values and world_file(world).endswith(f'worlds/{world}.yaml')
    world_config(world)  # the core configs accept them


def test_ideal_world_is_the_simulator_default_and_the_others_are_not():
    assert world_config('ideal') == SimulatorConfig()
    real = world_config('realistic')
    assert real.friction.model == 'lugre' and real.imu.attitude == 'estimated'
    assert real.imu.grade == 'industrial' and real.drive.current_loop_time_constant_s == 1e-3
    assert real.base_motion.vibration_rms_m_s2 == (4.9, 4.9, 4.9)
    assert real.base_motion.profile == 'none'   # the scenario's, not the world's
    assert world_config('harsh').imu.grade == 'consumer'


def test_an_unknown_world_is_rejected_with_the_reason():
    with pytest.raises(WorldError, match='world must be one of'):
        world_file('martian')


@pytest.mark.parametrize('parameter, reason', [
    ('friction.model: dahl', 'friction.model must be one of'),
    ('controller: robust', 'not simulator parameters'),
])
def test_a_bad_world_file_is_rejected_with_the_reason(tmp_path, parameter, reason):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(f'gimbal_sim:\n  ros__parameters:\n    {parameter}\n')
    with pytest.raises(WorldError, match=reason):
        world_values(str(bad))


@pytest.mark.slow
def test_realistic_world_python_and_compiled_loops_agree():
    py = shake_scenario('adaptive', 'tuned', True, duration_s=1.0, engine='python',
                        world='realistic')
    co = shake_scenario('adaptive', 'tuned', True, duration_s=1.0, engine='compiled',
                        world='realistic')
    for name in ('q_rad', 'qd_rad_s', 'q_ref_rad', 'torque_nm', 'los_error_rad'):
        np.testing.assert_allclose(getattr(co, name), getattr(py, name), rtol=0, atol=1e-9,
                                   err_msg=name)
    ideal = shake_scenario('adaptive', 'tuned', True, duration_s=1.0, engine='compiled')
    assert np.abs(co.torque_nm - ideal.torque_nm).max() > 1e-3   # the world changed the run
