#!/usr/bin/env bash
# The README's test command: installs what is missing, builds, runs every test.
# Tests start real processes on loopback-only DDS domains of their own, so
# several runs may share a machine. Output ends with ctest's summary line.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
scripts/build.sh
cd "${BUILD_DIR:-build}"
ctest --output-on-failure -j "${LAMEM_TEST_JOBS:-2}" "$@"
