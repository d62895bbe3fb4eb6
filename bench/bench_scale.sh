#!/usr/bin/env bash
# Batch throughput at database scale, through the real pipelines as separate processes:
#  1. 1000 developable distractor objects cut from the photos Debian ships (scale_tools), never
#     the sample or evaluation objects, ingested with ingest.mk -j2, against plain OpenCV SIFT
#     on their photos with two cores, measured in the same run;
#  2. for databases of 10, 100 and 1000 distractors plus the evaluation objects: the 12
#     evaluation photos reconstructed with reconstruct.mk on one core and on two (medians of
#     REPS=3 alternating runs), per-photo cost against plain SIFT on the same photos and core,
#     precision / recall, peak memory;
#  3. index-vocab --add of one object against --rebuild at 1000 objects;
#  4. a 10 000-object index (descriptors drawn from the 1000 objects): open and query time and
#     peak memory of recognize on a 2048 x 1536 photo, fresh processes.
# Usage: bench/bench_scale.sh [BUILD_DIR]   (SIZES="10 100 1000", REPS=3, SCALE_WORK=dir to keep
# files)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
BIN=$(realpath "$BUILD/bin")
TOOLS=$(realpath "$BUILD/bench/scale_tools")
SIZES=${SIZES:-"10 100 1000"}
WORK=${SCALE_WORK:-$(mktemp -d /tmp/defrecon-bench-scale.XXXX)}
EVAL=$(realpath sample_data/eval)
LARGEST=$(echo $SIZES | tr ' ' '\n' | sort -n | tail -1)
mkdir -p "$WORK"
TIMEFMT="%e %U %S %M"
echo "bench_scale: working in $WORK"

timed() {  # timed LABEL command...: appends "LABEL wall user sys maxrss_kb" to $WORK/times
  local label=$1; shift
  /usr/bin/time -f "$label $TIMEFMT" -a -o "$WORK/times" "$@" > "$WORK/$label.log" 2>&1 ||
    { echo "bench_scale: $label failed, see $WORK/$label.log" >&2; tail -5 "$WORK/$label.log" >&2; return 1; }
}
field() { awk -v l="$1" -v f="$2" '$1 == l {v = $f} END {print v}' "$WORK/times"; }
# The median over the repetitions of a label (this VM's times vary by tens of percent).
median() { awk -v l="$1" -v f="$2" '$1 == l {print $f}' "$WORK/times" | sort -g |
  awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }
REPS=${REPS:-3}
ratio() { awk -v a="$1" -v b="$2" 'BEGIN {printf "%.2f", a / b}'; }
: > "$WORK/times"

