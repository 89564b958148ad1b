#!/usr/bin/env bash
# Language-server latency on a generated 5,000-line domain (release build):
# didChange of one line -> publishDiagnostics, median/p90/p99, and memory.
# Then the same on the CALVIN domain with its shipped demos (verified on
# every edit).
#   bench/lsp.sh [LINES] [EDITS]
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p bladec -p bladec-bench
./target/release/lsp-bench target/release/bladec --lines "${1:-5000}" --edits "${2:-300}"
echo
./target/release/lsp-bench target/release/bladec --edits "${2:-300}" --domain domains/calvin/domain.bpddl
