#!/usr/bin/env bash
# The compose deployment, end to end, on this host. Slow (minutes; the first
# run also debootstraps a Debian base image), so it is not in scripts/test.sh.
#
#  1. installs podman, podman-compose, runc, debootstrap if missing
#     (scripts/deps.sh with LAMEM_EXTRA_PKGS; the default deps stay lean);
#  2. builds lamem (scripts/build.sh), unless LAMEM_BIN_DIR names built binaries;
#  3. builds the base image localhost/lamem-base:bookworm with debootstrap
#     --variant=minbase unless it exists (the image is the cache; the rootfs
#     tarball is also kept in $LAMEM_DEPLOY_CACHE to re-import quickly);
#  4. builds localhost/lamem:latest from deploy/Containerfile: Debian runtime
#     packages when the build container reaches the mirror, else the
#     ldd-resolved libraries of the binaries;
#  5. podman-compose up; waits for the sim container (LAMEM_EPISODES x
#     LAMEM_STEPS, default 2 x 20) and checks its exit code and summary;
#  6. stops the services (checks each exited 0 on SIGTERM), saves every log and
#     results.json under var/deploy/last/, and tears everything down, volumes
#     included (LAMEM_KEEP=1 leaves it running).
# Exit 0 only when all of that held. Needs root (podman rootful + runc).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
START=$SECONDS
say() { printf 'compose-up: %s\n' "$*"; }

export CONTAINERS_CONF=${CONTAINERS_CONF:-$ROOT/deploy/containers.conf}
LAMEM_EXTRA_PKGS="podman podman-compose runc debootstrap containernetworking-plugins iptables ${LAMEM_EXTRA_PKGS:-}" \
  scripts/deps.sh

BIN=${LAMEM_BIN_DIR:-}
if [ -z "$BIN" ]; then
  scripts/build.sh
  BIN=${BUILD_DIR:-build}/bin
fi
for exe in lamem-encoder lamem-memory lamem-reasoner lamem-action-expert lamem-sim liblamem_spm.so; do
  [ -e "$BIN/$exe" ] || { say "$BIN/$exe missing: build lamem first"; exit 2; }
done

