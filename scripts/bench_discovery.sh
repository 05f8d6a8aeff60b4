#!/usr/bin/env bash
# How long a late-starting node waits for discovery, with and without the project's Fast DDS
# profile (see benchmarks/discovery.py).
#   scripts/bench_discovery.sh [--tries 6] [--gap 1.3] [--under-load N]
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/env.sh"
gimbal_benchmark discovery.py "$@"
