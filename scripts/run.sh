#!/usr/bin/env bash
# The README's main command: installs what is missing, builds, then runs the
# main job. Today that is the transport demo: Fast DDS and Cyclone DDS
# processes exchanging tensors on this host (latency and throughput per size).
# The full four-service pipeline replaces it once the services exist.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
scripts/build.sh
exec "${BUILD_DIR:-build}/bin/lamem-bench-transport" --iters "${LAMEM_DEMO_ITERS:-50}" "$@"
