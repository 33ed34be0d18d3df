#!/usr/bin/env bash
# The first stage-II experiment: train the in-betweener on stage I's Bandai → CMU Daz output
# (the model of scripts/stage1_experiment.sh), evaluate it on all of cmu_daz with the protocol
# of METHOD §6, run the ablations, and draw one window.
#
#   scripts/stage2_experiment.sh [STAGE1_DIR] [RUNS_DIR]     (defaults runs/stage1-cpu, runs)
#   SKIP_TRAIN=1 scripts/stage2_experiment.sh ...             (evaluate existing models)
#   WITHOUT_K=1 ...                                             (skip the K = 2 vs 8 ablation)
#
# Data from $INBETWEEN_DATA (default ../shared/data). Bandai is CC BY-NC: these weights are for
# benchmarks only and are not shipped.
set -euo pipefail
DATA=${INBETWEEN_DATA:-../shared/data}
S1=${1:-runs/stage1-cpu}
RUNS=${2:-runs}
BIN=${BIN:-target/release/inbetween}
[ -x "$BIN" ] || cargo build --release
train() { # name, stage-1 dir, steps, extra flags... (seed: $SEED, default 1)
  local name=$1 s1=$2 steps=$3; shift 3
  [ -n "${SKIP_TRAIN:-}" ] || "$BIN" train stage2 --stage1 "$s1" --source "$DATA/bandai" \
    --steps "$steps" --seed "${SEED:-1}" --out "$RUNS/$name" "$@"
}
# The models of the main table: the Δ variant (beyond the paper), with mirrored source clips,
# with fewer keys per window, with time warp; and the faithful one.
train s2-delta "$S1" 4000 --preset cpu-delta
train s2-delta-mirror "$S1" 4000 --preset cpu-delta --mirror
train s2-delta-mirror-k516 "$S1" 4000 --preset cpu-delta --mirror --keys 5,16
train s2-delta-mirror-k524 "$S1" 3500 --preset cpu-delta --mirror --keys 5,24
train s2-delta-mirror-warp "$S1" 4000 --preset cpu-delta --mirror --time-warp 0.8,1.25
train s2-delta-mirror-warp-6k "$S1" 6000 --preset cpu-delta --mirror --time-warp 0.8,1.25
train s2-delta-mirror-warp-log "$S1" 6000 --preset cpu-delta --mirror --time-warp 0.8,1.25 --key-count log-uniform
# The same recipe with a second seed, correcting the cubic curves instead of LERP, and
# correcting LERP moved towards cubic by a learned share (blend); two seeds each.
MW=(--preset cpu-delta --mirror --time-warp 0.8,1.25)
SEED=2 train s2-delta-mw-s2 "$S1" 4000 "${MW[@]}"
for seed in 1 2; do
  SEED=$seed train s2-cubic-mw-s$seed "$S1" 4000 "${MW[@]}" --base cubic
  SEED=$seed train s2-blend-mw-s$seed "$S1" 4000 "${MW[@]}" --base blend
done
# The blend with sparser keys in training (it takes short gaps from cubic).
train s2-blend-mw-log "$S1" 4000 "${MW[@]}" --base blend --key-count log-uniform
SEED=1 train s2-blend-mw-k516 "$S1" 4000 "${MW[@]}" --base blend --keys 5,16
# Two models averaged (an ensemble stored as one model, `members/`): the LERP
# base on log-uniform key counts and the blend. Ours: the 6,000-step LERP base above with the
# blend of seed 1; its second seed is a fresh pair (seed 2 of both). The 4,000-step LERP base
# is the partner `train all` makes at its own step count.
train s2-delta-mw-log4k "$S1" 4000 "${MW[@]}" --key-count log-uniform
SEED=2 train s2-delta-mw-log6k-s2 "$S1" 6000 "${MW[@]}" --key-count log-uniform
ensemble() { # name, first model, blend member
  rm -rf "${RUNS:?}/$1"; mkdir -p "$RUNS/$1/members"
  cp "$RUNS/$2"/{model.json,inbetweener.safetensors,log.csv} "$RUNS/$1/"
  cp -r "$RUNS/$3" "$RUNS/$1/members/blend"
}
ensemble s2-ours s2-delta-mirror-warp-log s2-blend-mw-s1
ensemble s2-ours-s2 s2-delta-mw-log6k-s2 s2-blend-mw-s2
# The same recipe on the second stage-I model (ankle landmarks; scripts/stage1_experiment.sh
# runs/stage1-cpu-ankles), when it exists.
S1B=${S1B:-runs/stage1-cpu-ankles}
if [ -d "$S1B" ]; then
  train s2-ankles-mirror-warp "$S1B" 4000 --preset cpu-delta --mirror --time-warp 0.8,1.25
