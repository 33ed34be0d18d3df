#!/usr/bin/env bash
# Trains the bundled PC-MRL model for the editor's default character with the default recipe
# (`inbetween train all` with no recipe options: the one Adapt runs) on shippable data only: CMU
# (the three BVH releases and CMU's own ASF/AMC) and Animated Drawings (MIT). Bandai and PFNN are
# CC BY-NC and stay out of anything shipped. Copies the result into
# assets/models/<fingerprint>/{stage1,stage2}: the default recipe's one stage-II model.
#
#   scripts/bundle_default_model.sh [RUNS_DIR]          (default runs)
#   SKIP_TRAIN=1 scripts/bundle_default_model.sh         (copy an existing run only)
#
# To retrain stage II only (the recipe's stage I unchanged), copy the bundled stage I first:
# `mkdir -p runs/default && cp -r assets/models/<fingerprint>/stage1 runs/default/`; `train all
# --resume` skips a finished stage I.
#
# FLOOR=FROM:TO|off, DOUBT=FROM:TO|off and HELD_OUT=every-key|every-other-key write the stage-II
# model's own floor at cubic by familiarity, floor by doubt and the keys its doubt holds out into
# its model.json (chosen on the model's own check on motion it never saw; docs/EXPERIMENTS.md,
# "The bundled model"); without them it keeps the ones training wrote, the recipe's.
set -euo pipefail
DATA=${INBETWEEN_DATA:-../shared/data}
RUNS=${1:-runs}
BIN=${BIN:-target/release/inbetween}
[ -x "$BIN" ] || cargo build --release
SOURCES=("$DATA/cmu_mb" "$DATA/cmu_asfnames" "$DATA/cmu_daz" "$DATA/cmu_asfamc" "$DATA/fair_animated_drawings")
RUN=$RUNS/default
if [ -z "${SKIP_TRAIN:-}" ]; then
  "$BIN" train all --source "${SOURCES[@]}" --target default --seed 7 --out "$RUN" --resume
fi
FP=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['target_fingerprint'])" "$RUN/stage2/model.json")
OUT=assets/models/$FP
rm -rf "$OUT"; mkdir -p "$OUT/stage1" "$OUT/stage2"
cp "$RUN/stage1/decoder.safetensors" "$RUN/stage1/log.csv" "$OUT/stage1/"
# Run folder → bundled folder; the metadata with paths relative to the project (no
# machine-specific folders).
for pair in stage1:stage1 stage2:stage2; do
  src=$RUN/${pair%%:*} dst=$OUT/${pair#*:}
  [ "$dst" = "$OUT/stage1" ] || cp "$src/inbetweener.safetensors" "$src/familiar.bin" "$src/log.csv" "$dst/"
  python3 - "$src/model.json" "$dst/model.json" "$DATA" <<'PY'
import json, sys, os
meta = json.load(open(sys.argv[1]))
data = os.path.abspath(sys.argv[3])
# A path the run was given (it exists from here) becomes relative to the data folder; one that is
# relative to it already (a stage I copied from the bundle and resumed) stays as it is.
meta["sources"] = [os.path.relpath(os.path.abspath(p), data) if os.path.exists(p) else p for p in meta["sources"]]
if "stage1" in meta:
    meta["stage1"] = "stage1"
    if os.environ.get("FLOOR"):
        meta["floor_at_cubic"] = os.environ["FLOOR"]
    if os.environ.get("DOUBT"):
        if os.environ["DOUBT"] == "off":
            meta.pop("doubt_floor", None)
        else:
            meta["doubt_floor"] = os.environ["DOUBT"]
    if os.environ.get("HELD_OUT"):
        meta["held_out"] = os.environ["HELD_OUT"]
json.dump(meta, open(sys.argv[2], "w"), indent=2)
PY
done
du -sh "$OUT"
