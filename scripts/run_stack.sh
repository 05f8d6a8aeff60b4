#!/usr/bin/env bash
# Run the whole stack for one scenario and record it to an MCAP bag.
#
#   scripts/run_stack.sh --scenario shake_hold [--law robust] [--gains tuned]
#                        [--mode lockstep|realtime] [--duration S] [--stabilization off|indirect|direct|hybrid]
#                        [--out DIR] [--rt-priority N] [--overlay NAME] [--world NAME|FILE]
#                        [--recorder-param NAME:=VALUE ...] [--composed] [--view PORT]
#                        [--mavlink URL] [--monitor-rate HZ]
#
# Starts gimbal_controller, los_stabilizer, bag_recorder, scenario_commander and gimbal_sim
# (with `ros2 run` where ros2cli exists, else from ros2_ws/install/<pkg>/lib/<pkg>/<exe>),
# waits until the simulator has run the scenario (the commander exits by itself once every
# command is out), then stops every node (the bag is finalized)
# and prints, per stream, what the bag stored against what the nodes published (in lockstep the
# two must be equal: the run fails otherwise). Ctrl-C stops everything cleanly. Exits non-zero
# if a node died. The bag is DIR/bag (default runs/<timestamp>/<scenario>__<law>), node logs
# DIR/*.log.
# Every node runs in a process group of its own and is stopped through it (SIGINT to the group,
# as Ctrl-C in a terminal would): Jazzy's `ros2 run` does not forward SIGTERM to its child
# (ros2/ros2cli#895), so stopping only the wrapper would leave the node running.
# --world NAME (default ideal) gives the simulator the truth side of a world preset,
# gimbal_sim/config/worlds/NAME.yaml (ideal, realistic, harsh; or a file of that form): friction,
# cable and drive the controller does not know, base vibration, the IMU grade and the encoder.
# --overlay NAME adds gimbal_analysis/config/overlays/NAME.yaml after the scenario and world files
# (its values win), e.g. encoder_16bit.
# --rt-priority N (realtime mode; N in 2..98) runs gimbal_sim at SCHED_FIFO N+1, the controller
# at N and the stabilizer at N-1 (`chrt -f`; needs CAP_SYS_NICE or an rtprio limit).
# --composed runs simulator, controller and stabilizer as one process and one executor
# (gimbal_bringup gimbal_stack; the same three nodes, names, parameters and topics; at N).
# --view PORT also runs gimbal_view, the live 3D view for Foxglove, at ws://127.0.0.1:PORT
# (open it in the Foxglove app with gimbal_analysis/config/foxglove_layout.json).
# --mavlink URL also runs gimbal_mavlink's mavlink_gimbal (the MAVLink gimbal manager) on URL,
# e.g. udpin:127.0.0.1:14580.
# --monitor-rate HZ sends the monitoring topics (/sim/base_truth, /los/error,
# /gimbal/controller_state) at most HZ samples a second, by stamp (the nodes' monitor_rate_hz;
# default every sample): in real time with the recorder each of their 1 kHz messages costs the
# loop's thread a publish to another process. The loop topics keep every sample.
set -euo pipefail
# Job control: every background job (a node, or `ros2 run` and its node) gets a process group
# of its own, pgid = its PID, with SIGINT at its default (not ignored, as without job control).
set -m
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
scenario=""; law=robust; gains=tuned; mode=lockstep; duration=""; stabilization=""; out=""
rt_priority=0; overlay=""; rec_args=(); composed=false; world=ideal; view_port=""; mavlink_url=""
monitor_rate=""
while [ $# -gt 0 ]; do
  case "$1" in
    --scenario) scenario=$2; shift 2;;
    --law) law=$2; shift 2;;
    --gains) gains=$2; shift 2;;
    --mode) mode=$2; shift 2;;
    --duration) duration=$2; shift 2;;
    --stabilization) stabilization=$2; shift 2;;
    --out) out=$2; shift 2;;
    --rt-priority) rt_priority=$2; shift 2;;
    --overlay) overlay=$2; shift 2;;
    --world) world=$2; shift 2;;
    --recorder-param) rec_args+=(-p "$2"); shift 2;;
    --composed) composed=true; shift;;
    --view) view_port=$2; shift 2;;
    --mavlink) mavlink_url=$2; shift 2;;
    --monitor-rate) monitor_rate=$2; shift 2;;
    -h|--help) sed -n '2,37p' "$0"; exit 0;;
    *) echo "run_stack.sh: unknown option $1" >&2; exit 2;;
  esac
