#!/usr/bin/env bash
# The first stage-I experiment: train the `cpu` preset on Bandai (source) for the CMU
# Daz-friendly skeleton (target, rest pose only), then measure and draw it.
#
#   scripts/stage1_experiment.sh [RUN_DIR] [STEPS]      (RUN_DIR default runs/stage1-cpu)
#   SKIP_TRAIN=1 scripts/stage1_experiment.sh RUN_DIR   (evaluate an existing model)
#
# Data from $INBETWEEN_DATA (default ../shared/data). Bandai is CC BY-NC: weights trained on it
# are for benchmarks only and are not shipped in the repository.
set -euo pipefail
DATA=${INBETWEEN_DATA:-../shared/data}
RUN=${1:-runs/stage1-cpu}
STEPS=${2:-2500}
BIN=${BIN:-target/release/inbetween}
[ -x "$BIN" ] || cargo build --release
mkdir -p docs
if [ -z "${SKIP_TRAIN:-}" ]; then
  "$BIN" train stage1 --source "$DATA/bandai" --target "$DATA/cmu_daz/02_01.bvh" \
    --preset cpu --end-effector-weight 0.3 --steps "$STEPS" --seed 1 --out "$RUN"
fi
# CMU 02_01 from the MotionBuilder skeleton onto the Daz skeleton, against the real Daz clip
# (its first frame is cgspeed's T-pose: left out).
"$BIN" retarget --model "$RUN" "$DATA/cmu_mb/02_01.bvh" -o "$RUN/02_01_mb_to_daz.bvh" \
  --compare "$DATA/cmu_daz/02_01.bvh" --compare-skip 1 | tee "$RUN/compare_02_01.txt"
# The same, refined against the clip's own cloud (beyond the paper), with and without height matching.
for extra in "" "--match-height"; do
  "$BIN" retarget --model "$RUN" "$DATA/cmu_mb/02_01.bvh" -o "$RUN/02_01_mb_to_daz_refined.bvh" \
    --refine 400 --refine-lr 0.01 $extra --compare "$DATA/cmu_daz/02_01.bvh" --compare-skip 1 2>&1 \
    | tee "$RUN/compare_02_01_refined${extra:+_height}.txt"
done
for clip in dataset-1_walk_normal_001 dataset-1_dash_normal_001 dataset-1_kick_normal_001; do
  "$BIN" retarget --model "$RUN" "$DATA/bandai/dataset1/$clip.bvh" -o "$RUN/${clip}_to_daz.bvh"
done
python3 scripts/plot_stage1_log.py "$RUN/log.csv" docs/stage1_loss.png
EXAMPLES=${EXAMPLES:-target/release/examples}
[ -x "$EXAMPLES/render_sticks" ] || cargo build --release -p inbetween-io --example render_sticks
"$EXAMPLES/render_sticks" docs/stage1_cmu_02_01.png "$DATA/cmu_daz/02_01.bvh" \
  "$RUN/02_01_mb_to_daz.bvh" "$DATA/cmu_mb/02_01.bvh" --frames 6
"$EXAMPLES/render_sticks" docs/stage1_bandai.png \
  "$DATA/bandai/dataset1/dataset-1_dash_normal_001.bvh" "$RUN/dataset-1_dash_normal_001_to_daz.bvh" \
  "$DATA/bandai/dataset1/dataset-1_kick_normal_001.bvh" "$RUN/dataset-1_kick_normal_001_to_daz.bvh" --frames 6
