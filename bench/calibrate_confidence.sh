#!/usr/bin/env bash
# make calibrate-confidence: fits lib/reconstruction/confidence_model.json on synth-scene
# sets (bench/confidence_set.sh) of the calibration seeds, and keeps their samples in
# bench/calibration/confidence_samples.csv. Rebuild afterwards: the model is embedded.
#   bench/calibrate_confidence.sh WORK BIN
# CALIBRATION_SEEDS (default "7001 7002 7003") and CALIBRATION_PHOTOS (default 80 per seed).
# The held-out seeds of make eval-confidence must not be among them.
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
mkdir -p "$here/bench/calibration"
python3 "$here/bench/fit_confidence.py" --model "$here/lib/reconstruction/confidence_model.json" \
  --samples "$here/bench/calibration/confidence_samples.csv" \
  --previous "$here/lib/reconstruction/confidence_model.json" \
  --note "bench/confidence_set.sh, seeds $seeds, $photos photos each" "${runs[@]}"
echo "calibrate-confidence: rebuild (make build) to embed the new model"
