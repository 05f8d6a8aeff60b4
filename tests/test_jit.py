"""gimbal_model.jit.fixed_type_kernel: the compiled entry point of one signature, for call sites
that convert every argument themselves. The simulator's per-step kernels (plant, base motion,
IMU) and every control law called through it give bit for bit what the dispatcher gives;
interpreted, it is the function itself."""
import numpy as np
import pytest

from gimbal_control.laws import LAW_NAMES, LawSettings, make_law
from gimbal_control.laws.kernels import adaptive_kernel, computed_torque_kernel

from gimbal_model.jit import fixed_type_kernel, kernel, kernel_mode
from gimbal_model.params import GimbalParams
from gimbal_sim.base_motion import base_state_kernel
from gimbal_sim.compiled_plant import plant_step_kernel
from gimbal_sim.imu import imu_measure_kernel
from gimbal_sim.parameters import simulator_config
from gimbal_sim.simulator import Simulator
from gimbal_sim.worlds import world_values


def _simulator(dispatched: bool) -> Simulator:
    sim = Simulator(simulator_config({**world_values('realistic'),
                                      'base_motion.profile': 'shake'}),
                    GimbalParams.from_urdf())
    if dispatched:   # the per-call dispatcher instead of the entry points
        sim.plant._step = kernel(plant_step_kernel)
        sim.imu._kernel = kernel(imu_measure_kernel)
        sim.motion._state_kernel = kernel(base_state_kernel)
    return sim


def test_the_entry_points_give_what_the_dispatcher_gives():
    sims = [_simulator(False), _simulator(True)]
    assert sims[0].plant._step is not sims[1].plant._step
    out = []
    for sim in sims:
        rows = []
        for k in range(300):
            base = sim.imu_due(k)
            samples = sim.imu_ready(k)
            sim.advance(np.array([0.01 * np.sin(0.01 * k), -0.02]))
            rows.append(np.concatenate([sim.x, np.asarray(base.rotation_world_from_base).ravel(),
                                        *(np.concatenate([s.rotation_world_from_base.ravel(),
                                                          s.angular_velocity_rad_s,
                                                          s.specific_force_m_s2])
                                          for s in samples)]))
        out.append(np.array(rows))
    np.testing.assert_array_equal(out[0], out[1])


def test_interpreted_it_is_the_function(monkeypatch):
    monkeypatch.setenv('GIMBAL_KERNELS', 'interpreted')
    assert fixed_type_kernel(plant_step_kernel, 0.0) is plant_step_kernel


@pytest.mark.parametrize('name', LAW_NAMES)
def test_every_law_at_its_entry_point_gives_what_the_dispatcher_gives(name):
    nominal = GimbalParams.from_urdf()
    laws = [make_law(name, nominal, LawSettings()) for _ in range(2)]
    fn = adaptive_kernel if name == 'adaptive' else computed_torque_kernel
    out = [[], []]
    for k in range(200):
        state = ([0.3 + 0.01 * np.sin(0.02 * k), 1.2], [0.1 * np.cos(0.02 * k), -0.05])
        reference = (np.array([0.3, 1.21]), np.zeros(2), np.zeros(2))
        for i, law in enumerate(laws):
            out[i].append(law.compute(state, reference, 0.001).torque_nm.copy())
        if k == 0:
            assert laws[0]._kernel is not kernel(fn)     # the entry point after the first step
            laws[1]._kernel = kernel(fn)                 # the dispatcher
    np.testing.assert_array_equal(np.array(out[0]), np.array(out[1]))
    with pytest.raises(ValueError):
        laws[0].compute(([0.1, 0.2, 0.3], [0.0, 0.0]), reference, 0.001)


def test_the_kernel_benchmark_times_each_entry_point_against_its_dispatcher(capsys):
    import importlib.util
    import os
    import sys
    path = os.path.join(os.path.dirname(__file__), '..', 'benchmarks', 'kernel_call.py')
    spec = importlib.util.spec_from_file_location('kernel_call', path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    calls = bench.cases(5)
    if kernel_mode() == 'compiled':
        for name, owner, attr, dispatcher, call in calls:
            assert getattr(owner, attr) is not dispatcher, name   # the entry point is in place
    argv = sys.argv
    sys.argv = ['kernel_call.py', '--calls', '5', '--repeat', '1']
    try:
        bench.main()
    finally:
        sys.argv = argv
    lines = capsys.readouterr().out.splitlines()
    assert [line.split(':')[0].strip() for line in lines] == [c[0] for c in calls]
    assert all('ratio' in line for line in lines)
