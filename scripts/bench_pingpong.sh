#!/usr/bin/env bash
# The machine's floor: a two-process rclpy ping-pong at 1 kHz (see benchmarks/pingpong.py).
#   scripts/bench_pingpong.sh [--duration 8] [--rate 1000] [--under-load N]
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
gimbal_benchmark pingpong.py "$@"
