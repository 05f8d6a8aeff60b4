#!/usr/bin/env bash
# 10-minute real-time soak of the stack (outside CI): memory growth and rate over time.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
gimbal_benchmark soak.py "$@"
