#!/usr/bin/env bash
# The hard cases on a random synth-scene set (issue 17's "must show"): the confidence sets'
# draw (far and near sheets, 12-55% of the width, up to three a photo overlapping at random, a
# distractor) with bends up to 180 degrees, their far side turning away or behind the near
# side, and a third of the objects low-texture (contrast 0.15-0.35). Ingested,
# batch-reconstructed, evaluated, and the accepted objects' errors broken down by what makes
# them hard (bench/hard_set_summary.py, also WORK/hard_set.json).
#   bench/hard_set.sh WORK BIN SEED PHOTOS
# NON_DEVELOPABLE=N makes N of the 7 database objects cushions (non-developable heightfields,
# squashed or puffed in each photo; ingest takes ~30 s more each), 0 by default.
# Development used seeds 7101, 7102 and the calibration seeds 7001-7003; measure on others.
set -euo pipefail
[ $# -eq 4 ] || { echo "usage: $0 WORK BIN SEED PHOTOS" >&2; exit 2; }
here=$(cd "$(dirname "$0")" && pwd)
MAX_BEND_DEG=180 LOW_TEXTURE=0.34 "$here/confidence_set.sh" "$@" | sed -n '/^detection/p'
python3 "$here/hard_set_summary.py" "$1"
