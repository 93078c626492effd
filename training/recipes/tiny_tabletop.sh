#!/usr/bin/env bash
# The recipe of checkpoints/tiny-tabletop, end to end and resumable: run it
# again after an interruption and every finished step is skipped; a training
# stage continues from its state.pt (docs/TRAINING.md).
#
#   training/recipes/tiny_tabletop.sh [MINUTES_A] [MINUTES_B]    (defaults 45 and 40; 2 CPU cores)
#
# 1. expert demonstrations of the seven tasks (400 per task, seeds 0..; held-out val seeds 900000..);
# 2. stage A, the per-frame policy (train_policy.py) from the memory-free base: absolute end-effector
#    targets, the robot's state as a token, a timestep per sample, cosine schedule, EMA, bf16 autocast;
# 3. on-policy demonstrations (DAgger): stage A's checkpoint drives 60 episodes per task, the expert
#    drives half of the queries and labels every state;
# 4. stage B: the per-frame policy again on expert + on-policy data, from stage A's EMA weights;
# 5. export of stage B's EMA weights (F16) to checkpoints/tiny-tabletop and the parity fixture.
set -euo pipefail
cd "$(dirname "$0")/../.."
MINUTES_A=${1:-45}
MINUTES_B=${2:-40}
DATA=${LAMEM_RECIPE_DATA:-data/recipe_tiny}
RUN=${LAMEM_RECIPE_RUN:-runs/recipe_tiny}
OUT=${LAMEM_RECIPE_OUT:-checkpoints/tiny-tabletop}
PY=/usr/bin/python3
TRAIN=(training/train_policy.py --representation absolute --bf16 --threads 2)
scripts/deps.sh
scripts/build.sh >/dev/null
resume() { [ -f "$1/state.pt" ] && echo --resume || true; }

[ -f "$DATA/train/demos.lmdemo" ] || build/bin/lamem-record --out "$DATA/train" --episodes 400 --seed 0 --raw
[ -f "$DATA/val/demos.lmdemo" ] || build/bin/lamem-record --out "$DATA/val" --episodes 10 --seed 900000 --raw

# shellcheck disable=SC2046
$PY "${TRAIN[@]}" --data "$DATA/train" --val "$DATA/val" --init checkpoints/bases/dag_h/state.pt \
  --minutes "$MINUTES_A" --out "$RUN/a" $(resume "$RUN/a")
[ -f "$RUN/a/checkpoint/model.safetensors" ] || $PY "${TRAIN[@]}" --data "$DATA/train" --out "$RUN/a" --export "$RUN/a/checkpoint"

[ -f "$DATA/dag1/demos.lmdemo" ] || build/bin/lamem-record --out "$DATA/dag1" --episodes 60 --seed 500000 \
  --policy "$RUN/a/checkpoint" --expert-share 0.5 --raw
mkdir -p "$DATA/mix"
ln -sf "$(realpath "$DATA/train/demos.lmdemo")" "$DATA/mix/expert.lmdemo"
ln -sf "$(realpath "$DATA/dag1/demos.lmdemo")" "$DATA/mix/dag1.lmdemo"

# shellcheck disable=SC2046
$PY "${TRAIN[@]}" --data "$DATA/mix" --val "$DATA/val" --init "$RUN/a/stage.pt" --lr 2e-4 --warmup 50 \
  --minutes "$MINUTES_B" --out "$RUN/b" $(resume "$RUN/b")
$PY "${TRAIN[@]}" --data "$DATA/mix" --out "$RUN/b" --export "$OUT"
$PY training/make_checkpoint_parity.py --checkpoint "$OUT" --data "$DATA/val" --task pick_place --frames 24 \
  --out tests/fixtures/checkpoint_parity
