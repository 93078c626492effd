#!/usr/bin/env bash
# Installs lamem's build and run dependencies (Debian 12 packages only).
# Idempotent: packages already present are not touched; apt-get runs only
# when something is missing. Needs root (or sudo) when it has to install.
set -euo pipefail

PKGS=(
  build-essential cmake ninja-build ccache pkg-config git openssl
  libfastrtps-dev libfastcdr-dev fastddsgen
  cyclonedds-dev cyclonedds-tools
  libeigen3-dev libopencv-dev libprotobuf-dev protobuf-compiler
  libspdlog-dev libgtest-dev nlohmann-json3-dev libcli11-dev libsqlite3-dev
  libdnnl-dev ocl-icd-opencl-dev libsentencepiece-dev sentencepiece  # dnnl-config.cmake needs OpenCL (a Recommends only)
  # training/ and the fixture checks: the PyTorch reference (Debian's torch only)
  python3 python3-torch python3-numpy python3-matplotlib python3-sentencepiece libopenblas0-openmp
)
# Extra packages a module needs can be added with LAMEM_EXTRA_PKGS="a b".
if [ -n "${LAMEM_EXTRA_PKGS:-}" ]; then read -r -a EXTRA <<<"$LAMEM_EXTRA_PKGS"; PKGS+=("${EXTRA[@]}"); fi

missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
echo "lamem: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
