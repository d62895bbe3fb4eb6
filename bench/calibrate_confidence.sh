#!/usr/bin/env bash
# make calibrate-confidence: fits lib/reconstruction/confidence_model.json on synth-scene
# sets (bench/confidence_set.sh) of the calibration seeds, and keeps their samples in
# bench/calibration/confidence_samples.csv. Rebuild afterwards: the model is embedded.
#   bench/calibrate_confidence.sh WORK BIN
# CALIBRATION_SEEDS (default "7001 7002 7003") and CALIBRATION_PHOTOS (default 80 per seed),
# and HARD_CALIBRATION_SEEDS (default "7101 7102", the development seeds of bench/hard_set.sh:
# 100 photos each, drawn as it draws them), whose failures the others have too few of (7 of
# 290 objects over 2% at 82279ff). The held-out seeds of make eval-confidence and the
# measurement seeds of make eval-hard must not be among them.
set -euo pipefail
[ $# -eq 2 ] || { echo "usage: $0 WORK BIN" >&2; exit 2; }
WORK=$1
BIN=$2
here=$(cd "$(dirname "$0")/.." && pwd)
seeds=${CALIBRATION_SEEDS:-7001 7002 7003}
photos=${CALIBRATION_PHOTOS:-80}
runs=()
for seed in $seeds; do
  "$here/bench/confidence_set.sh" "$WORK/seed-$seed" "$BIN" "$seed" "$photos" >/dev/null
  runs+=("$WORK/seed-$seed")
done
hard_seeds=${HARD_CALIBRATION_SEEDS:-7101 7102}
for seed in $hard_seeds; do
  MAX_BEND_DEG=180 LOW_TEXTURE=0.34 "$here/bench/confidence_set.sh" "$WORK/hard-seed-$seed" \
    "$BIN" "$seed" 100 >/dev/null
  runs+=("$WORK/hard-seed-$seed")
done
mkdir -p "$here/bench/calibration"
python3 "$here/bench/fit_confidence.py" --model "$here/lib/reconstruction/confidence_model.json" \
  --samples "$here/bench/calibration/confidence_samples.csv" \
  --previous "$here/lib/reconstruction/confidence_model.json" \
  --note "bench/confidence_set.sh, seeds $seeds, $photos photos each; bench/hard_set.sh's draw, seeds $hard_seeds, 100 photos each" "${runs[@]}"
echo "calibrate-confidence: rebuild (make build) to embed the new model"
