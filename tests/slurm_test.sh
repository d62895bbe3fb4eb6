#!/bin/bash
# pipelines/reconstruct.mk with CLUSTER=slurm on a single-node SLURM cluster of this machine
# (tests/slurm/start-cluster, stopped at the end): the sample objects ingested locally, and
# with ingest.mk's CLUSTER=slurm (templates as a job array of one-object chunks, one writer job)
# into the same objects, a second submission running no chunk, a broken object's and a
# cancelled task's chunk named with its job id and redone alone once re-submitted; then
# sample_data/real as a job array of one-photo chunks and a summary job gives the same files
# (timings aside) as the local 'make -j2'; a second submission runs no chunk; NO_WAIT=1 prints
# a collect command that works; a photo broken into garbage fails its run, the summary naming
# its chunk's SLURM job id and log tail; once repaired, a re-submission redoes that chunk only;
# a task cancelled mid-run (scancel) is named the same way (state CANCELLED), and a
# re-submission redoes that chunk only, with the same files as locally in the end.
#   tests/slurm_test.sh BIN
# Skipped (exit 77, with the reason) when not root or when SLURM cannot start here.
set -u
BIN=$(realpath "$1")
SRC=$(realpath "$(dirname "$0")/..")
START=$SECONDS
skip() { echo "slurm_test: SKIPPED: $*"; exit 77; }
fail() {
  echo "slurm_test: FAILED: $*" >&2
  for f in "$T"/cluster/log/slurmctld.log "$T"/cluster/log/slurmd.log; do
    [ -s "$f" ] && { echo "--- $f (tail)" >&2; tail -n 10 "$f" >&2; }
  done
  exit 1
}
step() { echo "slurm_test: $(( SECONDS - START )) s: $*"; }
[ "$(id -u)" = 0 ] || skip "not root: the test cluster's daemons run as root"

T=$(mktemp -d "${TMPDIR:-/tmp}/defrecon-slurm-XXXXXX")
export DEFRECON_SLURM_DIR=$T/cluster
# Two free ports (slurmctld, slurmd), so that another cluster on this machine is no obstacle.
DEFRECON_SLURM_PORT=$(python3 - <<'EOF'
import socket
for p in range(6917, 7917, 2):
    try:
        for q in (p, p + 1):
            s = socket.socket(); s.bind(("127.0.0.1", q)); s.close()
        print(p); break
    except OSError:
        pass
EOF
)
export DEFRECON_SLURM_PORT
cleanup() { "$SRC/tests/slurm/stop-cluster" "$DEFRECON_SLURM_DIR"; rm -rf "$T"; }
trap cleanup EXIT
trap 'exit 143' TERM INT HUP

step "starting the cluster in $DEFRECON_SLURM_DIR (ports $DEFRECON_SLURM_PORT-$(( DEFRECON_SLURM_PORT + 1 )))"
"$SRC/tests/slurm/start-cluster" "$DEFRECON_SLURM_DIR" >"$T/start.log" 2>&1 ||
  skip "SLURM cannot start here: $(grep -m1 'error:' "$T/start.log" || tail -3 "$T/start.log")"
cat "$T/start.log"
export SLURM_CONF=$DEFRECON_SLURM_DIR/slurm.conf PATH=$PATH:/usr/sbin

