#!/usr/bin/env bash
# The bag round trip's timing beside the machine's floor (benchmarks/replay_roundtrip.py).
#   scripts/bench_replay.sh [--duration 10] [--runs 3] [--rate 1] [--bag BAG] [--delay 0.5] [--spin-us US]
#                           [--sched-slice-us US] [--rt-priority N] [--under-load N]
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
gimbal_benchmark replay_roundtrip.py "$@"
