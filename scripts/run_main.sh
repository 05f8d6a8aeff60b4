#!/usr/bin/env bash
# The main job: bootstrap, run every scenario of the paper's section 6 with every relevant law
# on the whole stack over DDS in lockstep, record each run to an MCAP bag, analyse all bags and
# print the comparison table; then the LOS error budget of the world (offline, compiled loop).
#
#   bash scripts/run_main.sh [--out DIR] [--world NAME] [--separate] [--jobs N] [--under-load N]
#
# --world NAME (default realistic: friction, cable and drive the controller does not know, base
# vibration, an industrial IMU with an estimated attitude, an 18-bit encoder; run_stack.sh
# --world) is the world of every run; the paper's core comparison (both trapezoids and the
# LOS hold, every law) also runs in the ideal world, for reference (the table's world column).
#
# Each run is lockstep and lossless: run_stack.sh prints, per stream, stored/published (equal,
# or the run fails). By default simulator, controller and stabilizer run composed in one
# process (gimbal_bringup gimbal_stack: 1.7-1.8x real time in lockstep against 0.6-0.7x as
# separate processes on a slow machine; README, "Lockstep throughput"); --separate runs them
# as three processes. --under-load N runs N bounded CPU hogs beside it (scripts/load.sh).
# --jobs N (default 2, 1..8) runs N stacks at a time, each on a ROS domain of its own: lockstep
# runs are step-exact (commands act at their stamps), so the table does not depend on N or on
# the machine's load; a run's output is printed when it ends, in the order of the runs.
#
# Output (default runs/<timestamp>/): <scenario>__<label>/bag (rosbag2 + MCAP) and node logs;
# analysis/comparison.md, analysis/metrics.json, analysis/<run>/{report.md, *.png}.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
. "$GIMBAL_ROOT/scripts/load.sh"
out="$GIMBAL_ROOT/runs/$(date +%Y%m%d-%H%M%S)"
load_parse_args "$@"
set -- ${GIMBAL_ARGS[@]+"${GIMBAL_ARGS[@]}"}
composed=(--composed); world=realistic; jobs=2
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out=$2; shift 2;;
    --separate) composed=(); shift;;
    --world) world=$2; shift 2;;
    --jobs) jobs=$2; shift 2;;
    *) echo "run_main.sh: unknown option $1" >&2; exit 2;;
  esac
done
case "$jobs" in [1-8]) ;; *) echo "run_main.sh: --jobs takes 1..8" >&2; exit 2;; esac
bash "$GIMBAL_ROOT/scripts/bootstrap.sh"
trap load_stop EXIT
load_start "$GIMBAL_UNDER_LOAD"
gimbal_activate
mkdir -p "$out"
# Run i uses domain base + i % jobs, free again by then: run i starts once run i - jobs ended.
base_domain=${ROS_DOMAIN_ID:-$(( ( $$ % 90 ) + 10 ))}

# world  scenario[+overlay]  law  gains  stabilization  label
runs=()
add_runs() {  # add_runs WORLD "scenario law gains stab label"...
  local w=$1 r; shift
  for r in "$@"; do runs+=("$w $r"); done
}
add_runs "$world" \
  "trapezoid_azimuth inverse_dynamics paper false inverse_dynamics" \
  "trapezoid_azimuth robust paper false robust" \
  "trapezoid_azimuth adaptive paper false adaptive" \
  "trapezoid_azimuth+encoder_16bit inverse_dynamics paper false inverse_dynamics" \
  "trapezoid_azimuth+encoder_16bit robust paper false robust" \
  "trapezoid_azimuth+encoder_16bit adaptive paper false adaptive" \
  "trapezoid_azimuth+encoder_19bit inverse_dynamics paper false inverse_dynamics" \
  "trapezoid_azimuth+encoder_19bit robust paper false robust" \
  "trapezoid_azimuth+encoder_19bit adaptive paper false adaptive" \
  "trapezoid_elevation inverse_dynamics paper false inverse_dynamics" \
  "trapezoid_elevation robust paper false robust" \
  "trapezoid_elevation adaptive paper false adaptive" \
  "shake_hold inverse_dynamics tuned true inverse_dynamics" \
  "shake_hold robust tuned true robust" \
  "shake_hold adaptive tuned true adaptive" \
  "shake_hold robust tuned false robust_unstabilized" \
  "shake_slew robust tuned true robust" \
  "shake_slew adaptive tuned true adaptive" \
  "sine_swing robust tuned true robust" \
  "sine_swing adaptive tuned true adaptive"
