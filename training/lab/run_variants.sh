#!/bin/sh
# Trains every variant on the same data and budget (training/notebook/training-recipes-1-19.md,
# "Budget plan"), one after the other, then overlays their loss curves.
# Resumable: run it again after an interruption and each variant continues
# from its runs/<variant>/state.pt (a finished one returns at once).
#
# Usage: training/lab/run_variants.sh DATA STEPS MINUTES [RUNS_DIR] [VARIANTS...]
#   e.g. training/lab/run_variants.sh data/tabletop 600 45 runs
set -eu
[ $# -ge 3 ] || { echo "usage: $0 DATA STEPS MINUTES [RUNS_DIR] [VARIANTS...]" >&2; exit 2; }
DATA=$1 STEPS=$2 MINUTES=$3
RUNS=${4:-runs}
[ $# -ge 4 ] && shift 4 || shift $#
VARIANTS=${*:-full no_short no_long no_memory policy_side raw_retrieval}
HERE=$(dirname "$0")
for v in $VARIANTS; do
  out="$RUNS/$v"
  resume=""
  [ -f "$out/state.pt" ] && resume="--resume"
  echo "== $v ($out) $resume" >&2
  /usr/bin/python3 "$HERE/../train.py" --data "$DATA" --variant "$v" --steps "$STEPS" --minutes "$MINUTES" \
    --out "$out" $resume
done
dirs=""
for v in $VARIANTS; do dirs="$dirs $RUNS/$v"; done
/usr/bin/python3 "$HERE/plot_curves.py" $dirs --out "$RUNS/loss_all.png"
