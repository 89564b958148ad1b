#!/usr/bin/env bash
# Demo-side benchmark: generates N demos of K segments (JSONL, CALVIN
# domain, random feasible behavior sequences from the six task problems),
# then times `bladec verify` and `bladec annotate` on them in --release and
# prints a Markdown table with demos/s and peak RSS (/usr/bin/time -v).
# A second, 10x smaller run shows whether memory stays flat in the number
# of demos (JSONL is streamed in fixed-size batches).
#
#   bench/demos.sh [N] [K]      (defaults: 100000 demos, 10 segments)
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-100000}
K=${2:-10}
cargo build --release -q -p bladec -p bladec-bench
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
DOMAIN=domains/calvin/domain.bpddl
gen() { ./target/release/gen-demos --domain $DOMAIN --problems domains/calvin/problems/*.bpddl --count "$1" --segments "$K" --seed 7 --out "$2" 2>/dev/null; }
gen "$N" "$tmp/big.jsonl"
gen $((N / 10)) "$tmp/small.jsonl"

# run LABEL DEMOS FILE CMD...: one table row.
run() {
  local label=$1 n=$2 file=$3
  shift 3
  /usr/bin/time -v "$@" >/dev/null 2>"$tmp/time" || { cat "$tmp/time"; exit 1; }
  local secs rss cpu
  secs=$(awk -F': ' '/Elapsed \(wall clock\)/ {n=split($2,a,":"); s=0; for(i=1;i<=n;i++) s=s*60+a[i]; print s}' "$tmp/time")
  cpu=$(awk -F': ' '/User time/ {u=$2} /System time/ {s=$2} END {print u+s}' "$tmp/time")
  rss=$(awk -F': ' '/Maximum resident set size/ {printf "%.1f", $2/1024}' "$tmp/time")
  local mb
  mb=$(awk -v b="$(stat -c %s "$file")" 'BEGIN {printf "%.0f", b/1048576}')
  awk -v l="$label" -v n="$n" -v s="$secs" -v c="$cpu" -v r="$rss" -v mb="$mb" 'BEGIN {printf "| %s | %d | %d | %.2f | %.0f | %.2f | %.0f | %s |\n", l, n, mb, s, n/s, c, n/c, r}'
}

echo "## bladec demos ($(nproc) cores, $K segments per demo; load average before: $(cut -d' ' -f1 /proc/loadavg), after: see below)"
echo
echo "| command | demos | input MiB | wall s | demos/s | CPU s | demos per CPU-s | peak RSS MiB |"
echo "|---|---:|---:|---:|---:|---:|---:|---:|"
run "verify" "$N" "$tmp/big.jsonl" ./target/release/bladec verify $DOMAIN "$tmp/big.jsonl" --format json
run "verify (N/10)" $((N / 10)) "$tmp/small.jsonl" ./target/release/bladec verify $DOMAIN "$tmp/small.jsonl" --format json
run "annotate -o labels.jsonl" "$N" "$tmp/big.jsonl" ./target/release/bladec annotate $DOMAIN "$tmp/big.jsonl" -o "$tmp/labels.jsonl"
rows=$(wc -l < "$tmp/labels.jsonl")
run "annotate (N/10)" $((N / 10)) "$tmp/small.jsonl" ./target/release/bladec annotate $DOMAIN "$tmp/small.jsonl" -o "$tmp/labels-small.jsonl"
run "annotate -o labels.parquet" "$N" "$tmp/big.jsonl" ./target/release/bladec annotate $DOMAIN "$tmp/big.jsonl" -o "$tmp/labels.parquet"
pq_mb=$(awk -v b="$(stat -c %s "$tmp/labels.parquet")" 'BEGIN {printf "%.0f", b/1048576}')
run "annotate --first-last-only" "$N" "$tmp/big.jsonl" ./target/release/bladec annotate $DOMAIN "$tmp/big.jsonl" --first-last-only -o "$tmp/labels-fl.jsonl"
rows_fl=$(wc -l < "$tmp/labels-fl.jsonl")
echo
echo "Label rows written: $rows with propagation, $rows_fl first/last only ($(awk -v b="$(stat -c %s "$tmp/labels.jsonl")" 'BEGIN {printf "%.0f", b/1048576}') MiB of JSONL, $pq_mb MiB of Parquet)."
echo "Load average after: $(cut -d' ' -f1-3 /proc/loadavg)."
