#!/usr/bin/env bash
# The recipe of checkpoints/tiny-tabletop (and of tiny-tabletop-no-memory): about 3.5 hours on 2 CPU cores, no GPU.
# Resumable: run it again after an interruption; finished steps are skipped and
# a stage continues exactly from its state.pt (docs/TRAINING.md).
#
#   training/recipes/tiny_tabletop.sh
#
# 1. expert demonstrations: 400 per task (seeds 0..), 10 per task held out for validation (seeds 900000..);
# 2. stage A, the per-frame policy (train_policy.py) from the memory-free base training/bases/dag_h:
#    absolute end-effector targets, the robot's state as a token of S_t, a timestep per sample, cosine
#    schedule, EMA, bf16 autocast; stopped at 1226 iterations for a DAgger round, then continued to 2357;
# 3. DAgger round 1: stage A at 1226 iterations drives, the expert drives half the queries (beta 0.5) and
#    labels every state: 60 episodes of pick_place, stack, restore, 25 of each other task;
# 4. stage B on expert + round-1 data from A's EMA weights, stopped at 924 for round 2, continued to 2871;
# 5. DAgger round 2 from stage B at 924 iterations (beta 0.3): 60 episodes of each control task, 25 of
#    each memory task;
# 6. stage C on everything from B's EMA weights, 3000 iterations;
# 7. data for stage D: 300 fresh expert episodes of each task but hidden, 700 of hidden recorded with
#    --settle 4 (the cup kept rising after the lift: an expert episode ends at the lift and shows the raised cup
#    once), and DAgger round 3 from C's export (beta 0.3: 60 pick_place, 60 stack; none of hidden: labelled by an
#    expert that knows the cup, a frame-only model's states teach this stage to average between the cups);
# 8. stage D, the action expert alone (--train-only action_expert: vision, projector, state projector, LLaMA and
#    weaver stay C's, so a memory stage trained on C's weights can take D's action expert), with C's statistics,
#    2000 iterations; its EMA weights (F16) are checkpoints/tiny-tabletop-no-memory, the "w/o dual memory" row;
# 9. stage E, the memory: the committed memory-stage base training/bases/memory_lift (train.py from C's weights
#    and D's action expert: curator, seeker, LLaMA and DiT trained on the memory tasks' answers; its README) exported,
#    then its action expert fitted alone on that model's own conditions (fit_expert.py: the vaults filled as at
#    inference), with an EMA, on stage D's data: E1;
# 10. DAgger round 4 from E1 (beta 0.3: 120 hidden, 40 each of stack, cue, pick_place), E2 = E1's action expert
#    refitted on all of it: the checkpoint, in F16; then the parity fixture (make_checkpoint_parity.py).
# The committed checkpoints were made by these steps, with stage A's first 600 iterations in float32 on one
# thread, and stage E from the base's float32 weights (the base holds them in bfloat16); a rerun gives
# checkpoints of the same recipe, not the same bytes.
set -euo pipefail
cd "$(dirname "$0")/../.."
D=${LAMEM_RECIPE_DATA:-data/recipe_tiny}
R=${LAMEM_RECIPE_RUN:-runs/recipe_tiny}
OUT=${LAMEM_RECIPE_OUT:-checkpoints/tiny-tabletop}
FRAME=${LAMEM_RECIPE_FRAME_OUT:-checkpoints/tiny-tabletop-no-memory}
PY=/usr/bin/python3
TRAIN=(training/train_policy.py --representation absolute --bf16 --threads 2 --val "$D/val" --val-every 500)
scripts/deps.sh
scripts/build.sh >/dev/null

record() {  # out, seed, beta, policy, tasks:episodes...
  local out=$1 seed=$2 beta=$3 policy=$4; shift 4
  [ -f "$out/done" ] && return
  mkdir -p "$out"
  for spec in "$@"; do
    build/bin/lamem-record --out "$out/${spec%%:*}" --tasks "${spec%%:*}" --episodes "${spec##*:}" --seed "$seed" \
      --policy "$policy" --expert-share "$beta" --raw
  done
  touch "$out/done"
}
stage() {  # run, steps, data, init, extra args...
  local run=$1 steps=$2 data=$3 init=$4; shift 4
  local resume=(); [ -f "$run/state.pt" ] && resume=(--resume)
  $PY "${TRAIN[@]}" --data "$data" --init "$init" --steps "$steps" --out "$run" "$@" "${resume[@]}"
}
export_to() { $PY "${TRAIN[@]}" --data "$2" --out "$1" --export "$3"; }  # run, data, checkpoint dir
mix() { mkdir -p "$1"; shift; for f in "$@"; do ln -sf "$(realpath "$f")" "$1/$(echo "$f" | tr / _)"; done; }

[ -f "$D/train/demos.lmdemo" ] || build/bin/lamem-record --out "$D/train" --episodes 400 --seed 0 --raw
[ -f "$D/val/demos.lmdemo" ] || build/bin/lamem-record --out "$D/val" --episodes 10 --seed 900000 --raw

