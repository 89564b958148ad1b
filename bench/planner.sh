#!/usr/bin/env bash
# Planner benchmark: bladec against Fast Downward (lama-first, eager greedy
# FF), LAPKT BFWS and pyperplan in one run, every plan checked by the shared
# validator (see bench/planner_bench.py for the options).
#   bench/planner.sh [BENCH_DIR] [-t SEC] [-p PEERS] [-d DOMAINS] [--bladec NAME=ARGS]... [--reuse DIR] [--reuse-bladec]
set -euo pipefail
cd "$(dirname "$0")/.."
BENCH=${1:-../shared/benchmarks/ipc}
shift || true
exec python3 bench/planner_bench.py "$BENCH" "$@"
