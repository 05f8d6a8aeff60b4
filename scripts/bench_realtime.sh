#!/usr/bin/env bash
# Benchmark of the simulator's real-time mode (1 kHz) with the controller, over DDS.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
bash "$GIMBAL_ROOT/scripts/bootstrap.sh" >/dev/null
gimbal_activate
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( ( $$ % 90 ) + 10 ))}
python "$GIMBAL_ROOT/benchmarks/realtime_sim.py" "$@"
