#!/usr/bin/env bash
# The recipe of checkpoints/tiny-tabletop, end to end and resumable: run it
# again after an interruption and every finished step is skipped, a training
# stage continues from its state.pt.
#
#   training/recipes/tiny_tabletop.sh [MINUTES]     (default 60; 2 CPU cores)
#
# 1. expert demonstrations of the seven tasks (seeds 0.., held-out val seeds 900000..);
# 2. the per-frame policy stage (train_policy.py): towers, projector, state
#    projector, LLaMA, weaver and DiT from the memory-free base, absolute
#    end-effector targets, the robot's state as a token, EMA, cosine schedule;
# 3. export of the EMA weights (F16) to checkpoints/tiny-tabletop.
set -euo pipefail
cd "$(dirname "$0")/../.."
MINUTES=${1:-60}
EPISODES=${LAMEM_RECIPE_EPISODES:-300}
DATA=${LAMEM_RECIPE_DATA:-data/recipe_tiny}
RUN=${LAMEM_RECIPE_RUN:-runs/recipe_tiny}
OUT=${LAMEM_RECIPE_OUT:-checkpoints/tiny-tabletop}
PY=/usr/bin/python3
scripts/deps.sh
scripts/build.sh >/dev/null
[ -f "$DATA/train/demos.lmdemo" ] || build/bin/lamem-record --out "$DATA/train" --episodes "$EPISODES" --seed 0 --raw
[ -f "$DATA/val/demos.lmdemo" ] || build/bin/lamem-record --out "$DATA/val" --episodes 10 --seed 900000 --raw
RESUME=(); [ -f "$RUN/state.pt" ] && RESUME=(--resume)
$PY training/train_policy.py --data "$DATA/train" --val "$DATA/val" --init checkpoints/bases/dag_h/state.pt \
  --representation absolute --minutes "$MINUTES" --out "$RUN" "${RESUME[@]}"
$PY training/train_policy.py --data "$DATA/train" --init checkpoints/bases/dag_h/state.pt \
  --representation absolute --out "$RUN" --export "$OUT"
