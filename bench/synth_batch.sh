# Sourced by the bench scripts of synth-scene sets (confidence_set.sh, focal_set.sh):
#   synth_batch NAME WORK BIN
# ingests WORK/objects into WORK/objects.db, reconstructs WORK/images into WORK/out (no
# report) and evaluates it against WORK/gt into WORK/evaluation.json, printing evaluate's
# table. A photo that fails (make exits non-zero) is said on stderr and counted as missing by
# evaluate, not hidden.
synth_batch() {
  local name=$1 work=$2 bin=$3
  local pipelines
  pipelines=$(cd "$(dirname "${BASH_SOURCE[0]}")/../pipelines" && pwd)
  # An object the ingest refuses (a low-texture sheet with too few features) is left out of
  # the database, said on stderr, and its instances count as missed.
  make --no-print-directory -s -f "$pipelines/ingest.mk" OBJECTS="$work/objects" \
    DB="$work/objects.db" WORK="$work/work" BIN="$bin" -j2 >/dev/null ||
    echo "$name: some objects were not ingested (see above)" >&2
  make --no-print-directory -s -f "$pipelines/reconstruct.mk" IMAGES="$work/images" \
    DB="$work/objects.db" OUT="$work/out" BIN="$bin" REPORT=0 -j2 >/dev/null ||
    echo "$name: some photos failed, see $work/out/summary.json" >&2
  "$bin/evaluate" "$work/out" "$work/gt" --write-json "$work/evaluation.json"
}
