#!/usr/bin/env bash
# Command-line tools joining the running real-time stack: watchdog trips (benchmarks/cli_join.py).
#   scripts/bench_cli_join.sh [--clients 10] [--composed] [--rt-priority N] [--under-load N]
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
gimbal_benchmark cli_join.py "$@"
