"""Benchmark: the cost of one base-IMU sample (``ImuModel.measure``, compiled kernels) per grade
and attitude estimator, in-process, no DDS. Prints the median over repeats of the mean per
sample (us). Compare two checkouts by running this in each, the same minutes.

    scripts/bench_imu.sh [--samples 2000] [--repeat 7]
"""
import argparse
import time

from gimbal_model.params import GimbalParams
from gimbal_sim.base_motion import BaseMotion, BaseMotionConfig
from gimbal_sim.flight_path import FlightPathConfig
from gimbal_sim.imu import ImuModel
from gimbal_sim.imu_config import ImuConfig

CASES = {
    'ideal (noisy truth)': dict(),
    'industrial, complementary': dict(grade='industrial'),
    'industrial, gnss_ins': dict(grade='industrial', estimator='gnss_ins'),
}


def main() -> None:
    """Command line: the options of the module docstring."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--samples', type=int, default=2000)
    ap.add_argument('--repeat', type=int, default=7)
    args = ap.parse_args()
    g = GimbalParams.from_urdf().gravity_m_s2
    path = FlightPathConfig(profile='orbit', speed_m_s=25.0, radius_m=300.0,
                            attitude='coordinated')
    motion = BaseMotion(BaseMotionConfig(profile='sinusoid'), g, path)
    bases = [motion(k * 1e-3) for k in range(args.samples)]
    for name, kw in CASES.items():
        try:
            cfg = ImuConfig(**kw)
        except (TypeError, ValueError) as exc:   # an older checkout without this estimator
            print(f'{name:28s}: not available ({exc})')
            continue
        try:
            imu = ImuModel(cfg, g, motion)
        except TypeError:                        # an older checkout: no motion argument
            imu = ImuModel(cfg, g)
        imu.measure(0.0, bases[0])               # load the kernel
        means = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            for k, base in enumerate(bases):
                imu.measure(k * 1e-3, base)
            means.append((time.perf_counter() - t0) / len(bases) * 1e6)
            imu.queue.clear()
        means.sort()
        print(f'{name:28s}: {means[len(means) // 2]:6.2f} us per sample (median of '
              f'{args.repeat}, {means[0]:.2f}-{means[-1]:.2f})', flush=True)


if __name__ == '__main__':
    main()
