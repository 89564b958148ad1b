#!/usr/bin/env bash
# Bindings benchmark: the overhead of going through Python.
#   1. `annotate` through Python (bladec.annotate -> pyarrow.Table, and the
#      same written to Parquet) against `bladec annotate -o labels.parquet`
#      on the same generated CALVIN demos (release builds of both);
#   2. one executor step through a Python perception callback against the
#      runtime's own pass-through perception, same episodes;
#   3. the Ray path (bladec.ray.verify / annotate) with 1 and 2 workers.
# Prints Markdown tables.
#
#   bench/python.sh [N]     (default 100000 demos of 10 segments)
# VENV (default ~/.cache/bladec-ci-venv, as .ci/run makes it) must have
# maturin, pyarrow and ray; the extension is built in release into it.
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-100000}
VENV=${VENV:-$HOME/.cache/bladec-ci-venv}
export PATH="$VENV/bin:$PATH"
cargo build --release -q -p bladec -p bladec-bench
pip install -q --disable-pip-version-check --no-build-isolation --no-deps --force-reinstall ./python
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
./target/release/gen-demos --domain domains/calvin/domain.bpddl --problems domains/calvin/problems/*.bpddl \
  --count "$N" --segments 10 --seed 7 --out "$tmp/demos.jsonl" 2>/dev/null
python bench/python_bench.py --cli ./target/release/bladec --demos "$tmp/demos.jsonl" --tmp "$tmp"
