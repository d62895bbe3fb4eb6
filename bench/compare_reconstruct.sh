#!/usr/bin/env bash
# Two settings of reconstruct on the same batch: every photo folder of WORK/out reconstructed
# again with flags A and with flags B (recognize and detect-warp kept as they ran), both
# evaluated against WORK/gt, then the share of accepted objects under 2% of the diagonal, the
# median and mean error, the mean cost per object (analytic + pose + refinement + photometric,
# from result.json) and the objects whose error moved most.
#   bench/compare_reconstruct.sh WORK BIN "FLAGS A" "FLAGS B"
# WORK as bench/hard_set.sh, confidence_set.sh or focal_set.sh leave it (out/, gt/, objects.db);
# the copies go to WORK/compare/{a,b}. Example (README, photometric stage):
#   bench/compare_reconstruct.sh WORK build/bin "--photometric --photometric-alone" "--photometric"
set -euo pipefail
[ $# -eq 4 ] || { echo "usage: $0 WORK BIN \"FLAGS A\" \"FLAGS B\"" >&2; exit 2; }
WORK=$(cd "$1" && pwd)
BIN=$(cd "$2" && pwd)
for side in a b; do
  dir=$WORK/compare/$side
  rm -rf "$dir"
  mkdir -p "$dir"
  for photo in "$WORK"/out/*/; do
    [ -f "$photo/hypotheses.json" ] || continue
    stem=$(basename "$photo")
    mkdir -p "$dir/$stem"
    cp -a "$photo/hypotheses.json" "$photo/features.feat" "$dir/$stem/"
    [ -d "$photo/warps" ] && cp -a "$photo/warps" "$dir/$stem/"
  done
  flags=$3
  [ $side = b ] && flags=$4
  start=$(date +%s%N)
  # shellcheck disable=SC2086  # the flags are words
  "$BIN/reconstruct" -q -f --no-overlay --db "$WORK/objects.db" $flags "$dir"/*/
  echo "$side: reconstruct $flags: $((($(date +%s%N) - start) / 1000000)) ms" >&2
  "$BIN/evaluate" "$dir" "$WORK/gt" --write-json "$WORK/compare/$side.json" >/dev/null
done
python3 - "$WORK/compare" "$3" "$4" <<'EOF'
import glob, json, os, statistics, sys
root, flags = sys.argv[1], {"a": sys.argv[2], "b": sys.argv[3]}
errors, costs = {}, {}
for side in "ab":
    evaluation = json.load(open(os.path.join(root, side + ".json")))
    errors[side] = {(o["image"], o["name"]): o["rmse_percent"] for o in evaluation["objects"]}
    costs[side] = []
    for f in glob.glob(os.path.join(root, side, "*", "result.json")):
        for o in json.load(open(f))["objects"]:
            photometric = o.get("photometric", {}).get("ms", 0)
            costs[side].append(sum(o.get(k, 0) for k in ("analytic_ms", "pose_ms", "refine_ms"))
                               + photometric)
    e = list(errors[side].values())
    if not e:
        print(f"{side} ({flags[side]}): no accepted object")
        continue
    print(f"{side} ({flags[side]}): {len(e)} objects, {sum(x < 2 for x in e) / len(e):.3f} under 2%, "
          f"median {statistics.median(e):.3f}%, mean {statistics.mean(e):.3f}%, "
          f"{statistics.mean(costs[side]):.1f} ms per object")
both = sorted(set(errors["a"]) & set(errors["b"]),
              key=lambda k: -abs(errors["b"][k] - errors["a"][k]))
lower = sum(errors["b"][k] < errors["a"][k] - 0.005 for k in both)
higher = sum(errors["b"][k] > errors["a"][k] + 0.005 for k in both)
print(f"in both: {len(both)}; b lower by more than 0.005 points: {lower}, higher: {higher}")
for k in both[:8]:
    print(f"  {k[0]} {k[1]}: {errors['a'][k]:.3f}% -> {errors['b'][k]:.3f}%")
EOF
