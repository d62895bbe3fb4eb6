#!/usr/bin/env bash
# The deformation models on the evaluation photos made for them (after `make eval`): each
# group of photos reconstructed with its objects' own model and with the isometric one (and
# the deformed cushions p10, p11 as extensible too), evaluated against the truth as reconstructed and
# scale-aligned (the best scaling about the camera centre), with the medians per group.
# Usage: bench/eval_models.sh [EVAL_OUT (default eval_out, as make eval)] [BIN (default build/bin)]
set -euo pipefail
cd "$(dirname "$0")/.."
EVAL_OUT=${1:-eval_out}
BIN=$(realpath "${2:-build/bin}")
GT=sample_data/eval/gt
[ -f "$EVAL_OUT/objects.db" ] || { echo "eval_models: run 'make eval EVAL_OUT=$EVAL_OUT' first" >&2; exit 1; }
WORK=$(mktemp -d /tmp/defrecon-eval-models.XXXX)
trap 'rm -rf "$WORK"' EXIT

# run LABEL "PHOTOS" [reconstruct options]: prints "LABEL photo object rmse% scaled% centroid% rot"
run() {
  local label=$1 photos=$2; shift 2
  rm -rf "$WORK/out" "$WORK/gt" && mkdir -p "$WORK/out" "$WORK/gt"
  for p in $photos; do
    cp -a "$EVAL_OUT/out/$p" "$WORK/out/" && cp -a "$GT/$p" "$WORK/gt/"
  done
  [ $# -gt 0 ] && "$BIN/reconstruct" -q -f --db "$EVAL_OUT/objects.db" "$@" "$WORK"/out/*
  "$BIN/evaluate" "$WORK/out" "$WORK/gt" | awk -v l="$label" '$1 ~ /^p[0-9]/ && NF >= 12 {
    printf "%-22s %-32s %-8s %8s %8s %10s %8s\n", l, $1, $2, $7, $9, $11, $12 }'
}
median() { sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }

rubber=$(cd "$EVAL_OUT/out" && ls -d p*-rubber-* | tr '\n' ' ')
balloon=$(cd "$EVAL_OUT/out" && ls -d p*-balloon-* | tr '\n' ' ')
board=$(cd "$EVAL_OUT/out" && ls -d p*-board-* | tr '\n' ' ')
cushion="p10-cushion-squashed p11-cushion-puffed"
{
  run "extensible (own)" "$rubber"
  run "isometric" "$rubber" --deformation isometric
  run "conformal (own)" "$balloon"
  run "isometric" "$balloon" --deformation isometric
  run "rigid (own)" "$board"
  run "isometric" "$board" --deformation isometric
  run "relief (own)" "$cushion"
  run "isometric" "$cushion" --deformation isometric
  run "extensible k=20" "$cushion" --deformation extensible --stiffness 20
  run "extensible k=50" "$cushion" --deformation extensible --stiffness 50
} > "$WORK/table"
printf "%-22s %-32s %-8s %8s %8s %10s %8s\n" model photo object rmse_% scaled_% centroid_% rot_deg
cat "$WORK/table"
echo
echo "medians, % of the diagonal (as reconstructed / scale-aligned):"
while IFS=$'\t' read -r label object; do
  rows=$(awk -v l="$label" -v o="$object" '{ m = substr($0, 1, 22); sub(/ +$/, "", m) }
    m == l && $(NF-4) == o' "$WORK/table")
  [ -n "$rows" ] || continue
  printf "  %-8s %-22s %6.3f / %6.3f  (%d photos)\n" "$object" "$label" \
    "$(echo "$rows" | awk '{print $(NF-3)}' | median)" "$(echo "$rows" | awk '{print $(NF-2)}' | median)" \
    "$(echo "$rows" | wc -l)"
done <<'LIST'
extensible (own)	rubber
isometric	rubber
conformal (own)	balloon
isometric	balloon
rigid (own)	board
isometric	board
relief (own)	cushion
isometric	cushion
LIST
