#!/usr/bin/env bash
# Learned behavior policies on the CALVIN desk, end to end (issue 15): N
# simulated demos (or a folder given with --demos, reused as it is), one
# diffusion policy per behavior trained from them (`bladec train policies`,
# timed with /usr/bin/time -v, the load average beside it), then
#   - per behavior: segments and frames trained and held out, the action
#     error of the sampled policy on its training demos and on held-out
#     demos against the best constant action, and how often the done head
#     agrees with the held-out segment ends (from report.json);
#   - per task (CALVIN tasks 1-6, STATES initial states x SEEDS seeds,
#     `bladec sim eval`): success with the scripted controllers and with
#     the learned policies, the ratio, and, when a classifier manifest is
#     given (--classifiers), both again with learned perception (the four
#     settings: repeated --artifacts), beside the paper's Table 1 numbers;
#   - the learned behaviors' calls and how often they reported done, and
#     the first failure of each task explained (the `tasks` example).
# Prints Markdown tables (bench/policy_tables.py) and writes everything
# under OUT.
#
#   bench/policy.sh [--n 1000] [--seed 1] [--epochs 25] [--states 20] [--seeds 3]
#                   [--out /tmp/bladec-policy] [--demos DIR] [--classifiers ARTIFACTS.toml]
#                   [--tasks 1,2,3,4,5,6] [--train-args "..."] [--reuse] [--bin DIR]
#
# --bin DIR runs the `bladec` and `examples/tasks` already built in DIR (a
# release folder) instead of building them.
# --reuse keeps OUT/policies, OUT/train.time and OUT/load.* from an earlier
# run (training is the long part) and runs only the evaluations and tables.
# --train-args passes more flags to `bladec train policies` (the ablation:
# "--no-history-from-before", "--no-start-bias", "--no-end-padding"), after
# the default "--hidden 128 --layers 2" (a denoiser small enough that 1,000
# demos train in 30 minutes on 2 cores; see README).
# Needs libtorch (bash ../shared/scripts/install-libtorch.sh ~/.cache/bladec-libtorch);
# builds `cargo build --release -p bladec --features torch` and the
# `tasks` example of bladec-policy.
set -euo pipefail
cd "$(dirname "$0")/.."
N=1000
SEED=1
EPOCHS=25
STATES=20
SEEDS=3
OUT=/tmp/bladec-policy
DEMOS=
CLASSIFIERS=
TASKS=1,2,3,4,5,6
TRAIN_ARGS="--hidden 128 --layers 2"
REUSE=
BINDIR=
while [ $# -gt 0 ]; do
  case "$1" in
    --n) N="$2"; shift 2 ;;
    --seed) SEED="$2"; shift 2 ;;
    --epochs) EPOCHS="$2"; shift 2 ;;
    --states) STATES="$2"; shift 2 ;;
    --seeds) SEEDS="$2"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    --demos) DEMOS="$2"; shift 2 ;;
    --classifiers) CLASSIFIERS="$2"; shift 2 ;;
    --tasks) TASKS="$2"; shift 2 ;;
    --train-args) TRAIN_ARGS="$TRAIN_ARGS $2"; shift 2 ;;
    --reuse) REUSE=1; shift ;;
    --bin) BINDIR="$2"; shift 2 ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
LIBTORCH_PREFIX="${LIBTORCH_PREFIX:-$HOME/.cache/bladec-libtorch}"
bash ../shared/scripts/install-libtorch.sh "$LIBTORCH_PREFIX" >/dev/null
# shellcheck disable=SC1091
source "$LIBTORCH_PREFIX/env.sh"
if [ -z "$BINDIR" ]; then
  cargo build -q --release -p bladec --features torch
  cargo build -q --release -p bladec-policy --features torch --example tasks
fi
TARGET="${BINDIR:-${CARGO_TARGET_DIR:-target}/release}"
BIN="$TARGET/bladec"
DOMAIN=domains/calvin/domain.bpddl
mkdir -p "$OUT"

if [ -z "$DEMOS" ]; then
  DEMOS="$OUT/demos"
  if [ ! -f "$DEMOS/.complete-$N-$SEED" ]; then
    rm -rf "$DEMOS"
    "$BIN" sim demos --scene calvin --n "$N" --seed "$SEED" -o "$DEMOS" >"$OUT/demos.log"
    touch "$DEMOS/.complete-$N-$SEED"
  fi
fi
[ -d "$DEMOS" ] || { echo "no demo folder $DEMOS" >&2; exit 2; }

# Training, timed; the load average of the machine before and after.
if [ -z "$REUSE" ] || [ ! -f "$OUT/policies/report.json" ]; then
  cut -d' ' -f1-3 /proc/loadavg >"$OUT/load.before"
  # shellcheck disable=SC2086
  /usr/bin/time -v -o "$OUT/train.time" "$BIN" train policies "$DOMAIN" --demos "$DEMOS" -o "$OUT/policies" \
    --seed "$SEED" --epochs "$EPOCHS" $TRAIN_ARGS >"$OUT/train.txt" 2>"$OUT/train.log"
  cut -d' ' -f1-3 /proc/loadavg >"$OUT/load.after"
fi

# The four settings: policies scripted or learned, perception ground truth or learned.
POLICIES="$OUT/policies/artifacts.toml"
eval_into() { local name="$1"; shift; "$BIN" sim eval --scene calvin --tasks "$TASKS" --states "$STATES" --seeds "$SEEDS" "$@" --min-success 0 --format json >"$OUT/eval-$name.json"; }
eval_into scripted
eval_into learned --artifacts "$POLICIES"
if [ -n "$CLASSIFIERS" ]; then
  eval_into scripted-classifiers --artifacts "$CLASSIFIERS"
  eval_into learned-classifiers --artifacts "$CLASSIFIERS" --artifacts "$POLICIES"
fi
# Calls of the learned behaviors and the first failures explained (ground-truth
# perception, seed 0 only: a diagnosis beside the tables, not a second score).
"$TARGET/examples/tasks" domains/calvin "$POLICIES" --tasks "$TASKS" --states "$STATES" --seeds 1 >"$OUT/tasks.txt"
python3 bench/policy_tables.py "$OUT" "$DEMOS" "$SEED" "$EPOCHS" "$STATES" "$SEEDS"
