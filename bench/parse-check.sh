#!/usr/bin/env bash
# Front-end benchmark: bladec's lex/parse/check/fmt throughput over a PDDL
# benchmark tree, then bladec against the parsers of Fast Downward's
# translator, pyperplan and unified-planning on the same (domain, problem)
# pairs, in one run. Peers come from PyPI via ../shared/scripts/peers.sh -S
# (a venv under ~/.cache); without them only bladec's table is printed.
#
#   bench/parse-check.sh [BENCH_DIR] [RUNS]
set -euo pipefail
cd "$(dirname "$0")/.."
BENCH=${1:-../shared/benchmarks/ipc}
RUNS=${2:-5}
VENV=${PEERS_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/bladec-peers-venv}
cargo build --release -q -p bladec-bench
echo "## bladec front end ($(nproc) cores, median of $RUNS runs)"
echo
./target/release/parse-check "$BENCH" --runs "$RUNS"
echo
if [ ! -x "$VENV/bin/python" ] && [ -x ../shared/scripts/peers.sh ]; then
  bash ../shared/scripts/peers.sh -S >/dev/null 2>&1 || true
fi
if [ ! -x "$VENV/bin/python" ]; then
  echo "(peer parsers not installed; run ../shared/scripts/peers.sh -S)"
  exit 0
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
./target/release/parse-check "$BENCH" --runs "$RUNS" --pairs > "$tmp/rows.tsv"
"$VENV/bin/python" bench/parse_peers.py "$BENCH" --runs "$RUNS" >> "$tmp/rows.tsv"
python3 - "$tmp/rows.tsv" <<'PY'
import sys, collections, statistics
rows = [l.rstrip("\n").split("\t") for l in open(sys.argv[1]) if l.strip()]
t = collections.defaultdict(dict)
for r in rows:
    t[r[0]][(r[1], r[2])] = None if r[3] == "NA" else float(r[3])
ours = t.pop("bladec")
print("## parse + check per (domain, problem) pair, against peer front ends")
print()
print("| peer | pairs parsed | peer total | bladec total (same pairs) | peer median/pair | bladec median/pair | speed-up |")
print("|---|---:|---:|---:|---:|---:|---:|")
for peer, res in t.items():
    ok = [k for k, v in res.items() if v is not None and k in ours]
    if not ok:
        continue
    pt = sum(res[k] for k in ok); bt = sum(ours[k] for k in ok)
    pm = statistics.median(res[k] for k in ok); bm = statistics.median(ours[k] for k in ok)
    print(f"| {peer} | {len(ok)}/{len(res)} | {pt:.2f} s | {bt*1e3:.1f} ms | {pm*1e3:.1f} ms | {bm*1e3:.2f} ms | {pt/bt:.0f}x |")
PY
