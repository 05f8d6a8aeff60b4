#!/usr/bin/env bash
# 10-minute real-time soak of the stack (outside CI): memory growth and rate over time.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
bash "$GIMBAL_ROOT/scripts/bootstrap.sh" >/dev/null
gimbal_activate
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( ( $$ % 90 ) + 10 ))}
python "$GIMBAL_ROOT/benchmarks/soak.py" "$@"
