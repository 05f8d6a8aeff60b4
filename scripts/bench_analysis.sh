#!/usr/bin/env bash
# Benchmark: analysis time of a 60 s bag. Extra arguments go to benchmarks/analysis_time.py.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
gimbal_benchmark analysis_time.py "$@"
