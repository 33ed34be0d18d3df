#!/usr/bin/env bash
# A real window of the editor under Xvfb, captured with ImageMagick:
#   [CLICKS=…] [ACTIONS=…] scripts/screenshot.sh OUT.png [FILE] [SECONDS]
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
# An autosave of an earlier run would open the recovery question over the window.
export INBETWEEN_RECOVERY=${INBETWEEN_RECOVERY:-$(mktemp -d)/recovery.inbetween.json}
# …and a list of recent files of its own, so that runs neither read nor overwrite the user's.
export INBETWEEN_RECENT=${INBETWEEN_RECENT:-$(mktemp -d)/recent.json}
if [ -n "$FILE" ]; then "$BIN" edit "$FILE" & else "$BIN" & fi
APP=$!
sleep "$WAIT"
# Optional clicks, e.g. CLICKS="1300,200 640,400" (x,y in screen pixels).
for c in ${CLICKS:-}; do xdotool mousemove "${c%,*}" "${c#*,}" click 1; sleep 1; done
# Optional xdotool commands, separated by ';', run in order after focusing the window (keys reach
# it only then), one second apart; e.g.
#   ACTIONS="key ctrl+a; type 30; key Return; mousemove 100 800 mousedown 1 mousemove 300 800 mouseup 1"
if [ -n "${ACTIONS:-}" ]; then
  WIN=$(xdotool search --pid "$APP" | head -n 1)
  xdotool windowfocus "$WIN" || true
  IFS=';' read -ra STEPS <<< "$ACTIONS"
  for step in "${STEPS[@]}"; do
    # shellcheck disable=SC2086 # each step is an xdotool command line
    xdotool $step
    sleep "${STEP_SECONDS:-1}"
  done
fi
import -window root "$OUT"
echo "wrote $OUT"
