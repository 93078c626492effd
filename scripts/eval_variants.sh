#!/bin/sh
# Closed-loop evaluation of trained variants through the DDS pipeline:
# for each variant, lamem-eval --launch starts the four
# services on runs/<variant>/checkpoint and runs EPISODES held-out episodes of
# every tabletop task (the same seeds for every variant: a paired
# comparison), writing runs/eval/<variant>.json. "expert" evaluates the
# scripted expert (the ceiling). A variant whose JSON exists is skipped, so
# the script can be rerun after an interruption.
#
# Usage: scripts/eval_variants.sh EPISODES [RUNS_DIR] [VARIANTS...]
#   e.g. scripts/eval_variants.sh 50 runs expert full no_memory no_short no_long
# Then: training/lab/results_table.py expert=runs/eval/expert.json full=runs/eval/full.json ...
set -eu
[ $# -ge 1 ] || { echo "usage: $0 EPISODES [RUNS_DIR] [VARIANTS...]" >&2; exit 2; }
EPISODES=$1
RUNS=${2:-runs}
[ $# -ge 2 ] && shift 2 || shift $#
VARIANTS=${*:-expert full no_short no_long no_memory policy_side raw_retrieval}
BIN=${BUILD_DIR:-build}/bin
mkdir -p "$RUNS/eval"
for v in $VARIANTS; do
  out="$RUNS/eval/$v.json"
  if [ -f "$out" ]; then echo "== $v: $out exists, skipped" >&2; continue; fi
  echo "== $v" >&2
  if [ "$v" = expert ]; then
    "$BIN/lamem-eval" --policies expert --episodes "$EPISODES" --out "$out.tmp"
  else
    # The run dir (services' logs and vault stores) belongs to this script; one
    # left by an interrupted run would make lamem-eval refuse (episode ids collide).
    rm -rf "$RUNS/eval/$v-run"
    "$BIN/lamem-eval" --launch --checkpoint "$RUNS/$v/checkpoint" --policies model --episodes "$EPISODES" \
      --run-dir "$RUNS/eval/$v-run" --out "$out.tmp"
  fi
  mv "$out.tmp" "$out"
done