[ "$world" = ideal ] || add_runs ideal \
  "trapezoid_azimuth inverse_dynamics paper false inverse_dynamics" \
  "trapezoid_azimuth robust paper false robust" \
  "trapezoid_azimuth adaptive paper false adaptive" \
  "trapezoid_elevation inverse_dynamics paper false inverse_dynamics" \
  "trapezoid_elevation robust paper false robust" \
  "trapezoid_elevation adaptive paper false adaptive" \
  "shake_hold inverse_dynamics tuned true inverse_dynamics" \
  "shake_hold robust tuned true robust" \
  "shake_hold adaptive tuned true adaptive"
t0=$(date +%s)
bags=(); laws=(); dirs=(); pids=(); failed=0; started=0; next=0
finish_next() {  # wait for the oldest run still going, print its output, note a failure
  local rc=0
  wait "${pids[$next]}" || rc=$?
  cat "${dirs[$next]}/run_stack.out"
  [ $rc = 0 ] || { echo "run_main.sh: run ${dirs[$next]} failed ($rc)" >&2; failed=1; }
  next=$(( next + 1 ))
}
stop_runs() {  # SIGTERM to the runs still going (run_stack.sh stops its nodes), then wait
  local pid
  for pid in ${pids[@]+"${pids[@]}"}; do kill -TERM "$pid" 2>/dev/null || true; done
  for pid in ${pids[@]+"${pids[@]}"}; do wait "$pid" 2>/dev/null || true; done
}
# A background job of a script ignores SIGINT: Ctrl-C reaches the runs through this trap.
trap 'echo "run_main.sh: interrupted, stopping the runs" >&2; stop_runs; exit 130' INT
trap 'echo "run_main.sh: terminated, stopping the runs" >&2; stop_runs; exit 143' TERM HUP
trap 'stop_runs; load_stop' EXIT
for i in "${!runs[@]}"; do
  while [ $(( i - next )) -ge "$jobs" ]; do finish_next; done
  [ $failed = 0 ] || break
  read -r w scenario law gains stab label <<<"${runs[$i]}"
  overlay_args=()
  case "$scenario" in *+*) overlay_args=(--overlay "${scenario#*+}");; esac
  dir="$out/${w}__${scenario/+/_}__${label}"
  mkdir -p "$dir"
  ROS_DOMAIN_ID=$(( base_domain + i % jobs )) bash "$GIMBAL_ROOT/scripts/run_stack.sh" \
    --scenario "${scenario%%+*}" --law "$law" \
    --gains "$gains" --stabilization "$stab" --mode lockstep --out "$dir" --world "$w" \
    ${overlay_args[@]+"${overlay_args[@]}"} ${composed[@]+"${composed[@]}"} \
    > "$dir/run_stack.out" 2>&1 &
  pids[i]=$!; dirs[i]=$dir; started=$(( i + 1 ))
  bags+=("$dir/bag"); laws+=("$law")
done
while [ "$next" -lt "$started" ]; do finish_next; done
pids=()
[ $failed = 0 ] || exit 1
echo "[main] ${#runs[@]} runs recorded in $(( $(date +%s) - t0 )) s; analysing"
python -m gimbal_analysis.analyze "${bags[@]}" --out "$out/analysis" --quiet \
  --expect-laws "${laws[@]}" --strict
echo "[main] LOS error budget of the $world world (offline, compiled loop)"
python -m gimbal_loop.error_budget --world "$world" --out "$out/analysis" | tail -n 22
echo "[main] report: $out/analysis/comparison.md, error budget: $out/analysis/error_budget.md" \
  "($(( $(date +%s) - t0 )) s in all)"
