#!/usr/bin/env bash
# Benchmark: the cost of one base-IMU sample per grade and estimator (in-process, no DDS).
#   scripts/bench_imu.sh [--samples 2000] [--repeat 7] [--under-load N]
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
gimbal_benchmark imu_sample.py "$@"
