#!/usr/bin/env bash
# Planner benchmark against Fast Downward and pyperplan (see bench/planner_bench.py).
#   bench/planner.sh [BENCH_DIR] [-t SEC] [-p PEERS] [--reuse PEERS_OUTPUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
BENCH=${1:-../shared/benchmarks/ipc}
shift || true
exec python3 bench/planner_bench.py "$BENCH" "$@"
