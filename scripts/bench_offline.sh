#!/usr/bin/env bash
# Benchmark: offline closed-loop throughput and Monte Carlo spread (no DDS).
#   scripts/bench_offline.sh [--engine compiled|python|both] [--world realistic] [--monte-carlo 4 8 16]
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
gimbal_benchmark offline_closed_loop.py "$@"
