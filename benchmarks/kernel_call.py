"""Benchmark: the cost of one call of each per-step kernel through numba's dispatcher against
the entry point of its one signature (``gimbal_model.jit.fixed_type_kernel``), in-process, no
DDS: the plant step, the base state, the IMU sample (realistic world, shake) and one step of
every control law. The two are timed in alternation, ``--repeat`` rounds of ``--calls`` calls
each; prints the median (and range) of the mean per call in us, and their ratio.

    scripts/bench_kernels.sh [--calls 3000] [--repeat 7] [--under-load N]
"""
import argparse
import time

import numpy as np

from gimbal_control.laws import LAW_NAMES, LawSettings, make_law
from gimbal_control.laws.kernels import adaptive_kernel, computed_torque_kernel
from gimbal_model.jit import kernel
from gimbal_model.params import GimbalParams
from gimbal_sim.base_motion import base_state_kernel
from gimbal_sim.compiled_plant import plant_step_kernel
from gimbal_sim.imu import imu_measure_kernel
from gimbal_sim.parameters import simulator_config
from gimbal_sim.simulator import Simulator
from gimbal_sim.worlds import world_values


def cases(calls: int):
    """(name, owner, attribute, dispatcher, call): ``call()`` makes ``calls`` calls of the
    public method that reaches ``owner.<attribute>``."""
    sim = Simulator(simulator_config({**world_values('realistic'),
                                      'base_motion.profile': 'shake'}),
                    GimbalParams.from_urdf())
    x, u = sim.x.copy(), np.array([0.01, -0.02])
    bases = [sim.motion(k * 1e-3) for k in range(calls)]

    def plant():
        for k in range(calls):
            sim.plant.step(k * 1e-3, x, u, 1e-3, 2)

    def motion():
        for k in range(calls):
            sim.motion(k * 1e-3)

    def imu():
        for k, base in enumerate(bases):
            sim.imu.measure(k * 1e-3, base)
        sim.imu.queue.clear()

    out = [('plant step', sim.plant, '_step', kernel(plant_step_kernel), plant),
           ('base state', sim.motion, '_state_kernel', kernel(base_state_kernel), motion),
           ('IMU sample', sim.imu, '_kernel', kernel(imu_measure_kernel), imu)]
    nominal = GimbalParams.from_urdf()
    state = ([0.3, 1.2], [0.1, -0.05])
    reference = (np.array([0.3, 1.21]), np.zeros(2), np.zeros(2))
    for name in LAW_NAMES:
        law = make_law(name, nominal, LawSettings())
        law.compute(state, reference, 1e-3)           # the entry point is made at the first step
        fn = adaptive_kernel if name == 'adaptive' else computed_torque_kernel

        def step(law=law):
            for _ in range(calls):
                law.compute(state, reference, 1e-3)
        out.append((f'law {name}', law, '_kernel', kernel(fn), step))
    return out


def main() -> None:
    """Command line: the options of the module docstring."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--calls', type=int, default=3000)
    ap.add_argument('--repeat', type=int, default=7)
    args = ap.parse_args()
    for name, owner, attr, dispatcher, call in cases(args.calls):
        entry = getattr(owner, attr)
        call()                                        # warm both
        setattr(owner, attr, dispatcher)
        call()
        times = {'dispatcher': [], 'entry point': []}
        for _ in range(args.repeat):
            for label, fn in (('dispatcher', dispatcher), ('entry point', entry)):
                setattr(owner, attr, fn)
                t0 = time.perf_counter()
                call()
                times[label].append((time.perf_counter() - t0) / args.calls * 1e6)
        setattr(owner, attr, entry)
        med = {k: float(np.median(v)) for k, v in times.items()}
        print(f'{name:24s}: ' + '; '.join(
            f'{k} {med[k]:6.2f} us ({min(v):.2f}-{max(v):.2f})' for k, v in times.items()) +
            f'; ratio {med["dispatcher"] / med["entry point"]:.2f}', flush=True)


if __name__ == '__main__':
    main()