# A copy of BIN in $1 whose tool $2 waits while the file $3 exists (a task to cancel mid-run).
slowed_bin() {
  mkdir -p "$1"
  for t in "$BIN"/*; do ln -s "$t" "$1/"; done
  rm "$1/$2"
  printf '#!/bin/sh\n[ -e %s ] && sleep 120\nexec %s "$@"\n' "$3" "$BIN/$2" >"$1/$2"
  chmod +x "$1/$2"
}
# Cancels task 1 of the submission folder $1 once its log shows $2, releases the file $3, then
# runs the collect command the submission printed into $4: it must fail (output into $6),
# naming chunk $5's job as CANCELLED. Leaves the array's job id in `array`.
cancel_and_collect() {
  local sub=$1 started=$2 flag=$3 submitted=$4 chunk=$5 out=$6 collect
  read -r array _ <"$sub/jobs"
  for _ in $(seq 120); do
    grep -q "$started" "$sub/chunk-1.log" 2>/dev/null && break
    sleep 0.5
  done
  [ "$(squeue -h -j "${array}_1" -o %T)" = RUNNING ] || fail "task ${array}_1 is not running"
  scancel "${array}_1" || fail "scancel ${array}_1"
  rm -f "$flag"
  collect=$(grep -A1 'to wait and collect' "$submitted" | tail -1)
  eval "$collect" >"$out" 2>&1 && fail "collect after a cancelled task succeeded: $(cat "$out")"
  cat "$out"
  grep -q "chunk $chunk failed: SLURM job ${array}_1, CANCELLED" "$out" ||
    fail "the report does not name the cancelled job ${array}_1"
}

step "sample ingest (local)"
make --no-print-directory -f "$SRC/pipelines/ingest.mk" OBJECTS="$SRC/sample_data/objects" \
  DB="$T/objects.db" WORK="$T/work" BIN="$BIN" -j2 >"$T/ingest.log" 2>&1 ||
  fail "ingest: $(tail -5 "$T/ingest.log")"
mkdir -p "$T/real" && cp -p "$SRC"/sample_data/real/* "$T/real/"

# ingest.mk with CLUSTER=slurm: the templates as a job array of one-object chunks, then the
# writer job (the only one writing the database), prune and index. The same objects as the
# local ingest: names, kinds and feature counts, the developable ones' export byte for byte
# (COLMAP's pillow varies from run to run: by name and kind only).
ingest_slurm() {  # $1: objects folder, $2: DB and WORK prefix, then make's other arguments
  local objs=$1 db=$2; shift 2
  make --no-print-directory -f "$SRC/pipelines/ingest.mk" OBJECTS="$objs" DB="$db.db" \
    WORK="$db.work" BIN="$BIN" CHUNK=1 CLUSTER=slurm "$@"
}
listing() {  # objectdb list as "name kind features" (only name and kind for non-developable)
  "$BIN/objectdb" -q --db "$1" list | awk 'NR > 1 { print $1, $2, ($2 == "developable" ? $(NF-2) : "") }'
}
exports() {  # $1: DB, $2: folder: the developable objects exported
  rm -rf "$2"; mkdir -p "$2"
  for n in $(listing "$1" | awk '$2 == "developable" { print $1 }'); do
    "$BIN/objectdb" -q --db "$1" export -o "$2" "$n" || return 1
  done
}
same_objects() {  # $1: DB: the same objects as the local ingest's
  diff <(listing "$T/objects.db") <(listing "$1") || return 1
  exports "$1" "$1.export" && diff -r "$T/local.export" "$1.export"
}
ing_last() { cat "$1.work/.slurm/last/chunks"; }
step "CLUSTER=slurm ingest (CHUNK=1)"
listing "$T/objects.db" >"$T/local.listing"
exports "$T/objects.db" "$T/local.export" || fail "export of the local ingest"
[ "$(grep -c developable "$T/local.listing")" = 4 ] && grep -q '^pillow non-developable' "$T/local.listing" ||
  fail "unexpected local objects: $(cat "$T/local.listing")"
s=$SECONDS
ingest_slurm "$SRC/sample_data/objects" "$T/sing" >"$T/sing.log" 2>&1 || fail "slurm ingest: $(tail -20 "$T/sing.log")"
cat "$T/sing.log"
step "CLUSTER=slurm ingest took $(( SECONDS - s )) s"
grep -q '4 of 4 chunk(s) to run in job array [0-9]*, writer job [0-9]*' "$T/sing.log" || fail "no job ids printed"
same_objects "$T/sing.db" || fail "the objects differ from the local ingest's"
[ -s "$T/sing.db.rindex" ] || fail "no index written"
echo "slurm_test: same objects as the local ingest:"; sed 's/^/  /' "$T/local.listing"
# Only the writer wrote the database: the array tasks' logs name no mesh-and-flatten.
grep -l 'mesh-and-flatten\|objectdb\|index-vocab' "$T/sing.work/.slurm/last"/chunk-*.log &&
  fail "an array task ran a database tool"
step "second ingest submission: nothing to redo"
ingest_slurm "$SRC/sample_data/objects" "$T/sing" >"$T/sing2.log" 2>&1 || fail "second submission: $(tail -5 "$T/sing2.log")"
grep -q '0 of 4 chunk(s) to run' "$T/sing2.log" || fail "second submission ran chunks: $(cat "$T/sing2.log")"

step "an object broken: its chunk fails, named with its job id and log tail; repaired, only it is redone"
cp -rp "$SRC/sample_data/objects" "$T/objs"
ingest_slurm "$T/objs" "$T/sbrk" >"$T/sbrk.log" 2>&1 || fail "slurm ingest of the copy: $(tail -20 "$T/sbrk.log")"
cp -p "$T/objs/sudoku/sudoku.png" "$T/sudoku.png.good"
sleep 1
head -c 3000 /dev/urandom >"$T/objs/sudoku/sudoku.png"
kept=$(stat -c %Y "$T/sbrk.work/box/.ingested")
ingest_slurm "$T/objs" "$T/sbrk" >"$T/sbrk2.log" 2>&1 && fail "the ingest of a garbage photo succeeded: $(cat "$T/sbrk2.log")"
cat "$T/sbrk2.log"
[ "$(ing_last "$T/sbrk")" = sudoku..sudoku ] || fail "chunks submitted: $(ing_last "$T/sbrk"), expected sudoku..sudoku only"
read -r array _ <"$T/sbrk.work/.slurm/last/jobs"
grep -q "chunk sudoku..sudoku failed: SLURM job ${array}_1" "$T/sbrk2.log" || fail "the failure does not name job ${array}_1"
grep -q '  | .*sudoku' "$T/sbrk2.log" || fail "no log tail in the report"
[ "$(stat -c %Y "$T/sbrk.work/box/.ingested")" = "$kept" ] || fail "box was redone"
cp -p "$T/sudoku.png.good" "$T/objs/sudoku/sudoku.png"; touch "$T/objs/sudoku/sudoku.png"
ingest_slurm "$T/objs" "$T/sbrk" >"$T/sbrk3.log" 2>&1 || fail "re-submission: $(tail -20 "$T/sbrk3.log")"
[ "$(ing_last "$T/sbrk")" = sudoku..sudoku ] || fail "chunks re-submitted: $(ing_last "$T/sbrk"), expected sudoku..sudoku only"
same_objects "$T/sbrk.db" || fail "the objects after the re-submission differ from the local ingest's"

step "a templates task cancelled mid-run (scancel): named with its job id; re-submitted, only it is redone"
slowed_bin "$T/slowsfm" sfm-template "$T/slowing"
touch "$T/slowing" "$T/objs/graffiti/object.json"
ingest_slurm "$T/objs" "$T/sbrk" BIN="$T/slowsfm" NO_WAIT=1 >"$T/scancel.log" 2>&1 || fail "NO_WAIT=1 ingest: $(cat "$T/scancel.log")"
[ "$(ing_last "$T/sbrk")" = graffiti..graffiti ] || fail "chunks submitted: $(ing_last "$T/sbrk")"
cancel_and_collect "$T/sbrk.work/.slurm/last" "chunk graffiti..graffiti: 1 object(s): templates" \
  "$T/slowing" "$T/scancel.log" graffiti..graffiti "$T/scancelled.log"
ingest_slurm "$T/objs" "$T/sbrk" >"$T/sresub.log" 2>&1 || fail "re-submission: $(tail -20 "$T/sresub.log")"
[ "$(ing_last "$T/sbrk")" = graffiti..graffiti ] || fail "chunks re-submitted: $(ing_last "$T/sbrk")"
same_objects "$T/sbrk.db" || fail "the objects after the re-submission differ from the local ingest's"

batch() {  # $1: output folder, then make's other arguments
  local out=$1; shift
  make --no-print-directory -f "$SRC/pipelines/reconstruct.mk" IMAGES="$T/real" DB="$T/objects.db" \
    OUT="$out" BIN="$BIN" CHUNK=1 "$@"
}
# The files of an output folder as "file digest" lines, JSON without its timings, its folder
# and date, and the summary's "cluster" part; the state folders left out.
contents() { "$SRC/tests/support/tree_digest.py" "$1"; }
# The objects found per photo, from summary.json.
objects() {
  python3 -c 'import json,sys; j=json.load(open(sys.argv[1]))
for p in sorted(j["per_photo"], key=lambda p: p["photo"]): print(p["photo"], json.dumps(p["objects"], sort_keys=True))' "$1/summary.json"
}
last_chunks() { cat "$T/slurm/.slurm/last/chunks"; }

step "local batch (make -j2)"
batch "$T/local" -j2 >"$T/local.log" 2>&1 || fail "local batch: $(tail -5 "$T/local.log")"
contents "$T/local" >"$T/local.contents"
objects "$T/local" >"$T/local.objects"
grep -q . "$T/local.objects" || fail "the local batch found nothing"

step "CLUSTER=slurm batch"
s=$SECONDS
batch "$T/slurm" CLUSTER=slurm >"$T/slurm.log" 2>&1 || fail "slurm batch: $(tail -20 "$T/slurm.log")"
cat "$T/slurm.log"
step "CLUSTER=slurm batch took $(( SECONDS - s )) s"
[ "$(last_chunks | wc -l)" = 2 ] || fail "expected 2 chunks in the array: $(last_chunks)"
grep -q 'job array [0-9]*, summary job [0-9]*' "$T/slurm.log" || fail "no job ids printed"
objects "$T/slurm" >"$T/slurm.objects"
diff "$T/local.objects" "$T/slurm.objects" || fail "objects per photo differ from the local run's"
contents "$T/slurm" >"$T/slurm.contents"
diff "$T/local.contents" "$T/slurm.contents" || fail "results differ from the local run's"
echo "slurm_test: same objects per photo and same files as locally:"; sed 's/^/  /' "$T/slurm.objects"
python3 -c 'import json,sys; c=json.load(open(sys.argv[1]))["cluster"]; assert c["scheduler"]=="slurm" and c["failed_chunks"]==[] and c["chunks_submitted"]==2, c' \
  "$T/slurm/summary.json" || fail "summary.json's cluster part"

step "second submission: nothing to redo"
batch "$T/slurm" CLUSTER=slurm >"$T/again.log" 2>&1 || fail "second submission: $(tail -5 "$T/again.log")"
grep -q '0 of 2 chunk(s) to run' "$T/again.log" || fail "second submission ran chunks: $(cat "$T/again.log")"

step "NO_WAIT=1, then the printed collect command"
batch "$T/slurm" CLUSTER=slurm NO_WAIT=1 >"$T/nowait.log" 2>&1 || fail "NO_WAIT=1: $(cat "$T/nowait.log")"
collect=$(grep -A1 'to wait and collect' "$T/nowait.log" | tail -1)
[ -n "$collect" ] || fail "NO_WAIT=1 printed no collect command: $(cat "$T/nowait.log")"
eval "$collect" >"$T/collect.log" 2>&1 || fail "collect: $(cat "$T/collect.log")"
grep -q 'summary in' "$T/collect.log" || fail "collect printed no summary: $(cat "$T/collect.log")"

step "a photo broken: its chunk fails, named with its job id and log tail"
cp -p "$T/real/graf3.png" "$T/graf3.png.good"
sleep 1
kept=$(stat -c %Y "$T/slurm/box_in_scene/result.json")
head -c 3000 /dev/urandom >"$T/real/graf3.png"
batch "$T/slurm" CLUSTER=slurm >"$T/broken.log" 2>&1 && fail "the run with a garbage photo succeeded: $(cat "$T/broken.log")"
cat "$T/broken.log"
[ "$(last_chunks)" = graf3..graf3 ] || fail "chunks submitted: $(last_chunks), expected graf3..graf3 only"
read -r array _ <"$T/slurm/.slurm/last/jobs"
grep -q "chunk graf3..graf3 failed: SLURM job ${array}_1" "$T/broken.log" ||
  fail "the failure does not name job ${array}_1"
python3 - "$T/slurm/summary.json" "${array}_1" <<'EOF' || fail "summary.json does not list the failed chunk"
import json, sys
c = json.load(open(sys.argv[1]))["cluster"]
f = c["failed_chunks"]
assert len(f) == 1 and f[0]["chunk"] == "graf3..graf3" and f[0]["job_id"] == sys.argv[2], f
assert "graf3" in f[0]["log_tail"] and f[0]["errors"], f
print("slurm_test: summary.json names", f[0]["job_id"], "log", f[0]["log"], "state", f[0]["state"])
EOF
[ "$(stat -c %Y "$T/slurm/box_in_scene/result.json")" = "$kept" ] || fail "box_in_scene was redone"

step "the photo repaired: the re-submission redoes its chunk only"
cp "$T/graf3.png.good" "$T/real/graf3.png"
batch "$T/slurm" CLUSTER=slurm >"$T/fixed.log" 2>&1 || fail "re-submission: $(tail -20 "$T/fixed.log")"
cat "$T/fixed.log"
[ "$(last_chunks)" = graf3..graf3 ] || fail "chunks re-submitted: $(last_chunks), expected graf3..graf3 only"
[ "$(stat -c %Y "$T/slurm/box_in_scene/result.json")" = "$kept" ] || fail "box_in_scene was redone"
contents "$T/slurm" >"$T/fixed.contents"
diff "$T/local.contents" "$T/fixed.contents" || fail "results after the re-submission differ from the local run's"

step "a task cancelled mid-run (scancel): the summary names it, a re-submission redoes it only"
# The same tools, recognize held back while $T/slow exists, so that the task is cancelled
# while it runs.
slowed_bin "$T/slowbin" recognize "$T/slow"
touch "$T/slow" "$T/real/box_in_scene.png"
kept=$(stat -c %Y "$T/slurm/graf3/result.json")
batch "$T/slurm" CLUSTER=slurm BIN="$T/slowbin" NO_WAIT=1 >"$T/cancel.log" 2>&1 ||
  fail "NO_WAIT=1 submission: $(cat "$T/cancel.log")"
[ "$(last_chunks)" = box_in_scene..box_in_scene ] || fail "chunks submitted: $(last_chunks)"
cancel_and_collect "$T/slurm/.slurm/last" "chunk box_in_scene..box_in_scene: 1 photo" "$T/slow" \
  "$T/cancel.log" box_in_scene..box_in_scene "$T/cancelled.log"
python3 -c 'import json,sys; f=json.load(open(sys.argv[1]))["cluster"]["failed_chunks"]
assert len(f)==1 and f[0]["job_id"]==sys.argv[2] and f[0]["state"].startswith("CANCELLED"), f' \
  "$T/slurm/summary.json" "${array}_1" || fail "summary.json does not list the cancelled task"
batch "$T/slurm" CLUSTER=slurm >"$T/resubmit.log" 2>&1 || fail "re-submission: $(tail -20 "$T/resubmit.log")"
cat "$T/resubmit.log"
[ "$(last_chunks)" = box_in_scene..box_in_scene ] || fail "chunks re-submitted: $(last_chunks)"
[ "$(stat -c %Y "$T/slurm/graf3/result.json")" = "$kept" ] || fail "graf3 was redone"
contents "$T/slurm" >"$T/resubmit.contents"
diff "$T/local.contents" "$T/resubmit.contents" || fail "results after the re-submission differ from the local run's"

step "passed"
