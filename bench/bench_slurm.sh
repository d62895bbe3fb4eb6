#!/usr/bin/env bash
# Cluster overhead: the evaluation batch (sample_data/eval, 21 photos) through reconstruct.mk
# locally with make -j2 and with CLUSTER=slurm on a single-node SLURM cluster of this machine
# (tests/slurm/start-cluster), fresh OUT each time, REPS alternating runs each (medians); the
# results must be the same files (every output file; JSON without timings, paths and dates).
# Issue target: slurm <= 1.3x local. As root (the cluster's daemons).
#   bench/bench_slurm.sh [BUILD_DIR (default build)]   (REPS=3)
set -euo pipefail
cd "$(dirname "$0")/.."
SRC=$(pwd)
BIN=$(realpath "${1:-build}/bin")
REPS=${REPS:-3}
T=$(mktemp -d /tmp/defrecon-bench-slurm.XXXX)
export DEFRECON_SLURM_DIR=$T/cluster DEFRECON_SLURM_PORT=${DEFRECON_SLURM_PORT:-7517}
trap '"$SRC/tests/slurm/stop-cluster" "$DEFRECON_SLURM_DIR" >/dev/null 2>&1 || true; rm -rf "$T"' EXIT
"$SRC/tests/slurm/start-cluster" "$DEFRECON_SLURM_DIR" > "$T/start.log" 2>&1 ||
  { echo "bench_slurm: SLURM cannot start: $(tail -3 "$T/start.log")" >&2; exit 1; }
export SLURM_CONF=$DEFRECON_SLURM_DIR/slurm.conf PATH=$PATH:/usr/sbin

make --no-print-directory -f pipelines/ingest.mk OBJECTS=sample_data/eval/objects \
  DB="$T/objects.db" WORK="$T/work" BIN="$BIN" -j2 > "$T/ingest.log" 2>&1
run() {  # run NAME [make arguments]: prints the wall seconds of one fresh batch
  rm -rf "$T/$1"
  local t0
  t0=$(date +%s.%N)
  make --no-print-directory -f pipelines/reconstruct.mk IMAGES=sample_data/eval/images \
    DB="$T/objects.db" OUT="$T/$1" BIN="$BIN" "${@:2}" > "$T/$1.log" 2>&1 ||
    { echo "bench_slurm: $1 failed, see $T/$1.log" >&2; tail -5 "$T/$1.log" >&2; exit 1; }
  awk -v a="$(date +%s.%N)" -v b="$t0" 'BEGIN {printf "%.2f", a - b}'
}
median() { sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }
local_s=() slurm_s=()
for r in $(seq "$REPS"); do
  local_s+=("$(run local -j2)")
  slurm_s+=("$(run slurm CLUSTER=slurm)")
done
# Every output file, JSON without timings, paths and dates (tests/support/tree_digest.py).
d=$(diff <("$SRC/tests/support/tree_digest.py" "$T/local") <("$SRC/tests/support/tree_digest.py" "$T/slurm") |
  grep -c '^>' || true)
n=$("$SRC/tests/support/tree_digest.py" "$T/local" | wc -l)
L=$(printf '%s\n' "${local_s[@]}" | median) S=$(printf '%s\n' "${slurm_s[@]}" | median)
echo "bench_slurm: 21 photos, local make -j2: ${local_s[*]} s (median $L); CLUSTER=slurm: ${slurm_s[*]} s (median $S)"
echo "bench_slurm: slurm / local = $(awk -v s="$S" -v l="$L" 'BEGIN {printf "%.2f", s / l}') (target <= 1.3); $n output files compared, $d differ"
[ "$d" = 0 ]
