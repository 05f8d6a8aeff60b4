"""Fill the numba cache of every compiled kernel: ``ros2 run gimbal_loop warm_kernels``.

The nodes call the compiled kernels (:func:`gimbal_model.jit.kernel`); in a fresh cache their
first call compiles (seconds), which would stall a node's first control step. The bootstrap runs
this once per build, so the nodes only load from the cache. It calls each kernel the way its
users do (same argument types), and the compiled offline loop once. A second run only loads
(about 2 s).
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from gimbal_control.laws import LAW_NAMES, make_law
from gimbal_control.laws.settings import load_gain_set
from gimbal_model.base_state import BaseState
from gimbal_model.jit import kernel_cache_dir, kernel_mode
from gimbal_model.params import GimbalParams
from gimbal_sim.base_motion import BaseMotion, BaseMotionConfig
from gimbal_sim.compiled_plant import CompiledPlant
from gimbal_sim.encoder import Encoder, EncoderConfig
from gimbal_sim.imu import ImuConfig, ImuModel
from gimbal_model.frames import GimbalFrames
from gimbal_sim.payload_imu import PayloadImu, PayloadImuConfig
from los_stabilizer.outer_loop import OuterLoop
from los_stabilizer.stabilization import LosStabilizer, StabilizerConfig

from .experiments import shake_scenario


def warm() -> list[tuple[str, float]]:
    """Call every compiled kernel once; returns ``(what, seconds)`` per kernel."""
    timings = []

    def timed(what, fn):
        t0 = time.perf_counter()
        fn()
        timings.append((what, time.perf_counter() - t0))

    params = GimbalParams.from_urdf()
    state = (np.array([0.1, 1.0]), np.array([0.01, -0.02]))
    reference = (np.array([0.11, 1.01]), np.zeros(2), np.zeros(2))
    for name in LAW_NAMES:
        law = make_law(name, params, load_gain_set('tuned'))
        timed(f'law {name}', lambda: law.compute(state, reference, 1e-3))
    stabilizer = LosStabilizer(StabilizerConfig())
    u = np.array([0.3, 0.2, 0.9]) / np.linalg.norm([0.3, 0.2, 0.9])
    timed('stabilizer', lambda: stabilizer.reference(u, np.zeros(3), np.zeros(3), np.eye(3),
                                                     np.zeros(3), 1e-3))
    timed('acceleration estimator', lambda: stabilizer.accel.update(np.zeros(3), 1e-3, 0.01))
    outer = OuterLoop(StabilizerConfig(), stabilization='hybrid')
    outer.initialize(0.0, state[0], np.eye(3))
    payload = (np.zeros(3), state[0], state[1])
    timed('stabilizer, payload modes', lambda: (outer.step(1e-3, np.eye(3), np.zeros(3), payload),
                                                outer.step(2e-3, np.eye(3), np.zeros(3), payload)))
    motion = BaseMotion(BaseMotionConfig(profile='sinusoid'))
    timed('base motion', lambda: motion(0.001))
    imu = ImuModel(ImuConfig(), params.gravity_m_s2)
    timed('IMU', lambda: imu.measure(0.0, motion(0.0)))
    timed('IMU, static base', lambda: imu.measure(0.001, BaseState.static()))
    timed('IMU, GNSS/INS with a history', lambda: ImuModel(ImuConfig(
        grade='industrial', estimator='gnss_ins', ground_alignment_s=0.01, in_flight_s=0.01),
        params.gravity_m_s2, motion).measure(0.0, motion(0.0)))
    payload_imu = PayloadImu(PayloadImuConfig(enabled=True), GimbalFrames.from_urdf().camera.rotation,
                             params.gravity_m_s2)
    timed('payload IMU', lambda: payload_imu.measure(0.0, state[0], state[1], motion(0.0)))
    encoder = Encoder(EncoderConfig(resolution_bits=18))
    timed('encoder', lambda: encoder.measure(state[0], state[1], 1e-3))
    plant = CompiledPlant(params, motion)
    timed('plant step', lambda: plant.step(0.0, np.array([0.0, 1.0, 0.0, 0.0]), np.zeros(2),
                                           1e-3, 2))
    timed('offline compiled loop', lambda: shake_scenario('robust', 'tuned', True, 0.002,
                                                          engine='compiled'))
    timed('offline compiled loop, realistic world', lambda: shake_scenario(
        'adaptive', 'tuned', True, 0.002, engine='compiled', world='realistic'))
    return timings


def main(argv=None) -> int:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args(argv)
    if kernel_mode() != 'compiled':
        print('warm_kernels: GIMBAL_KERNELS=interpreted, nothing to compile')
    t0 = time.perf_counter()
    timings = warm()
    slow = ', '.join(f'{w} {s:.1f} s' for w, s in timings if s > 0.5)
    print(f'warm_kernels: {len(timings)} kernels ready in {time.perf_counter() - t0:.1f} s '
          f'({slow or "all from the cache"}); cache {kernel_cache_dir()}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
