#!/usr/bin/env bash
# Derived-predicate (PDDL 2.2 axiom) benchmark against Fast Downward: generates
# bench/derived/gen.py's problems into target/bench-derived, then runs
# planner_bench.py on them (pyperplan reads no axioms, so FD is the peer).
#   bench/derived.sh [-t SEC] [other planner_bench.py options]
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${CARGO_TARGET_DIR:-target}/bench-derived
rm -rf "$OUT"
python3 bench/derived/gen.py "$OUT"
exec python3 bench/planner_bench.py "$OUT" -p fd-ff --out bench-results/derived "$@"