# 1. Distractors and their ingestion.
[ -d "$WORK/distractors" ] || "$TOOLS" distractors "$WORK/distractors" "$LARGEST" > /dev/null
mkdir -p "$WORK/objects-$LARGEST"
for d in "$WORK"/distractors/*; do ln -sfn "$d" "$WORK/objects-$LARGEST/$(basename "$d")"; done
photos=("$WORK"/distractors/*/photo.jpg)
half=$(( ${#photos[@]} / 2 ))
timed sift_distractors_2cores bash -c "'$TOOLS' sift-floor ${photos[*]:0:$half} & \
  '$TOOLS' sift-floor ${photos[*]:$half}; wait"
rm -rf "$WORK/db-$LARGEST" && mkdir -p "$WORK/db-$LARGEST"
timed ingest_distractors make --no-print-directory -k -f pipelines/ingest.mk BIN="$BIN" \
  OBJECTS="$WORK/objects-$LARGEST" DB="$WORK/db-$LARGEST/objects.db" WORK="$WORK/templates" -j2 || true
refused=$(grep -c "error:" "$WORK/ingest_distractors.log" || true)
ingested=$("$BIN/objectdb" -q --db "$WORK/db-$LARGEST/objects.db" list | grep -c distractor || true)

# 3. --add of one object against --rebuild, on the distractor database.
cp "$WORK/db-$LARGEST/objects.db" "$WORK/rebuild.db"
timed index_rebuild "$BIN/index-vocab" -q --db "$WORK/rebuild.db" --rebuild
"$BIN/sfm-template" -q --work "$WORK/templates" "$EVAL/objects/poster" > /dev/null
"$BIN/mesh-and-flatten" -q --db "$WORK/rebuild.db" "$WORK/templates/poster"
timed index_add_one "$BIN/index-vocab" -q --db "$WORK/rebuild.db" --add

# 2. Databases of each size with the evaluation objects; the evaluation photos on 1 and 2 cores.
for rep in $(seq "$REPS"); do
  timed sift_eval_1core taskset -c 0 "$TOOLS" sift-floor "$EVAL"/images/*.jpg
done
for n in 0 $SIZES; do
  objects="$WORK/objects-eval-$n"
  rm -rf "$objects" && mkdir -p "$objects"
  for o in "$EVAL"/objects/*; do ln -sfn "$o" "$objects/$(basename "$o")"; done
  for d in $(ls -d "$WORK"/distractors/* | head -n "$n"); do ln -sfn "$d" "$objects/$(basename "$d")"; done
  db="$WORK/db-eval-$n/objects.db"
  rm -rf "$(dirname "$db")" && mkdir -p "$(dirname "$db")"
  timed "ingest_eval_$n" make --no-print-directory -k -f pipelines/ingest.mk BIN="$BIN" \
    OBJECTS="$objects" DB="$db" WORK="$WORK/templates" -j2 || true
  for rep in $(seq "$REPS"); do  # one and two cores alternately, REPS times each
    for cores in 1 2; do  # one core: the whole run pinned to core 0
      out="$WORK/out-$n-$cores"
      rm -rf "$out"
      pin=()
      [ "$cores" = 1 ] && pin=(taskset -c 0)
      timed "reconstruct_${n}_${cores}core" "${pin[@]}" make --no-print-directory \
        -f pipelines/reconstruct.mk BIN="$BIN" IMAGES="$EVAL/images" DB="$db" OUT="$out" -j"$cores"
    done
  done
  "$BIN/evaluate" "$WORK/out-$n-1" "$EVAL/gt" --json > "$WORK/eval-$n.json" 2>/dev/null || true
done

timed recognize_open_$LARGEST "$BIN/recognize" --db "$WORK/db-eval-$LARGEST/objects.db" \
  -o "$WORK/out-open" --force "$EVAL/images/p06-three-objects.jpg"

# 4. A 10 000-object index, queried with a 2048 x 1536 photo.
"$TOOLS" synth-db "$WORK/db-$LARGEST/objects.db" "$WORK/synth10k.db" "${INDEX_OBJECTS:-10000}" > /dev/null 2>&1
timed index_10k "$BIN/index-vocab" -q --db "$WORK/synth10k.db" --rebuild
"$TOOLS" resize "$EVAL/images/p06-three-objects.jpg" "$WORK/big.jpg" 2048 1536
for i in 1 2 3; do
  timed "recognize_10k_$i" "$BIN/recognize" --db "$WORK/synth10k.db" -o "$WORK/out-10k" --force "$WORK/big.jpg"
done

# The report.
echo
echo "== ingest: $ingested of $LARGEST distractors in the database ($refused refusals logged), -j2"
w=$(field ingest_distractors 2); u=$(field ingest_distractors 3); s=$(field ingest_distractors 4)
f=$(field sift_distractors_2cores 2)
echo "ingest wall ${w} s, user ${u} s, system ${s} s (system/user $(ratio "$s" "$u"));" \
  "plain SIFT on their photos, 2 cores: ${f} s; ratio $(ratio "$w" "$f") (target <= 1.5)"
echo "index-vocab --rebuild ${LARGEST}: $(field index_rebuild 2) s; --add of one object: $(field index_add_one 2) s;" \
  "ratio $(ratio "$(field index_add_one 2)" "$(field index_rebuild 2)") (target <= 0.05)"
floor=$(median sift_eval_1core 2)
echo
echo "== reconstruct.mk on the 12 evaluation photos, medians of $REPS alternating runs (plain SIFT on them, 1 core: ${floor} s)"
printf "%-10s %9s %9s %9s %9s %9s %9s %10s %10s\n" objects 1core_s x_sift per_photo_s 2cores_s speedup peak_MB precision recall
base=$(median reconstruct_0_1core 2)
for n in 0 $SIZES; do
  one=$(median "reconstruct_${n}_1core" 2); two=$(median "reconstruct_${n}_2core" 2)
  rss=$(( $(field "reconstruct_${n}_1core" 5) / 1024 ))
  pr=$(python3 -c "import json,sys; d=json.load(open(sys.argv[1]))['detection']; print(f\"{d['precision']:.3f} {d['recall']:.3f}\")" "$WORK/eval-$n.json" 2>/dev/null || echo "? ?")
  printf "%-10s %9s %9s %9s %9s %9s %9s %10s %10s\n" "$((n + 4))" "$one" "$(ratio "$one" "$floor")" \
    "$(ratio "$one" 12)" "$two" "$(ratio "$one" "$two")" "$rss" $pr
done
echo "per-photo cost at $((LARGEST + 4)) objects / at 4: $(ratio "$(median "reconstruct_${LARGEST}_1core" 2)" "$base") (target <= 1.2)"
echo "recognize opens the $((LARGEST + 4))-object index in" \
  "$(grep -o "opened in [0-9.]* ms" "$WORK/recognize_open_$LARGEST.log" | head -1 | cut -d' ' -f3) ms (target <= 50)"
echo
echo "== 10 000-object index ($(du -m "$WORK/synth10k.db.rindex" | cut -f1) MB file), recognize on a 2048 x 1536 photo, fresh processes"
for i in 1 2 3; do
  opened=$(grep -o "opened in [0-9.]* ms" "$WORK/recognize_10k_$i.log" | head -1)
  echo "run $i: index $opened; whole process $(field "recognize_10k_$i" 2) s, peak $(( $(field "recognize_10k_$i" 5) / 1024 )) MB"
done
python3 -c "import json,sys; h=json.load(open(sys.argv[1])); print('query stages (ms):', {k: round(v, 1) for k, v in h['timings_ms'].items()})" "$WORK/out-10k/big/hypotheses.json"
