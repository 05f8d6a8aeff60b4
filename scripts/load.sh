# Sourced: a bounded CPU load of the project's own, for running tests and benchmarks on a busy
# machine (`--under-load N`: N busy processes; on a 2-core machine one of them halves what the
# stack gets). Each hog is a pure-Python busy loop that ends by itself after
# GIMBAL_LOAD_MAX_S (default 3600 s) and is stopped by load_stop (called from an EXIT trap).
# shellcheck shell=bash
GIMBAL_LOAD_PIDS=()

load_start() {  # load_start N
  local n=$1 i
  case "$n" in ''|*[!0-9]*) echo "--under-load takes a whole number, got '$n'" >&2; return 2;; esac
  for ((i = 0; i < n; i++)); do
    python3 -c "import time
end = time.monotonic() + ${GIMBAL_LOAD_MAX_S:-3600}
while time.monotonic() < end:
    for _ in range(100000):
        pass" &
    GIMBAL_LOAD_PIDS+=($!)
  done
  [ "$n" = 0 ] || echo "[load] $n CPU hog(s) running (pids ${GIMBAL_LOAD_PIDS[*]}; $(nproc) cores)"
}

load_stop() {
  local pid
  for pid in "${GIMBAL_LOAD_PIDS[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${GIMBAL_LOAD_PIDS[@]}"; do wait "$pid" 2>/dev/null || true; done
  GIMBAL_LOAD_PIDS=()
}

# Pull --under-load N out of the arguments: sets GIMBAL_UNDER_LOAD and GIMBAL_ARGS (the rest).
# shellcheck disable=SC2034  # both are read by the scripts that source this file
load_parse_args() {
  GIMBAL_UNDER_LOAD=0; GIMBAL_ARGS=()
  while [ $# -gt 0 ]; do
    case "$1" in
      --under-load) GIMBAL_UNDER_LOAD=${2:-}; shift 2 || { echo "--under-load needs N" >&2; return 2; };;
      --under-load=*) GIMBAL_UNDER_LOAD=${1#*=}; shift;;
      *) GIMBAL_ARGS+=("$1"); shift;;
    esac
  done
}
