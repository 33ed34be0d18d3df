#!/usr/bin/env bash
# Trains the bundled PC-MRL model for the editor's default character from CMU clips only (the
# Bandai data is CC BY-NC and stays out of anything shipped) and copies it into
# assets/models/<fingerprint>/{stage1,stage2}. The commands are the ones the committed model was
# made with (about 50 minutes on the 2-core development machine).
#
#   scripts/bundle_default_model.sh [RUNS_DIR]          (default runs)
#   SKIP_TRAIN=1 scripts/bundle_default_model.sh         (copy existing runs only)
set -euo pipefail
DATA=${INBETWEEN_DATA:-../shared/data}
RUNS=${1:-runs}
BIN=${BIN:-target/release/inbetween}
[ -x "$BIN" ] || cargo build --release
CMU=("$DATA/cmu_mb" "$DATA/cmu_asfnames" "$DATA/cmu_daz")
if [ -z "${SKIP_TRAIN:-}" ]; then
  "$BIN" train stage1 --source "${CMU[@]}" --target default --preset cpu --steps 2500 --seed 7 --out "$RUNS/default-s1"
  # Stage II as `train all` makes it: two models averaged at inference, the correction of LERP
  # with log-uniform key counts and the blend base with uniform ones (README, "Stage II").
  S2=(--stage1 "$RUNS/default-s1" --source "${CMU[@]}" --preset cpu-delta --mirror --time-warp 0.8,1.25 --steps 2000 --seed 3)
  "$BIN" train stage2 "${S2[@]}" --key-count log-uniform --out "$RUNS/default-s2"
  "$BIN" train stage2 "${S2[@]}" --base blend --out "$RUNS/default-s2-blend"
fi
FP=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['target_fingerprint'])" "$RUNS/default-s2/model.json")
OUT=assets/models/$FP
rm -rf "$OUT"; mkdir -p "$OUT/stage1" "$OUT/stage2/members/blend"
cp "$RUNS/default-s1/decoder.safetensors" "$RUNS/default-s1/log.csv" "$OUT/stage1/"
# Run folder → bundled folder; the metadata with paths relative to the project (no
# machine-specific folders).
for pair in default-s1:stage1 default-s2:stage2 default-s2-blend:stage2/members/blend; do
  src=$RUNS/${pair%%:*} dst=$OUT/${pair#*:}
  [ "$dst" = "$OUT/stage1" ] || cp "$src/inbetweener.safetensors" "$src/log.csv" "$dst/"
  python3 - "$src/model.json" "$dst/model.json" "$DATA" <<'PY'
import json, sys, os
meta = json.load(open(sys.argv[1]))
data = os.path.abspath(sys.argv[3])
meta["sources"] = [os.path.join("../shared/data", os.path.relpath(os.path.abspath(p), data)) for p in meta["sources"]]
if "stage1" in meta:
    meta["stage1"] = "stage1"
json.dump(meta, open(sys.argv[2], "w"), indent=2)
PY
done
du -sh "$OUT"
