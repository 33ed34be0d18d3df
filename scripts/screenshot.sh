#!/usr/bin/env bash
# A real window of the editor under Xvfb, captured with ImageMagick:
#   scripts/screenshot.sh OUT.png [FILE] [SECONDS]
# FILE is opened as with `inbetween edit FILE` (the bundled character when absent). Needs Xvfb,
# ImageMagick and a Vulkan driver (Mesa's lavapipe works headless).
set -euo pipefail
OUT=$1; FILE=${2:-}; WAIT=${3:-8}
BIN=${BIN:-target/release/inbetween}
DISPLAY_NUM=${DISPLAY_NUM:-:97}
Xvfb "$DISPLAY_NUM" -screen 0 1440x900x24 >/dev/null 2>&1 &
XVFB=$!
trap 'kill $APP $XVFB 2>/dev/null || true' EXIT
sleep 1
export DISPLAY=$DISPLAY_NUM WGPU_BACKEND=${WGPU_BACKEND:-vulkan}
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$(mktemp -d)}
if [ -n "$FILE" ]; then "$BIN" edit "$FILE" & else "$BIN" & fi
APP=$!
sleep "$WAIT"
# Optional clicks, e.g. CLICKS="1300,200 640,400" (x,y in screen pixels).
for c in ${CLICKS:-}; do xdotool mousemove "${c%,*}" "${c#*,}" click 1; sleep 1; done
import -window root "$OUT"
echo "wrote $OUT"
