#!/usr/bin/env bash
# The README's main command: installs what is missing, builds, then runs the
# whole pipeline on this host with lamem-launch: the four services
# (encoder, memory, reasoner, action expert) as supervised processes on a
# free DDS domain, and lamem-sim driving episodes of the synthetic tabletop
# through them. Prints per-episode and overall per-step latency, then where
# the logs and results.json are (var/run/<time>/ unless --run-dir is given).
# Extra arguments go to lamem-launch (e.g. --memory-shards 2, --vendor fastdds,
# -- --open-loop for lamem-sim).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
scripts/build.sh
CHECKPOINT=${LAMEM_CHECKPOINT:-checkpoints/tiny-untrained}
if [ "$CHECKPOINT" = checkpoints/tiny-untrained ]; then
  cat <<'NOTE'
================================================================================
NOTE: checkpoints/tiny-untrained is an UNTRAINED, seeded-random export of the
model. The pipeline runs end to end and the latencies are real, but the actions
it outputs are MEANINGLESS until a trained checkpoint ships.
================================================================================
NOTE
fi
exec "${BUILD_DIR:-build}/bin/lamem-launch" --checkpoint "$CHECKPOINT" \
  --episodes "${LAMEM_DEMO_EPISODES:-3}" --steps "${LAMEM_DEMO_STEPS:-20}" "$@"
