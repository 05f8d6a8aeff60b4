"""Fill the numba cache of every compiled kernel: ``ros2 run gimbal_loop warm_kernels``.

The nodes call the compiled kernels (:func:`gimbal_model.jit.kernel`); in a fresh cache their
first call compiles (seconds), which would stall a node's first control step. The bootstrap runs
this once per build, so the nodes only load from the cache. It calls each kernel the way its
users do (same argument types), and the compiled offline loop once. A second run only loads
(3-5 s).

The kernels fall into groups (:data:`GROUPS`). With ``--jobs N`` the dispatchers that two groups
call compile first; the other groups then compile in ``N`` processes at once (numba compiles on
one core), so that no two processes write one function's cache. The parent then calls every
kernel once more; with the cache full that only loads, and a kernel that compiled again there is
named in the report (the run still succeeds: the check has just filled the cache).
"""
from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

#: A kernel that takes longer than this to become ready was compiled, not loaded (the first
#: kernel loaded from the cache takes about 0.6 s: numba starts up).
COMPILED_S = 1.0


def _timed(timings, what, fn):
    t0 = time.perf_counter()
    fn()
    timings.append((what, time.perf_counter() - t0))


def _state():
    return (np.array([0.1, 1.0]), np.array([0.01, -0.02]))


def _warm_shared(timings):
    from gimbal_sim.base_motion import BaseMotion, BaseMotionConfig
    from los_stabilizer.stabilization import LosStabilizer, StabilizerConfig
    motion = BaseMotion(BaseMotionConfig(profile='sinusoid'))
    _timed(timings, 'base motion', lambda: motion(0.001))
    stabilizer = LosStabilizer(StabilizerConfig())
    u = np.array([0.3, 0.2, 0.9]) / np.linalg.norm([0.3, 0.2, 0.9])
    _timed(timings, 'stabilizer', lambda: stabilizer.reference(
        u, np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3), 1e-3))


def _warm_offline_loop(timings):
    from .experiments import shake_scenario
    _timed(timings, 'offline compiled loop', lambda: shake_scenario(
        'robust', 'tuned', True, 0.002, engine='compiled'))
    _timed(timings, 'offline compiled loop, realistic world', lambda: shake_scenario(
        'adaptive', 'tuned', True, 0.002, engine='compiled', world='realistic'))


def _warm_sensors(timings):
    from gimbal_model.base_state import BaseState
    from gimbal_model.frames import GimbalFrames
    from gimbal_model.params import GimbalParams
    from gimbal_sim.base_motion import BaseMotion, BaseMotionConfig
    from gimbal_sim.imu import ImuModel
    from gimbal_sim.imu_config import ImuConfig
    from gimbal_sim.payload_imu import PayloadImu, PayloadImuConfig
    params = GimbalParams.from_urdf()
    state = _state()
    motion = BaseMotion(BaseMotionConfig(profile='sinusoid'))
    imu = ImuModel(ImuConfig(), params.gravity_m_s2)
    _timed(timings, 'IMU', lambda: imu.measure(0.0, motion(0.0)))
    _timed(timings, 'IMU, static base', lambda: imu.measure(0.001, BaseState.static()))
    _timed(timings, 'IMU, GNSS/INS with a history', lambda: ImuModel(ImuConfig(
        grade='industrial', estimator='gnss_ins', ground_alignment_s=0.01, in_flight_s=0.01),
        params.gravity_m_s2, motion).measure(0.0, motion(0.0)))
    payload_imu = PayloadImu(PayloadImuConfig(enabled=True),
                             GimbalFrames.from_urdf().camera.rotation, params.gravity_m_s2)
    _timed(timings, 'payload IMU', lambda: payload_imu.measure(0.0, state[0], state[1],
                                                               motion(0.0)))


def _warm_plant(timings):
    from gimbal_model.params import GimbalParams
    from gimbal_sim.base_motion import BaseMotion, BaseMotionConfig
    from gimbal_sim.compiled_plant import CompiledPlant
    motion = BaseMotion(BaseMotionConfig(profile='sinusoid'))
    plant = CompiledPlant(GimbalParams.from_urdf(), motion)
    _timed(timings, 'plant step', lambda: plant.step(0.0, np.array([0.0, 1.0, 0.0, 0.0]),
                                                     np.zeros(2), 1e-3, 2))