fi
train s2-cpu "$S1" 1500 --preset cpu
# Each model once as it is and once with mirror averaging at inference (NAME+mirror-avg).
"$BIN" eval --clips "$DATA/cmu_daz" --gaps 5,15,30 --windows 64 --seed 1000 --mirror-average \
  --model "delta=$RUNS/s2-delta" --model "delta-mirror=$RUNS/s2-delta-mirror" \
  --model "delta-mirror-k5-16=$RUNS/s2-delta-mirror-k516" --model "delta-mirror-k5-24=$RUNS/s2-delta-mirror-k524" \
  --model "delta-mirror-warp=$RUNS/s2-delta-mirror-warp" \
  --model "delta-mirror-warp-6k=$RUNS/s2-delta-mirror-warp-6k" \
  --model "delta-mirror-warp-log=$RUNS/s2-delta-mirror-warp-log" \
  --model "delta-mirror-warp-s2=$RUNS/s2-delta-mw-s2" \
  --model "cubic-mirror-warp-s1=$RUNS/s2-cubic-mw-s1" --model "cubic-mirror-warp-s2=$RUNS/s2-cubic-mw-s2" \
  --model "blend-mirror-warp-s1=$RUNS/s2-blend-mw-s1" --model "blend-mirror-warp-s2=$RUNS/s2-blend-mw-s2" \
  --model "blend-mirror-warp-log=$RUNS/s2-blend-mw-log" --model "blend-mirror-warp-k5-16=$RUNS/s2-blend-mw-k516" \
  --model "delta-mirror-warp-log4k=$RUNS/s2-delta-mw-log4k" --model "delta-mirror-warp-log-s2=$RUNS/s2-delta-mw-log6k-s2" \
  --model "ours=$RUNS/s2-ours" --model "ours-s2=$RUNS/s2-ours-s2" \
  --model "pcmrl=$RUNS/s2-cpu" --json "$RUNS/eval_stage2.json" | tee "$RUNS/eval_stage2.txt"
# Every pair of a blend (seeds 1, 2) and a LERP-base `--mirror --time-warp` model.
PAIRS=()
for b in s2-blend-mw-s1 s2-blend-mw-s2; do
  for l in s2-delta-mirror-warp s2-delta-mw-s2 s2-delta-mirror-warp-6k s2-delta-mw-log4k s2-delta-mirror-warp-log s2-delta-mw-log6k-s2; do
    PAIRS+=(--model "${b#s2-}+${l#s2-}=$RUNS/$b+$RUNS/$l")
  done
done
"$BIN" eval --clips "$DATA/cmu_daz" --method lerp,pcmrl "${PAIRS[@]}" | tee "$RUNS/eval_stage2_pairs.txt"
# The same models on a second draw of windows, on cmu_daz without each file's first frame (a
# T-pose), and on two validation sets that are not cmu_daz: the other CMU releases' clips
# (subjects 01, 05, 16; 02_01 left out, cmu_daz has it) on the Daz skeleton, once through stage I
# and once copied by joint name (real motion's timing).
mkdir -p "$RUNS/daz-no-tpose" "$RUNS/val-decoder" "$RUNS/val-naive"
for f in "$DATA"/cmu_daz/*.bvh; do
  n=$("$BIN" inspect "$f" | sed -n 's/.*: \([0-9]*\) frames at.*/\1/p'); m=$(( (n - 1) / 4 ))
  [ "$m" -lt 128 ] || "$BIN" interpolate "$f" --resample 30 --window 1,$m --every 1 --method lerp \
    -o "$RUNS/daz-no-tpose/$(basename "$f")"
