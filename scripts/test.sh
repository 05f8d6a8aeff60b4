#!/usr/bin/env bash
# The test command: bootstrap, build, run the whole pytest suite on a private DDS domain.
# Extra arguments go to pytest (e.g. scripts/test.sh -m "not slow" -k robust).
#   --under-load N   run N bounded CPU hogs of the project's own beside the suite (scripts/load.sh):
#                    on a 2-core machine, --under-load 1 leaves the suite about half the machine
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
. "$GIMBAL_ROOT/scripts/load.sh"
load_parse_args "$@"
bash "$GIMBAL_ROOT/scripts/bootstrap.sh"
gimbal_activate
cd "$GIMBAL_ROOT"
# A private domain per run so parallel runs never see each other (0..101 are valid ids).
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( ( $$ % 90 ) + 10 ))}
echo "[test] ROS_DOMAIN_ID=$ROS_DOMAIN_ID ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE"
trap load_stop EXIT
load_start "$GIMBAL_UNDER_LOAD"
set +e
python -m pytest ${GIMBAL_ARGS[@]+"${GIMBAL_ARGS[@]}"}
rc=$?
set -e
if [ "$rc" = 5 ]; then echo "[test] pytest collected no tests: failing"; exit 1; fi
exit "$rc"
