#!/usr/bin/env bash
# The main job: bootstrap, then run the paper's experiments in the offline closed loop
# (truth model + laws + outer loop, no DDS) and print the metrics table.
# Output: runs/<timestamp>/metrics.json and summary.txt. Extra arguments go to the CLI.
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
bash "$GIMBAL_ROOT/scripts/bootstrap.sh"
gimbal_activate
cd "$GIMBAL_ROOT"
python -m gimbal_analysis.experiments "$@"
