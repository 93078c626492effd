#!/usr/bin/env bash
# The README's main command: installs what is missing, builds, then runs the
# whole pipeline on this host with lamem-launch: the four services
# (encoder, memory, reasoner, action expert) as supervised processes on a
# free DDS domain, driven by lamem-eval on the synthetic tabletop: every task
# (five that need memory, two control tasks) for LAMEM_DEMO_EPISODES held-out
# episodes each, with the trained default checkpoint. Prints each task's
# success rate with its 95% interval, then where the logs and results.json
# are (var/run/<time>/ unless --run-dir is given).
# Extra arguments go to lamem-launch (e.g. --tasks hidden,cue,
# --memory-shards 2, --vendor fastdds, --client sim for the latency demo).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
scripts/build.sh
CHECKPOINT=${LAMEM_CHECKPOINT:-checkpoints/tiny-tabletop}
exec "${BUILD_DIR:-build}/bin/lamem-launch" --checkpoint "$CHECKPOINT" --client tabletop \
  --episodes "${LAMEM_DEMO_EPISODES:-5}" "$@"