BASE=localhost/lamem-base:bookworm
IMAGE=localhost/lamem:latest
CACHE=${LAMEM_DEPLOY_CACHE:-/var/cache/lamem-deploy}
MIRROR=${LAMEM_DEBIAN_MIRROR:-http://deb.debian.org/debian}
if ! podman image exists "$BASE"; then
  mkdir -p "$CACHE"
  if [ ! -s "$CACHE/bookworm-minbase.tar" ]; then
    say "debootstrap --variant=minbase bookworm (about 2-4 minutes)"
    rm -rf "$CACHE/rootfs"
    debootstrap --variant=minbase bookworm "$CACHE/rootfs" "$MIRROR" >"$CACHE/debootstrap.log" 2>&1 ||
      { say "debootstrap failed, see $CACHE/debootstrap.log"; exit 1; }
    tar -C "$CACHE/rootfs" -cf "$CACHE/bookworm-minbase.tar" .
    rm -rf "$CACHE/rootfs"
  fi
  podman import -q "$CACHE/bookworm-minbase.tar" "$BASE" >/dev/null
  say "base image $BASE imported"
fi

# Build context: binaries, checkpoint, and (offline only) bundled libraries.
CTX=$ROOT/var/deploy/context
rm -rf "$CTX" && mkdir -p "$CTX/bin" "$CTX/lib" "$CTX/checkpoints"
cp "$BIN"/lamem-* "$BIN"/liblamem_spm.so "$CTX/bin/"
cp -r checkpoints/tiny-tabletop "$CTX/checkpoints/"
if timeout 90 podman run --rm "$BASE" apt-get update -qq >/dev/null 2>&1; then
  say "the build container reaches the Debian mirror: runtime libraries come from packages"
else
  say "no Debian mirror from the container: bundling the binaries' ldd-resolved libraries"
  for f in "$CTX"/bin/*; do ldd "$f" 2>/dev/null | awk '/=> \//{print $3}'; done | sort -u | while read -r lib; do
    case "$(basename "$lib")" in libc.so.*|libm.so.*|libpthread.so.*|libdl.so.*|librt.so.*|ld-linux*) continue ;; esac
    cp -L "$lib" "$CTX/lib/"
  done
  touch "$CTX/lib/OFFLINE"
fi
say "building $IMAGE"
mkdir -p "$ROOT/var/deploy"
podman build -t "$IMAGE" -f deploy/Containerfile "$CTX" >"$ROOT/var/deploy/build.log" 2>&1 ||
  { tail -20 "$ROOT/var/deploy/build.log"; say "image build failed (var/deploy/build.log)"; exit 1; }
say "images ready after $((SECONDS - START)) s"

COMPOSE=(podman-compose -p lamem -f deploy/compose.yaml)
OUTDIR=$ROOT/var/deploy/last
rm -rf "$OUTDIR" && mkdir -p "$OUTDIR"
teardown() {
  if [ "${LAMEM_KEEP:-0}" = 1 ]; then say "LAMEM_KEEP=1: leaving the deployment up"; return; fi
  "${COMPOSE[@]}" down -v >"$OUTDIR/down.log" 2>&1 || true
  # podman-compose 1.0.3's down leaves the project network behind.
  podman network rm -f lamem_default >>"$OUTDIR/down.log" 2>&1 || true
}
trap teardown EXIT

UP=$SECONDS
say "podman-compose up"
"${COMPOSE[@]}" up -d >"$OUTDIR/up.log" 2>&1 || { say "podman-compose up failed:"; tail -20 "$OUTDIR/up.log"; exit 1; }
container_of() {
  podman ps -a --filter label=io.podman.compose.project=lamem --filter "label=com.docker.compose.service=$1" \
    --format '{{.Names}}' | head -1
}
SIM=$(container_of sim)
[ -n "$SIM" ] || { say "no sim container"; exit 1; }
say "waiting for $SIM to finish (LAMEM_EPISODES=${LAMEM_EPISODES:-2} x LAMEM_STEPS=${LAMEM_STEPS:-20})"
status=$(timeout "${LAMEM_DEPLOY_TIMEOUT:-600}" podman wait "$SIM" || echo timeout)
say "sim finished $((SECONDS - UP)) s after up"
podman logs "$SIM" >"$OUTDIR/sim.log" 2>&1 || true
podman cp "$SIM:/var/lib/lamem/results/results.json" "$OUTDIR/results.json" 2>/dev/null || true
grep -E '^(episode|model|results)' "$OUTDIR/sim.log" || true

# Stop the services: each must exit 0 on SIGTERM (not be killed after the grace period).
"${COMPOSE[@]}" stop >"$OUTDIR/stop.log" 2>&1 || true
clean=1
for svc in encoder memory reasoner action-expert; do
  c=$(container_of "$svc")
  podman logs "$c" >"$OUTDIR/$svc.log" 2>&1 || true
  code=$(podman inspect --format '{{.State.ExitCode}}' "$c" 2>/dev/null || echo '?')
  restarts=$(podman inspect --format '{{.RestartCount}}' "$c" 2>/dev/null || echo '?')
  say "$svc: exit code $code on stop, restarts $restarts"
  [ "$code" = 0 ] || clean=0
done

ok=1
[ "$status" = 0 ] || { say "sim exit status: $status (expected 0)"; ok=0; }
grep -q '^episode 1 ' "$OUTDIR/sim.log" || { say "the sim finished no episode"; ok=0; }
grep -qE ' 0 of [0-9]+ episodes incomplete' "$OUTDIR/sim.log" || { say "incomplete episodes"; ok=0; }
[ -s "$OUTDIR/results.json" ] || { say "no results.json"; ok=0; }
[ $clean = 1 ] || { say "a service did not exit cleanly on SIGTERM"; ok=0; }
say "logs and results.json: $OUTDIR"
say "NOTE: the image's checkpoint is tiny-tabletop: a memory policy (control tasks about 86 %, cue 78 % and hidden 54 %, the other memory tasks near 0: docs/RESULTS.md)"
if [ $ok = 1 ]; then
  say "PASSED in $((SECONDS - START)) s"
  exit 0
fi
say "FAILED in $((SECONDS - START)) s"
exit 1
