#!/usr/bin/env bash
# What a `bladec propose` run on CALVIN costs against the scripted
# OpenAI-compatible server of the tests (a real loopback HTTP server):
# requests, rounds, repairs and tokens of the paper's listing and of the
# simulator's demos, and the time bladec spends outside the model's
# answers (median of --repeat runs). Prints a Markdown table. The dev
# profile is used (its dependencies are optimised); add --release to
# cargo below for release timings.
#
#   bench/propose.sh [--repeat 3]
set -euo pipefail
cd "$(dirname "$0")/.."
cargo run -q -p bladec-bench --bin propose-cost -- "$@"
