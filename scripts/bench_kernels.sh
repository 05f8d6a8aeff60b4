#!/usr/bin/env bash
# Benchmark: one call of each per-step kernel (plant, base state, IMU, every law) through the
# dispatcher against its entry point (in-process, no DDS).
#   scripts/bench_kernels.sh [--calls 3000] [--repeat 7] [--under-load N]
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
gimbal_benchmark kernel_call.py "$@"
