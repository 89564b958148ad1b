#!/usr/bin/env bash
# Segmentation agreement over simulator demos: N generated demos of a scene
# are segmented from their proprioception streams and scored against the
# primitives that produced them (name and argument agreement, boundary
# error), and their rough segment windows re-segmented by body; with width
# noise added at each level in --noise, under the default thresholds and
# under explicit flags. Prints a Markdown table (no timings, so the dev
# profile, whose dependencies are optimised, is used).
#
#   bench/segment.sh [--scene domains/calvin] [--n 200] [--seed 1] [--noise 0,0.001,0.002]
set -euo pipefail
cd "$(dirname "$0")/.."
cargo run -q -p bladec-bench --bin segment-agreement -- "$@"
