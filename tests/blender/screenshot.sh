#!/usr/bin/env bash
# The add-on's panel in a real Blender window under Xvfb, and the fill as its button runs it
# (modal, the UI free while the program runs). Writes screenshots/blender_panel.png.
#   tests/blender/screenshot.sh [INBETWEEN_BINARY] [OUT.png]
# Needs blender, xvfb (Xvfb, xvfb-run) and imagemagick (import, convert).
set -euo pipefail
cd "$(dirname "$0")/../.."
BIN=${1:-$PWD/target/release/inbetween}
OUT=${2:-screenshots/blender_panel.png}
RAW=$(mktemp --suffix .png)
export INBETWEEN_BIN=$BIN INBETWEEN_ADDON_DIR=$PWD/blender INBETWEEN_SHOT=$RAW PYTHONDONTWRITEBYTECODE=1
xvfb-run -a -s "-screen 0 1280x800x24" \
  blender --factory-startup -p 0 0 1280 800 --python tests/blender/ui_panel.py
# 256 colours, undithered, keep the picture small (80 KB): the UI has few.
convert "$RAW" +dither -colors 256 "PNG8:$OUT"
[ -n "${KEEP_RAW:-}" ] && cp "$RAW" "$KEEP_RAW"
rm -f "$RAW"
echo "wrote $OUT ($(stat -c %s "$OUT") bytes)"
