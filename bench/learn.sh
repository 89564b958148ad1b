#!/usr/bin/env bash
# Learned state classifiers on the CALVIN desk, end to end, and the paper's
# ablation of automatic predicate annotation (Table 2 and the F1 numbers of
# Sec. 5.2): N simulated demos with observations; Algorithm 2's labels
# (BLADE, with propagation) and the first/last-frame baseline
# (`annotate --first-last-only`, Migimatsu and Bohg); the same network, the
# same demos, the same seed (so the same held-out demos) trained on each;
# held-out F1 against ground truth, overall, for object states (unary) and
# for relations (binary); then Table 1 with each learned perception
# (`sim eval --artifacts`, 20 initial states x 3 seeds per task). Prints
# Markdown tables with the paper's numbers beside ours, and the training
# time per label set.
#
#   bench/learn.sh [--n 1000] [--seed 1] [--epochs 10] [--out /tmp/bladec-learn] [--states 20] [--seeds 3]
#
# Needs libtorch (bash ../shared/scripts/install-libtorch.sh ~/.cache/bladec-libtorch);
# builds `cargo build --release -p bladec --features torch` (or measures
# the binary `BLADEC=path/to/bladec` names).
set -euo pipefail
cd "$(dirname "$0")/.."
N=1000
SEED=1
EPOCHS=10
OUT=/tmp/bladec-learn
STATES=20
SEEDS=3
while [ $# -gt 0 ]; do
  case "$1" in
    --n) N="$2"; shift 2 ;;
    --seed) SEED="$2"; shift 2 ;;
    --epochs) EPOCHS="$2"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    --states) STATES="$2"; shift 2 ;;
    --seeds) SEEDS="$2"; shift 2 ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
LIBTORCH_PREFIX="${LIBTORCH_PREFIX:-$HOME/.cache/bladec-libtorch}"
bash ../shared/scripts/install-libtorch.sh "$LIBTORCH_PREFIX" >/dev/null
# shellcheck disable=SC1091
source "$LIBTORCH_PREFIX/env.sh"
if [ -n "${BLADEC:-}" ]; then
  BIN="$(realpath "$BLADEC")"   # a prebuilt binary with --features torch
else
  cargo build -q --release -p bladec --features torch
  BIN="${CARGO_TARGET_DIR:-target}/release/bladec"
fi
DOMAIN=domains/calvin/domain.bpddl
mkdir -p "$OUT"
# Milliseconds of wall clock a command takes, written to a file.
timed() { local file="$1"; shift; local t0; t0=$(date +%s%N); "$@"; echo $(( ($(date +%s%N) - t0) / 1000000 )) > "$file"; }

if [ ! -f "$OUT/demos/.complete-$N-$SEED" ]; then
  rm -rf "$OUT/demos"
  timed "$OUT/demos.seconds" "$BIN" sim demos --scene calvin --n "$N" --seed "$SEED" -o "$OUT/demos" >"$OUT/demos.log"
  touch "$OUT/demos/.complete-$N-$SEED"
fi
"$BIN" annotate "$DOMAIN" "$OUT/demos" -o "$OUT/blade.jsonl" 2>"$OUT/annotate-blade.log"
"$BIN" annotate "$DOMAIN" "$OUT/demos" --first-last-only -o "$OUT/first-last.jsonl" 2>"$OUT/annotate-first-last.log"
# The two label sets train at once, one process (one libtorch thread) per
# core; each time is then an upper bound on training alone on 2 cores.
for labels in blade first-last; do
  timed "$OUT/train-$labels.seconds" "$BIN" train classifiers "$DOMAIN" --labels "$OUT/$labels.jsonl" --demos "$OUT/demos" \
    -o "$OUT/$labels" --seed "$SEED" --epochs "$EPOCHS" --device cpu >"$OUT/train-$labels.txt" 2>"$OUT/train-$labels.log" &
done
wait
cut -d' ' -f1-3 /proc/loadavg > "$OUT/train.load"
# A failed episode is a result here, not an error (--min-success 0).
for labels in blade first-last; do
  "$BIN" sim eval --scene calvin --states "$STATES" --seeds "$SEEDS" --min-success 0 --artifacts "$OUT/$labels/artifacts.toml" >"$OUT/eval-$labels.txt"
done
"$BIN" sim eval --scene calvin --states "$STATES" --seeds "$SEEDS" --min-success 0 >"$OUT/eval-truth.txt"
python3 bench/learn_tables.py "$OUT" "$N" "$SEED" "$EPOCHS"