def _warm_controller(timings):
    from gimbal_control.laws import LAW_NAMES, make_law
    from gimbal_control.laws.settings import load_gain_set
    from gimbal_model.params import GimbalParams
    from gimbal_sim.encoder import Encoder, EncoderConfig
    from los_stabilizer.outer_loop import OuterLoop
    from los_stabilizer.stabilization import LosStabilizer, StabilizerConfig
    params = GimbalParams.from_urdf()
    state = _state()
    reference = (np.array([0.11, 1.01]), np.zeros(2), np.zeros(2))
    for name in LAW_NAMES:
        law = make_law(name, params, load_gain_set('tuned'))
        _timed(timings, f'law {name}', lambda: law.compute(state, reference, 1e-3))
    stabilizer = LosStabilizer(StabilizerConfig())
    _timed(timings, 'acceleration estimator', lambda: stabilizer.accel.update(
        np.zeros(3), 1e-3, 0.01))
    outer = OuterLoop(StabilizerConfig(), stabilization='hybrid')
    outer.initialize(0.0, state[0], np.eye(3))
    payload = (np.zeros(3), state[0], state[1])
    _timed(timings, 'stabilizer, payload modes', lambda: (
        outer.step(1e-3, np.eye(3), np.zeros(3), payload),
        outer.step(2e-3, np.eye(3), np.zeros(3), payload)))
    encoder = Encoder(EncoderConfig(resolution_bits=18))
    _timed(timings, 'encoder', lambda: encoder.measure(state[0], state[1], 1e-3))


def _warm_nodes(timings):
    _warm_sensors(timings)
    _warm_plant(timings)
    _warm_controller(timings)


#: Group name -> function that calls the group's kernels. ``shared`` holds the compiled
#: dispatchers that both other groups call (the offline loop's set-up calls the base motion's
#: state and the LOS reference): with ``jobs > 1`` it compiles first, alone, so that the two
#: processes after it only load those and each writes cache entries of its own (numba's index of
#: a function is read, updated and written back, so two processes that each add an entry to one
#: index can lose one, or give two entries one data file). The other two groups share compiled
#: code only within one process: alone, the offline loop takes about 100 s on a fresh cache
#: (2-core machine) and the nodes' kernels about 80 s; one after the other, about 130 s.
GROUPS = {
    'shared': _warm_shared,
    'nodes': _warm_nodes,
    'offline loop': _warm_offline_loop,
}
#: The groups that compile first, in this process, before the others compile in parallel.
SERIAL_FIRST = ('shared',)
#: The groups that compile in parallel (``jobs > 1``): at most this many processes are useful.
PARALLEL = tuple(name for name in GROUPS if name not in SERIAL_FIRST)


def warm_group(name: str) -> list[tuple[str, float]]:
    """Call the kernels of group ``name`` of :data:`GROUPS`; returns ``(what, seconds)`` each."""
    timings = []
    GROUPS[name](timings)
    return timings


def warm(jobs: int = 1) -> list[tuple[str, float]]:
    """Call every compiled kernel once; returns ``(what, seconds)`` per kernel.

    ``jobs > 1``: :data:`SERIAL_FIRST` compiles here, then the other groups in that many spawned
    processes; the kernels are then called here again, which loads them (the returned timings
    are the groups' own, plus any kernel that compiled here again, named ``... (again)``).
    """
    if jobs < 1:
        raise ValueError(f'jobs must be >= 1, got {jobs}')
    if jobs == 1:
        return [t for name in GROUPS for t in warm_group(name)]
    timings = [t for name in SERIAL_FIRST for t in warm_group(name)]
    with ProcessPoolExecutor(max_workers=min(jobs, len(PARALLEL)),
                             mp_context=multiprocessing.get_context('spawn')) as pool:
        timings += [t for group in pool.map(warm_group, PARALLEL) for t in group]
    again = [(f'{what} (again)', s) for what, s in warm(1) if s > COMPILED_S]
    return timings + again


def main(argv=None) -> int:
    """Command line of ``ros2 run gimbal_loop warm_kernels``; returns the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--jobs', type=int, default=min(os.cpu_count() or 1, len(PARALLEL)),
                        help='processes that compile at once (default: the cores, at most '
                             f'{len(PARALLEL)}, the groups that compile in parallel)')
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error(f'--jobs must be >= 1, got {args.jobs}')
    from gimbal_model.jit import kernel_cache_dir, kernel_mode
    if kernel_mode() != 'compiled':
        print('warm_kernels: GIMBAL_KERNELS=interpreted, nothing to compile')
    t0 = time.perf_counter()
    timings = warm(args.jobs)
    slow = ', '.join(f'{w} {s:.1f} s' for w, s in timings if s > COMPILED_S)
    print(f'warm_kernels: {len(timings)} kernels ready in {time.perf_counter() - t0:.1f} s '
          f'with {args.jobs} job(s) ({slow or "all from the cache"}); cache {kernel_cache_dir()}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
