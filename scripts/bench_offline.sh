#!/usr/bin/env bash
# Benchmark: offline closed-loop throughput and Monte Carlo spread (no DDS).
#   scripts/bench_offline.sh [--monte-carlo 4 8 16]
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
bash "$GIMBAL_ROOT/scripts/bootstrap.sh" >/dev/null
gimbal_activate
python "$GIMBAL_ROOT/benchmarks/offline_closed_loop.py" "$@"
