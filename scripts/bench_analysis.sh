#!/usr/bin/env bash
# Benchmark: analysis time of a 60 s bag. Extra arguments go to benchmarks/analysis_time.py.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
bash "$GIMBAL_ROOT/scripts/bootstrap.sh" >/dev/null
gimbal_activate
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( ( $$ % 90 ) + 10 ))}
python "$GIMBAL_ROOT/benchmarks/analysis_time.py" "$@"
