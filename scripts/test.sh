#!/usr/bin/env bash
# The test command: bootstrap, build, run the whole pytest suite on a private DDS domain.
# Extra arguments go to pytest (e.g. scripts/test.sh -m "not slow" -k robust).
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
bash "$GIMBAL_ROOT/scripts/bootstrap.sh"
gimbal_activate
cd "$GIMBAL_ROOT"
# A private domain per run so parallel runs never see each other (0..101 are valid ids).
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( ( $$ % 90 ) + 10 ))}
echo "[test] ROS_DOMAIN_ID=$ROS_DOMAIN_ID ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE"
set +e
python -m pytest "$@"
rc=$?
set -e
if [ "$rc" = 5 ]; then echo "[test] pytest collected no tests: failing"; exit 1; fi
exit "$rc"
