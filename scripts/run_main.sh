#!/usr/bin/env bash
# The main job: bootstrap, run every scenario of the paper's section 6 with every relevant law
# on the whole stack over DDS in lockstep, record each run to an MCAP bag, analyse all bags and
# print the comparison table.
#
#   bash scripts/run_main.sh [--out DIR]
#
# Output (default runs/<timestamp>/): <scenario>__<label>/bag (rosbag2 + MCAP) and node logs;
# analysis/comparison.md, analysis/metrics.json, analysis/<run>/{report.md, *.png}.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
out="$GIMBAL_ROOT/runs/$(date +%Y%m%d-%H%M%S)"
[ "${1:-}" = "--out" ] && out=$2
bash "$GIMBAL_ROOT/scripts/bootstrap.sh"
gimbal_activate
mkdir -p "$out"
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( ( $$ % 90 ) + 10 ))}

# scenario[+overlay]  law  gains  stabilization  label
runs=(
  "trapezoid_azimuth inverse_dynamics paper false inverse_dynamics"
  "trapezoid_azimuth robust paper false robust"
  "trapezoid_azimuth adaptive paper false adaptive"
  "trapezoid_azimuth+encoder_16bit inverse_dynamics paper false inverse_dynamics"
  "trapezoid_azimuth+encoder_16bit robust paper false robust"
  "trapezoid_azimuth+encoder_16bit adaptive paper false adaptive"
  "trapezoid_azimuth+encoder_19bit inverse_dynamics paper false inverse_dynamics"
  "trapezoid_azimuth+encoder_19bit robust paper false robust"
  "trapezoid_azimuth+encoder_19bit adaptive paper false adaptive"
  "trapezoid_elevation inverse_dynamics paper false inverse_dynamics"
  "trapezoid_elevation robust paper false robust"
  "trapezoid_elevation adaptive paper false adaptive"
  "shake_hold inverse_dynamics tuned true inverse_dynamics"
  "shake_hold robust tuned true robust"
  "shake_hold adaptive tuned true adaptive"
  "shake_hold robust tuned false robust_unstabilized"
  "shake_slew robust tuned true robust"
  "shake_slew adaptive tuned true adaptive"
  "sine_swing robust tuned true robust"
  "sine_swing adaptive tuned true adaptive"
)
t0=$(date +%s)
bags=(); laws=()
for r in "${runs[@]}"; do
  read -r scenario law gains stab label <<<"$r"
  overlay_args=()
  case "$scenario" in *+*) overlay_args=(--overlay "${scenario#*+}");; esac
  dir="$out/${scenario/+/_}__${label}"
  bash "$GIMBAL_ROOT/scripts/run_stack.sh" --scenario "${scenario%%+*}" --law "$law" \
    --gains "$gains" --stabilization "$stab" --mode lockstep --out "$dir" "${overlay_args[@]}"
  bags+=("$dir/bag"); laws+=("$law")
done
echo "[main] ${#runs[@]} runs recorded in $(( $(date +%s) - t0 )) s; analysing"
python -m gimbal_analysis.analyze "${bags[@]}" --out "$out/analysis" --quiet \
  --expect-laws "${laws[@]}"
echo "[main] report: $out/analysis/comparison.md ($(( $(date +%s) - t0 )) s in all)"