done
[ -n "$scenario" ] || { echo "run_stack.sh: --scenario is required" >&2; exit 2; }
case "$rt_priority" in ''|*[!0-9]*) echo "run_stack.sh: --rt-priority must be an integer" >&2; exit 2;; esac
case "$view_port" in *[!0-9]*) echo "run_stack.sh: --view needs a TCP port number" >&2; exit 2;; esac
case "$monitor_rate" in *[!0-9.e]*|*.*.*|.|e*) echo "run_stack.sh: --monitor-rate needs a rate" \
  "in Hz (>= 0; 0: every sample), got '$monitor_rate'" >&2; exit 2;; esac
if [ "$rt_priority" != 0 ]; then
  [ "$rt_priority" -ge 2 ] && [ "$rt_priority" -le 98 ] \
    || { echo "run_stack.sh: --rt-priority must be in 2..98 (0: off)" >&2; exit 2; }
  chrt -f "$rt_priority" true 2>/dev/null || { echo "run_stack.sh: SCHED_FIFO is not permitted" \
    "here (needs CAP_SYS_NICE or an rtprio limit); run without --rt-priority" >&2; exit 2; }
fi
[ -f "$GIMBAL_ROOT/ros2_ws/install/setup.bash" ] || bash "$GIMBAL_ROOT/scripts/bootstrap.sh"
gimbal_activate
share=$GIMBAL_ROOT/ros2_ws/install
scen=$share/gimbal_analysis/share/gimbal_analysis/config/scenarios/$scenario.yaml
gain_file=$share/gimbal_control/share/gimbal_control/config/gains_$gains.yaml
[ -f "$scen" ] || { echo "run_stack.sh: no scenario $scenario ($scen)" >&2; exit 2; }
[ -f "$gain_file" ] || { echo "run_stack.sh: no gain set $gains" >&2; exit 2; }
case "$world" in
  */*|*.yaml) world_file=$world;;
  *) world_file=$share/gimbal_sim/share/gimbal_sim/config/worlds/$world.yaml;;
esac
[ -f "$world_file" ] || { echo "run_stack.sh: no world $world ($world_file; worlds:" \
  "$(cd "$share/gimbal_sim/share/gimbal_sim/config/worlds" && printf '%s ' *.yaml | sed 's/\.yaml//g'))" >&2
  exit 2; }
scen_files=(--params-file "$scen" --params-file "$world_file")
if [ -n "$overlay" ]; then
  overlay_file=$share/gimbal_analysis/share/gimbal_analysis/config/overlays/$overlay.yaml
  [ -f "$overlay_file" ] || { echo "run_stack.sh: no overlay $overlay ($overlay_file)" >&2; exit 2; }
  scen_files+=(--params-file "$overlay_file")
fi
out=${out:-$GIMBAL_ROOT/runs/$(date +%Y%m%d-%H%M%S)/${scenario}__${law}}
mkdir -p "$out"
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( ( $$ % 90 ) + 10 ))}

run() {  # run PKG EXE ARGS... : the command line for one node
  local pkg=$1 exe=$2; shift 2
  if command -v ros2 >/dev/null 2>&1; then echo ros2 run "$pkg" "$exe" "$@"
  else echo "$share/$pkg/lib/$pkg/$exe" "$@"; fi
}
sim_time=false; sync=false
[ "$mode" = lockstep ] && { sim_time=true; sync=true; }
# The first step waits for the controller, the stabilizer, the recorder and the commander on
# /gimbal/joint_states (min_subscribers), so the bag starts with state 0; the commander
# subscribes only once the commands due at start are out (its start_gate), so they reach the
# stabilizer before the step of their stamp.
# The IMU likewise waits for the stabilizer and the recorder (min_imu_subscribers).
# The controller and the stabilizer in turn take joint states only once their first torque
# and reference reach the recorder as well as the simulator and the controller
# (min_torque_subscribers, min_reference_subscribers): the loop is matched end to end before
# state 0.
sim_args=(-p "mode:=$mode" -p exit_when_done:=true -p min_subscribers:=4
          -p min_imu_subscribers:=2)
ctrl_args=(-p min_torque_subscribers:=2)
stab_args=(-p min_reference_subscribers:=2)
double() {  # double VALUE: VALUE as a DOUBLE parameter (rcl reads "30" as an integer)
  case "$1" in *.*|*e*) echo "$1";; *) echo "$1.0";; esac
}
[ -z "$duration" ] || sim_args+=(-p "duration_s:=$(double "$duration")")
[ -n "$stabilization" ] && stab_args+=(-p "stabilization:=$stabilization")
if [ -n "$monitor_rate" ]; then  # every node that publishes a monitoring topic
  monitor_rate=$(double "$monitor_rate")
  sim_args+=(-p "monitor_rate_hz:=$monitor_rate")
  ctrl_args+=(-p "monitor_rate_hz:=$monitor_rate")
  stab_args+=(-p "monitor_rate_hz:=$monitor_rate")
fi
case "$stabilization" in  # the payload modes read the payload gyro: the simulator makes it
  direct|hybrid) sim_args+=(-p payload_imu.enabled:=true);;
esac

declare -A pids
rt() {  # rt OFFSET|- : the chrt prefix for a node; empty without --rt-priority or for -
  [ "$rt_priority" = 0 ] || [ "$1" = - ] || echo chrt -f $(( rt_priority + $1 ))
}
start() {  # start NAME PRIORITY_OFFSET|- PKG EXE ARGS...
  local name=$1 offset=$2; shift 2
  # shellcheck disable=SC2046
  $(rt "$offset") $(run "$@") >"$out/$name.log" 2>&1 &
  pids[$name]=$!
}
group_alive() { kill -0 -- "-$1" 2>/dev/null; }  # any process left in group $1
wait_group() {  # wait_group PGID TENTHS : until the group is empty, at most TENTHS/10 s
  local i
  for ((i = 0; i < $2 * 2; i++)); do group_alive "$1" || return 0; sleep 0.05; done
  ! group_alive "$1"
}
stop_all() {
  # Each node through its process group: SIGINT, as Ctrl-C in a terminal (rclpy shuts down
  # cleanly, the recorder drains and finalizes the bag; `ros2 run` waits for its child and
  # returns the child's exit code). SIGTERM after 10 s, then a stack dump and SIGKILL.
  # One node at a time, the recorder last: DDS participant teardown in several processes at
  # once occasionally blocked one of them inside destroy_node() (rcl) until it was killed.
  local name pg
  for name in sim commander view mavlink controller stabilizer recorder; do
    pg=${pids[$name]:-}
    [ -n "$pg" ] || continue
    group_alive "$pg" || continue
    # A commander that said it is exiting (every command out and acknowledged) is left to end
    # by itself: a SIGINT landing after its node has gone, while `ros2 run` itself exits (no
    # KeyboardInterrupt handler left there, in Jazzy's as in tests/fake_ros2), ended the
    # wrapper with 130 and failed a complete run (seen on CI).
    if [ "$name" = commander ] && grep -q "exit_when_done: exiting" "$out/commander.log" \
        2>/dev/null; then
      wait_group "$pg" 100 && continue
      echo "run_stack.sh: commander still there 10 s after it said it was exiting" >&2
    fi
    kill -INT -- "-$pg" 2>/dev/null || true
    wait_group "$pg" 100 && continue
    echo "run_stack.sh: $name did not stop within 10 s of SIGINT: SIGTERM" >&2
    kill -TERM -- "-$pg" 2>/dev/null || true
    wait_group "$pg" 50 && continue
    echo "run_stack.sh: $name did not stop: killing it" >&2
    kill -USR1 -- "-$pg" 2>/dev/null || true  # stack dump into its log
    sleep 0.5
    kill -KILL -- "-$pg" 2>/dev/null || true
  done
}
# shellcheck disable=SC2329  # invoked by the traps below
on_signal() {  # on_signal WHAT EXIT_CODE: stop every node, then exit
  trap '' PIPE  # the output may be what went away: a write must not kill the clean-up
  echo "run_stack.sh: $1, stopping" >&2 || true
  stop_all
  trap - EXIT  # everything is stopped, and said
  exit "$2"
}
# Every way the script can be ended stops the nodes first: Ctrl-C, SIGTERM, a closed terminal
# (SIGHUP), a closed output pipe (SIGPIPE at the next write, e.g. `run_stack.sh ... | head`),
# and any other exit (the EXIT trap; stop_all skips groups already gone). Without this, bash
# dies of the signal and the nodes run on: seen, a recorder and a commander left on the domain
# that then wrote into the next run's bag.
trap 'on_signal interrupted 130' INT
trap 'on_signal terminated 143' TERM
trap 'on_signal "hung up (SIGHUP)" 129' HUP
trap 'on_signal "output closed (SIGPIPE)" 141' PIPE
# A reader that went away after the first line (`| head -1`) is seen only at the report, where
# an external command (sed) takes the SIGPIPE and errexit ends the script with its 141.
# shellcheck disable=SC2154  # exit_rc is assigned inside the trap's own text
trap 'exit_rc=$?; trap "" PIPE; stop_all
  [ "$exit_rc" != 141 ] || echo "run_stack.sh: output closed (SIGPIPE) at the report" >&2 || true' EXIT

# Every --params-file goes before every -p: rcl drops a later -p override of a file's value
# when another -p precedes that file.
common=(--ros-args "${scen_files[@]}" -p "use_sim_time:=$sim_time")
start recorder - gimbal_analysis bag_recorder "${common[@]}" -p "output_dir:=$out/bag" \
  ${rec_args[@]+"${rec_args[@]}"}
start commander - gimbal_analysis scenario_commander "${common[@]}" -p min_command_subscribers:=2 \
  -p exit_when_done:=true
[ -z "$view_port" ] || start view - gimbal_analysis gimbal_view "${common[@]}" -p "port:=$view_port"
[ -z "$mavlink_url" ] || start mavlink - gimbal_mavlink mavlink_gimbal "${common[@]}" \
  -p "url:=$mavlink_url"
if [ "$composed" = true ]; then
  # One process: a -p applies to every node that declares the name (each name here is declared
  # by one node only, use_sim_time by all).
  start sim 0 gimbal_bringup gimbal_stack --ros-args --params-file "$gain_file" \
    "${scen_files[@]}" -p "use_sim_time:=$sim_time" -p "controller:=$law" \
    -p "reference_sync:=$sync" "${ctrl_args[@]}" "${stab_args[@]}" "${sim_args[@]}"
else
  start controller 0 gimbal_control gimbal_controller_node --ros-args --params-file "$gain_file" \
    "${scen_files[@]}" -p "use_sim_time:=$sim_time" -p "controller:=$law" \
    -p "reference_sync:=$sync" "${ctrl_args[@]}"
  start stabilizer -1 los_stabilizer los_stabilizer_node "${common[@]}" "${stab_args[@]}"
  start sim 1 gimbal_sim gimbal_sim_node --ros-args "${scen_files[@]}" "${sim_args[@]}"
fi
echo "[run_stack] $scenario${overlay:++$overlay} world=$world law=$law gains=$gains mode=$mode composed=$composed" \
  "rt_priority=$rt_priority domain=$ROS_DOMAIN_ID -> $out"

status=0
declare -A exited  # node -> exit code, for a node that ended by itself during the run
while kill -0 "${pids[sim]}" 2>/dev/null; do
  for name in controller stabilizer recorder commander view mavlink; do
    [ -n "${pids[$name]:-}" ] && [ -z "${exited[$name]:-}" ] || continue
    if ! kill -0 "${pids[$name]}" 2>/dev/null; then
      rc=0; wait "${pids[$name]}" || rc=$?
      exited[$name]=$rc
      # The commander exits by itself (code 0) once every command is out (exit_when_done).
      [ "$name" = commander ] && [ "$rc" = 0 ] && continue
      echo "run_stack.sh: node $name died ($rc; see $out/$name.log)" >&2; status=1
    fi
  done
  [ $status = 0 ] || break
  sleep 0.2
done
if [ $status = 0 ]; then
  rc=0; wait "${pids[sim]}" || rc=$?
  [ $rc = 0 ] || { echo "run_stack.sh: gimbal_sim exited with $rc" >&2; status=1; }
fi
stop_all
for name in controller stabilizer recorder commander view mavlink; do
  [ -n "${pids[$name]:-}" ] || continue
  if [ -n "${exited[$name]:-}" ]; then rc=${exited[$name]}
  else rc=0; wait "${pids[$name]}" 2>/dev/null || rc=$?; fi
  if [ "$rc" != 0 ]; then echo "run_stack.sh: $name exited with $rc (see $out/$name.log)" >&2; status=1; fi
done
grep -h "done:" "$out/sim.log" | sed 's/^/[run_stack] /' || true
# command_timing at_stamp (the scenarios): a command delivered after its stamp acted on arrival,
# and the run is not step-exact; the stabilizer says so (in sim.log when composed).
if grep -qh "late so far" "$out"/*.log 2>/dev/null; then
  echo "[run_stack] a command arrived after its stamp and acted on arrival: not step-exact" \
    "($(grep -h "late so far" "$out"/*.log | tail -1 | sed 's/.*(\([0-9]* late so far\)).*/\1/'))"
fi
if [ -f "$out/bag/metadata.yaml" ]; then
  # Stored against published, per stream; in lockstep any difference fails the run.
  strict=(); [ "$mode" = lockstep ] && strict=(--exact)
  python -m gimbal_analysis.stream_counts "$out" "${strict[@]}" | sed 's/^/[run_stack] /'
  [ "${PIPESTATUS[0]}" = 0 ] || { echo "run_stack.sh: the bag is not complete" >&2; status=1; }
else
  echo "run_stack.sh: no bag written" >&2; status=1
fi
exit $status
