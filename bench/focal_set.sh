#!/usr/bin/env bash
# Focal length self-calibration on synth-scene photos without calibration: random bent sheets
# (bends to 90 degrees), each photo taken with its own focal length, drawn log-uniformly in
# [0.6, 2] x the image width (the sheets' depth scaled with it, so they keep their size in the
# photo), reconstructed with no camera file (the default camera), and each photo's estimate
# (result.json camera K) compared with the truth.
#   bench/focal_set.sh WORK BIN [SEED] [PHOTOS]
# With MAX_MEDIAN_ERROR=P it fails (exit 1) when the median |error| exceeds P%, with
# MIN_SHARE_WITHIN_3=S when fewer than that share of the photos are within 3% (the CTest case
# FocalSelfCalibration.SyntheticPhotos). NON_DEVELOPABLE=N makes the last N of the 6 database
# objects relief cushions (synth-scene --non-developable), 0 by default.
set -euo pipefail
[ $# -ge 2 ] || { echo "usage: $0 WORK BIN [SEED] [PHOTOS]" >&2; exit 2; }
WORK=$1
BIN=$(cd "$2" && pwd)
SEED=${3:-8001}
PHOTOS=${4:-30}
here=$(cd "$(dirname "$0")/.." && pwd)
. "$here/bench/synth_batch.sh"
tex=$here/sample_data/textures
rm -rf "$WORK"
mkdir -p "$WORK"
WORK=$(cd "$WORK" && pwd)
# The spec with one focal length per photo, then the scene rendered from it.
"$BIN/synth-scene" -q --random-spec "$WORK/drawn.json" --seed "$SEED" --photos "$PHOTOS" \
  --texture "$tex/starry_night.jpg" "$tex/fruits.jpg" "$tex/building.jpg" "$tex/messi5.jpg" \
  "$tex/baboon.jpg" "$tex/aero1.jpg" --background "$tex/home.jpg" --max-bend-deg 90 \
  --min-span 0.3 --max-span 0.55 --non-developable "${NON_DEVELOPABLE:-0}" \
  --objects "$WORK/drawn-objects"
python3 - "$WORK/drawn.json" "$WORK/scene.json" "$SEED" <<'EOF'
import json, math, random, sys
spec = json.load(open(sys.argv[1]))
rng = random.Random(int(sys.argv[3]))
for photo in spec["photos"]:
    fx = photo["width"] * math.exp(rng.uniform(math.log(0.6), math.log(2.0)))
    ratio = fx / photo["fx"]
    photo["fx"] = round(fx, 1)
    for instance in photo["instances"]:
        instance["depth_mm"] = round(instance["depth_mm"] * ratio)
json.dump(spec, open(sys.argv[2], "w"), indent=1)
EOF
"$BIN/synth-scene" -q "$WORK/scene.json" --objects "$WORK/objects" --images "$WORK/images" \
  --gt "$WORK/gt"
rm -f "$WORK"/images/*camera.yml  # no calibration: every photo gets the default camera
synth_batch focal_set "$WORK" "$BIN" | sed -n '/^detection/p'
python3 - "$WORK" <<'EOF'
import json, os, sys
work = sys.argv[1]
rows = []
for stem in sorted(os.listdir(os.path.join(work, "gt"))):
    truth = json.load(open(os.path.join(work, "gt", stem, "ground_truth.json")))["camera"]["K"][0][0]
    result = os.path.join(work, "out", stem, "result.json")
    if not os.path.exists(result):
        continue
    r = json.load(open(result))
    if not r["objects"]:
        continue
    fx = r["camera"]["K"][0][0]
    rows.append((stem, truth, fx, 100 * (fx / truth - 1), r["camera"].get("source", "")))
print(f"{'photo':8s} {'true fx':>8s} {'found fx':>9s} {'error %':>8s}  camera source")
for stem, truth, fx, err, source in rows:
    print(f"{stem:8s} {truth:8.1f} {fx:9.1f} {err:8.2f}  {source}")
errors = sorted(abs(r[3]) for r in rows)
if errors:
    within = sum(e <= 3 for e in errors)
    print(f"focal length: {len(errors)} photos with objects, median |error| "
          f"{errors[len(errors) // 2]:.2f}%, {within} of {len(errors)} within 3%, "
          f"worst {errors[-1]:.2f}%")
limit = os.environ.get("MAX_MEDIAN_ERROR")
if limit and (not errors or errors[len(errors) // 2] > float(limit)):
    sys.exit(f"focal_set: FAILED: median |error| over {limit}% (or no photo with objects)")
share = os.environ.get("MIN_SHARE_WITHIN_3")
if share and (not errors or within < float(share) * len(errors)):
    sys.exit(f"focal_set: FAILED: fewer than {share} of the photos within 3%")
EOF
