#!/usr/bin/env bash
# Benchmark of the simulator's lockstep throughput, over DDS.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
gimbal_benchmark lockstep_throughput.py "$@"
