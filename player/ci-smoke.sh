#!/usr/bin/env bash
# Windowed smoke test of surfpack-player under Xvfb: a window opens and frames are presented.
# Installs Xvfb when it is missing (Debian/Ubuntu). Run from anywhere: player/ci-smoke.sh
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v xvfb-run >/dev/null; then
    sudo=""
    [ "$(id -u)" -ne 0 ] && sudo="sudo"
    $sudo apt-get update -qq
    $sudo apt-get install -y -qq xvfb xauth libx11-6 libxcursor1 >/dev/null
fi

frames=60
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# The same build as `cargo test --workspace` (features unified across the workspace and its
# tests), so after .ci/run's test step this builds nothing; `cargo build -p surfpack-player`
# would resolve the player's features alone and rebuild the builder (the step took 188 s in CI, 42 s without the rebuild).
cargo test -q --workspace --no-run
player="${CARGO_TARGET_DIR:-target}/debug/surfpack-player"
# The README's demo command: no pack given, so the demo pack is built on first run (here in
# a temporary folder) and played in a window.
out=$(SURFPACK_DEMO_PACK="$tmp/demo.pack" timeout 300 xvfb-run -a -s "-screen 0 1024x768x24" \
    "$player" --size 640x360 --smoke-frames "$frames" 2>&1) || {
    echo "$out"
    echo "ci-smoke: the player failed under Xvfb" >&2
    exit 1
}
echo "$out"
if ! grep -q "^window opened, presented $frames frames$" <<<"$out"; then
    echo "ci-smoke: expected a window with $frames presented frames" >&2
    exit 1
fi
echo "ci-smoke: ok"