done
for f in "$DATA"/cmu_mb/{01_01,05_06}.bvh "$DATA"/cmu_asfnames/*.bvh; do
  "$BIN" retarget --model "$S1" "$f" -o "$RUNS/val-decoder/$(basename "$f")"
  "$BIN" retarget --model "$S1" --naive "$f" -o "$RUNS/val-naive/$(basename "$f")"
done
CHECK=(--model "delta-mirror-warp=$RUNS/s2-delta-mirror-warp" --model "blend-mirror-warp-s1=$RUNS/s2-blend-mw-s1"
  --model "delta-mirror-warp-log=$RUNS/s2-delta-mirror-warp-log" --model "ours=$RUNS/s2-ours" --model "ours-s2=$RUNS/s2-ours-s2")
"$BIN" eval --clips "$DATA/cmu_daz" --seed 2000 "${CHECK[@]}" | tee "$RUNS/eval_stage2_seed2000.txt"
for set in daz-no-tpose val-decoder val-naive; do
  "$BIN" eval --clips "$RUNS/$set" --seed 1000 "${CHECK[@]}" | tee "$RUNS/eval_stage2_$set.txt"
done

# Ablations, 600 steps each.
train abl-full "$S1" 600 --preset cpu-delta
train abl-no-foq "$S1" 600 --preset cpu-delta --no-foq
train abl-no-rpa "$S1" 600 --preset cpu-delta --no-rpa
MODELS=(--model "full=$RUNS/abl-full" --model "no-FOQ=$RUNS/abl-no-foq" --model "no-RPA=$RUNS/abl-no-rpa")
# K = 2 vs 8 retrains stage I twice (600 steps each, about 25 more minutes here).
if [ -z "${WITHOUT_K:-}" ]; then
  for k in 2 8; do
    [ -n "${SKIP_TRAIN:-}" ] || "$BIN" train stage1 --source "$DATA/bandai" --target "$DATA/cmu_daz/02_01.bvh" \
      --preset cpu --k-neighbours $k --steps 600 --seed 1 --out "$RUNS/abl-s1-k$k"
    train abl-k$k "$RUNS/abl-s1-k$k" 600 --preset cpu-delta
    MODELS+=(--model "K$k=$RUNS/abl-k$k")
  done
fi
"$BIN" eval --clips "$DATA/cmu_daz" --gaps 5,15,30 --windows 64 --seed 1000 --method lerp,pcmrl \
  "${MODELS[@]}" | tee "$RUNS/eval_ablation.txt"

# One window: keys every 30 frames, LERP, ours, ground truth.
CLIP=${CLIP:-$DATA/cmu_daz/14_07.bvh}
START=${START:-40}
for m in lerp pcmrl; do
  "$BIN" interpolate "$CLIP" --resample 30 --window "$START",128 --every 30 --method $m \
    --model "$RUNS/${BEST:-s2-ours}" -o "$RUNS/window_$m.bvh"
done
"$BIN" interpolate "$CLIP" --resample 30 --window "$START",128 --every 1 --method lerp -o "$RUNS/window_truth.bvh"
EXAMPLES=${EXAMPLES:-target/release/examples}
[ -x "$EXAMPLES/render_sticks" ] || cargo build --release -p inbetween-io --example render_sticks
"$EXAMPLES/render_sticks" docs/stage2_window.png "$RUNS/window_truth.bvh" "$RUNS/window_lerp.bvh" \
  "$RUNS/window_pcmrl.bvh" --frames 9