A=(--schedule-steps 4700)
stage "$R/a" 1226 "$D/train" training/bases/dag_h/state.pt "${A[@]}"
[ -f "$R/a1226/model.safetensors" ] || export_to "$R/a" "$D/train" "$R/a1226"
record "$D/dag1" 500000 0.5 "$R/a1226" pick_place:60 stack:60 restore:60 sequence:25 hidden:25 count:25 cue:25
stage "$R/a" 2357 "$D/train" training/bases/dag_h/state.pt "${A[@]}"
export_to "$R/a" "$D/train" "$R/a2357"   # also writes $R/a/stage.pt, B's init

mix "$D/mix1" "$D/train/demos.lmdemo" "$D"/dag1/*/demos.lmdemo
B=(--lr 2e-4 --warmup 50 --schedule-steps 4800)
stage "$R/b" 924 "$D/mix1" "$R/a/stage.pt" "${B[@]}"
[ -f "$R/b924/model.safetensors" ] || export_to "$R/b" "$D/mix1" "$R/b924"
record "$D/dag2" 600000 0.3 "$R/b924" pick_place:60 stack:60 restore:25 sequence:25 hidden:25 count:25 cue:25
stage "$R/b" 2871 "$D/mix1" "$R/a/stage.pt" "${B[@]}"
export_to "$R/b" "$D/mix1" "$R/b2871"    # $R/b/stage.pt, C's init

mix "$D/mix2" "$D/train/demos.lmdemo" "$D"/dag1/*/demos.lmdemo "$D"/dag2/*/demos.lmdemo
stage "$R/c" 3000 "$D/mix2" "$R/b/stage.pt" --lr 1.5e-4 --warmup 50 --schedule-steps 3000
[ -f "$R/c3000/model.safetensors" ] || export_to "$R/c" "$D/mix2" "$R/c3000"

[ -f "$D/plain/demos.lmdemo" ] || build/bin/lamem-record --out "$D/plain" --episodes 300 --seed 810000 --raw \
  --tasks pick_place,stack,restore,sequence,count,cue
[ -f "$D/settle/demos.lmdemo" ] || build/bin/lamem-record --out "$D/settle" --episodes 700 --seed 790000 --raw \
  --tasks hidden --settle 4
record "$D/dag3" 820000 0.3 "$R/c3000" pick_place:60 stack:60
mix "$D/mix3" "$D/plain/demos.lmdemo" "$D/settle/demos.lmdemo" "$D"/dag3/*/demos.lmdemo
stage "$R/d" 2000 "$D/mix3" "$R/c3000" --train-only action_expert --stats "$R/c3000/dataset_statistics.json" \
  --lr 1e-4 --warmup 20 --schedule-steps 2000
$PY "${TRAIN[@]}" --data "$D/mix3" --out "$R/d" --export "$FRAME" --name tiny-tabletop-no-memory \
  --stats "$R/c3000/dataset_statistics.json" \
  --note "TRAINED per-frame policy (training/recipes/tiny_tabletop.sh, stage D): the robot's state as a token, absolute end-effector targets, three DAgger rounds, the action expert retrained on hidden's lift; memory off (the \"w/o dual memory\" row)"

FIT=($PY training/fit_expert.py --features "$R/features" --steps 3000 --schedule-steps 3000 --lr 1e-4 --warmup 20
     --ema 0.999 --threads 2)
fit() {  # run, checkpoint, data
  local resume=(); [ -f "$1/state.pt" ] && resume=(--resume)
  [ -f "$1/checkpoint/model.safetensors" ] || "${FIT[@]}" --out "$1" --checkpoint "$2" --data "$3" "${resume[@]}"
}
[ -f "$R/e0/model.safetensors" ] || $PY training/lab/export_run.py training/bases/memory_lift --out "$R/e0"
E="$D/plain/demos.lmdemo:200,$D/settle/demos.lmdemo,$D/dag3/pick_place/demos.lmdemo,$D/dag3/stack/demos.lmdemo"
fit "$R/e1" "$R/e0" "$E"
record "$D/dag4" 830000 0.3 "$R/e1/checkpoint" hidden:120 stack:40 cue:40 pick_place:40
E="$E,$(ls "$D"/dag4/*/demos.lmdemo | paste -sd,)"
fit "$R/e2" "$R/e1/checkpoint" "$E"
mkdir -p "$OUT"
cp "$R/e2/checkpoint"/{model.safetensors,tokenizer.model,dataset_statistics.json} "$OUT/"
$PY - "$R/e2/checkpoint/config.json" "$OUT/config.json" <<'PY'
import json, sys
c = json.load(open(sys.argv[1]))
c["name"] = "tiny-tabletop"
c["note"] = ("TRAINED memory policy (training/recipes/tiny_tabletop.sh): the robot's state as a token, absolute "
             "end-effector targets, gated memory tokens (4 units per vault) in the weaver's sequence, trained on the "
             "memory tasks' answers; the action expert fitted on the model's own conditions, with a DAgger round")
json.dump(c, open(sys.argv[2], "w"), indent=2)
PY
$PY training/fixtures/make_checkpoint_parity.py --checkpoint "$OUT" --data "$D/val" --task pick_place --frames 24 \
  --out tests/fixtures/checkpoint_parity
