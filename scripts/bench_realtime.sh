#!/usr/bin/env bash
# Benchmark of the stack in real-time mode (1 kHz) over DDS.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
gimbal_benchmark realtime_sim.py "$@"
