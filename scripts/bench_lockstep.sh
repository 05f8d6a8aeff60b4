#!/usr/bin/env bash
# Benchmark of the simulator's lockstep throughput, over DDS.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
bash "$GIMBAL_ROOT/scripts/bootstrap.sh" >/dev/null
gimbal_activate
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( ( $$ % 90 ) + 10 ))}
python "$GIMBAL_ROOT/benchmarks/lockstep_throughput.py" "$@"
