#!/usr/bin/env bash
# One synth-scene set for the confidence model: random sheets (bends up to 160 degrees, far
# and near, a distractor), ingested, batch-reconstructed and evaluated against the truth.
#   bench/confidence_set.sh WORK BIN SEED PHOTOS
# leaves WORK/{scene.json,objects,images,gt,objects.db,out,evaluation.json} and prints
# evaluate's table. The seed decides everything drawn; make calibrate-confidence fits on
# some seeds, make eval-confidence measures on others. MAX_BEND_DEG (160), LOW_TEXTURE (the
# share of low-texture objects, 0) and NON_DEVELOPABLE (how many of the 7 database objects
# are cushions, 0) change the draw (bench/hard_set.sh).
set -euo pipefail
[ $# -eq 4 ] || { echo "usage: $0 WORK BIN SEED PHOTOS" >&2; exit 2; }
WORK=$1
BIN=$(cd "$2" && pwd)
SEED=$3
PHOTOS=$4
here=$(cd "$(dirname "$0")/.." && pwd)
. "$here/bench/synth_batch.sh"
tex=$here/sample_data/textures
rm -rf "$WORK"
mkdir -p "$WORK"
WORK=$(cd "$WORK" && pwd)
start=$(date +%s)
"$BIN/synth-scene" --random-spec "$WORK/scene.json" --seed "$SEED" --photos "$PHOTOS" \
  --texture "$tex/starry_night.jpg" "$tex/fruits.jpg" "$tex/building.jpg" "$tex/messi5.jpg" \
  "$tex/baboon.jpg" "$tex/aero1.jpg" "$tex/stuff.jpg" "$tex/board.jpg" --distractors 1 \
  --background "$tex/home.jpg" --max-bend-deg "${MAX_BEND_DEG:-160}" --min-span 0.12 \
  --max-span 0.55 --low-texture "${LOW_TEXTURE:-0}" --non-developable "${NON_DEVELOPABLE:-0}" \
  --objects "$WORK/objects" --images "$WORK/images" --gt "$WORK/gt" >/dev/null
synth_batch confidence_set "$WORK" "$BIN"
echo "confidence_set: seed $SEED, $PHOTOS photos in $(($(date +%s) - start)) s: $WORK" >&2
