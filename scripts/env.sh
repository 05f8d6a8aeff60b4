# Sourced by every script: the project root, the venv and the DDS network rule.
# shellcheck shell=bash
GIMBAL_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export GIMBAL_ROOT
# DDS never leaves this machine.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export PYTHONUNBUFFERED=1
# Fast DDS participants announce themselves every 0.2 s instead of every 3 s, so that a node
# that starts after another is matched within about 0.2 s, not at the older one's next
# announcement (2-3 s; see the file). A profile file of your own wins.
export FASTRTPS_DEFAULT_PROFILES_FILE=${FASTRTPS_DEFAULT_PROFILES_FILE:-$GIMBAL_ROOT/ros2_ws/src/gimbal_bringup/config/fastdds_discovery.xml}
# numba cache of the compiled offline loop (gimbal_loop.compiled_loop), inside the checkout.
export GIMBAL_NUMBA_CACHE=${GIMBAL_NUMBA_CACHE:-$GIMBAL_ROOT/.cache/numba}
# LLVM optimization level of numba's compiles (numba's default 3). Level 1 compiles the kernels
# of a fresh cache in 57 s instead of 78 s (warm_kernels --jobs 2; the offline loop 46.5 s
# instead of 65.0 s) and gives bit-identical results (no fastmath: 148 000 values of three
# realistic-world runs equal); the per-step kernels are as fast within 0-3 % and the compiled
# loop within the machine's spread (docs/measurements.md, twelfth session). A cache
# entry is loaded whatever the level it was compiled at.
export NUMBA_OPT=${NUMBA_OPT:-1}

gimbal_activate() {
  # shellcheck disable=SC1091
  . "$GIMBAL_ROOT/.venv/bin/activate"
  if [ -f "$GIMBAL_ROOT/ros2_ws/install/setup.bash" ]; then
    # setup.bash reads unset variables; relax nounset while sourcing it.
    local had_u=0; case $- in *u*) had_u=1; set +u;; esac
    # shellcheck disable=SC1091
    . "$GIMBAL_ROOT/ros2_ws/install/setup.bash"
    [ "$had_u" = 1 ] && set -u
  fi
  return 0
}

gimbal_benchmark() {  # gimbal_benchmark SCRIPT.py ARGS... [--under-load N]: bootstrap, activate,
  # own domain, N bounded CPU hogs beside it (scripts/load.sh), run
  bash "$GIMBAL_ROOT/scripts/bootstrap.sh" >/dev/null
  gimbal_activate
  export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( ( $$ % 90 ) + 10 ))}
  . "$GIMBAL_ROOT/scripts/load.sh"
  local script=$1; shift
  load_parse_args "$@"
  trap load_stop EXIT
  load_start "$GIMBAL_UNDER_LOAD"
  python "$GIMBAL_ROOT/benchmarks/$script" ${GIMBAL_ARGS[@]+"${GIMBAL_ARGS[@]}"}
}
