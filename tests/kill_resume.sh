#!/bin/bash
# kill -9 at random moments of a pipeline, then a re-run: the database passes SQLite's
# integrity check after every kill, the re-run completes, its results equal those of an
# uninterrupted run, and no temporary file or folder is left behind.
#   tests/kill_resume.sh BIN ingest|batch [KILLS] [SEED]
# ingest: pipelines/ingest.mk over sample_data/objects (COLMAP included: the pillow);
# batch: pipelines/reconstruct.mk over sample_data/real on the uninterrupted run's database.
# The kill moments are uniform over the uninterrupted run's duration, from SEED (printed, so a
# failure can be replayed); a run that completes before its kill starts again from nothing.
set -u
BIN=$(realpath "$1")
WHAT=$2
KILLS=${3:-20}
SEED=${4:-$RANDOM}
SRC=$(realpath "$(dirname "$0")/..")
T=$(mktemp -d "${TMPDIR:-/tmp}/defrecon-kill-XXXXXX")
trap 'rm -rf "$T"' EXIT
RANDOM=$SEED
fail() { echo "kill_resume: FAILED: $*" >&2; exit 1; }
echo "kill_resume: $WHAT, $KILLS kills, seed $SEED, in $T"

ingest() {  # $1: folder of DB and WORK
  make --no-print-directory -f "$SRC/pipelines/ingest.mk" OBJECTS="$SRC/sample_data/objects" \
    DB="$1/objects.db" WORK="$1/work" BIN="$BIN" -j2
}
batch() {  # $1: output folder; the reference database
  make --no-print-directory -f "$SRC/pipelines/reconstruct.mk" IMAGES="$SRC/sample_data/real" \
    DB="$T/ref/objects.db" OUT="$1/out" BIN="$BIN" -j2
}

# What a run produced, as "file digest" lines: ingest: each object exported (COLMAP's
# reconstruction varies between runs, so the non-developable pillow counts by name and kind
# only); batch: every file of OUT, JSON without its timing fields.
contents() {
  if [ "$WHAT" = ingest ]; then
    "$BIN/objectdb" -q --db "$1/objects.db" list | awk '{print $1, $2}' | sort
    for n in box graffiti sudoku; do
      rm -rf "$1/export" && "$BIN/objectdb" -q --db "$1/objects.db" export $n -o "$1/export" &&
        (cd "$1/export" && md5sum -- *) || echo "$n: export failed"
    done
  else
    "$SRC/tests/support/tree_digest.py" "$1/out"
  fi
}

leftovers() { find "$1" -name '.*.tmp-*' | sed "s|$1/||"; }

# The uninterrupted run, timed; the batch needs the reference database either way.
mkdir -p "$T/ref"
start=$(date +%s%N)
ingest "$T/ref" >"$T/ref.log" 2>&1 || fail "uninterrupted ingest: $(tail -5 "$T/ref.log")"
if [ "$WHAT" = batch ]; then
  start=$(date +%s%N)
  batch "$T/ref" >"$T/ref.log" 2>&1 || fail "uninterrupted batch: $(tail -5 "$T/ref.log")"
fi
duration_ms=$(( ($(date +%s%N) - start) / 1000000 ))
contents "$T/ref" >"$T/ref.contents"
echo "kill_resume: uninterrupted $WHAT: $duration_ms ms, $(wc -l <"$T/ref.contents") contents lines"

kills=0 completed=0
mkdir -p "$T/run"
while [ $kills -lt "$KILLS" ]; do
  delay_ms=$(( (RANDOM * 32768 + RANDOM) % (duration_ms + 1) ))
  setsid bash -c "$(declare -f ingest batch); BIN='$BIN' SRC='$SRC' T='$T'; $WHAT '$T/run'" \
    >"$T/run.log" 2>&1 &
  pid=$!
  sleep "$(printf '%d.%03d' $((delay_ms / 1000)) $((delay_ms % 1000)))"
  if kill -9 -- -"$pid" 2>/dev/null; then
    wait "$pid" 2>/dev/null
    kills=$((kills + 1))
    if [ -f "$T/run/objects.db" ]; then
      # wait reaps the group's leader only: a child may still be dying with the database's
      # lock (the check once saw "database is locked"), so the check waits for it.
      check=$(sqlite3 -cmd '.timeout 10000' "$T/run/objects.db" 'PRAGMA integrity_check' 2>&1)
      [ "$check" = ok ] || fail "kill $kills at $delay_ms ms: integrity_check: $check"
    fi
  else  # completed before the kill: start again from nothing
    wait "$pid" || fail "a run failed without a kill: $(tail -5 "$T/run.log")"
    completed=$((completed + 1))
    rm -rf "$T/run" && mkdir -p "$T/run"
  fi
done

# The re-run after the last kill completes and agrees with the uninterrupted run.
$WHAT "$T/run" >"$T/run.log" 2>&1 || fail "re-run after the kills: $(tail -5 "$T/run.log")"
if [ "$WHAT" = ingest ]; then
  [ "$(sqlite3 "$T/run/objects.db" 'PRAGMA integrity_check')" = ok ] || fail "integrity_check"
fi
contents "$T/run" >"$T/run.contents"
diff "$T/ref.contents" "$T/run.contents" >&2 || fail "results differ from the uninterrupted run"
left=$(leftovers "$T/run")
[ -z "$left" ] || fail "temporaries left behind: $left"
echo "kill_resume: $WHAT: $kills kills ($completed runs completed before their kill), re-run" \
  "identical to the uninterrupted one, integrity ok, no temporaries left"
