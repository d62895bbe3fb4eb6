# CLUSTER=slurm for reconstruct.mk and ingest.mk: the same chunks, run by SLURM instead of
# 'make -j'. Included by the pipeline after its chunk rules (CHUNK_NAMES, STATE), with
# SLURM_PIPELINE naming it; what differs between pipelines is set before the include (defaults:
# reconstruct.mk's): SLURM_OUT (the folder of .slurm/, default OUT), SLURM_VARS (the variables
# the tasks run with), SLURM_TASK (a task's target, % its chunk), SLURM_LAST (the last job's
# goal, after the array) and SLURM_LAST_NAME (its name in messages). One submission:
#   1. the chunks that are not up to date (those a local run would redo: 'make -n --trace' on
#      their stamps) go into one job array, one task per chunk; each task runs this makefile
#      on its node for that one chunk target, i.e. the very recipe a local run runs;
#   2. the batch summary is a last job, --dependency=afterany on the array: it writes
#      OUT/summary.json (reconstruct --summarize, as locally) and adds a "cluster" part naming
#      every failed chunk with its SLURM job id, state and the tail of its log;
#   3. make waits for both (polling squeue) and fails when a chunk failed; with NO_WAIT=1 it
#      prints the job ids and the command that waits for them and collects the result.
# Everything of a submission is in OUT/.slurm/<time>-<pid>/ (OUT/.slurm/last: the latest):
# vars.mk (the variables the tasks run with), chunks (the array's chunks, one per task),
# jobs, chunk-<task>.log, summary.log, report, status. OUT, DB, the index and the tools must be
# on a filesystem shared by the nodes, at the same paths; the tasks only read the database.
SLURM_FLAGS ?=
NO_WAIT ?=
# The make the tasks run (make on the nodes' PATH).
SLURM_MAKE ?= make
# The including pipeline names itself (SLURM_PIPELINE: its file) before the include.
SLURM_SELF := $(abspath $(SLURM_PIPELINE))
SLURM_PIPELINES := $(dir $(SLURM_SELF))
SLURM_NAME := $(notdir $(SLURM_SELF))
SLURM_OUT ?= $(OUT)
SLURM_VARS ?= IMAGES DB OUT BIN INDEX CHUNK RECOGNIZE_FLAGS DETECT_FLAGS RECONSTRUCT_FLAGS
SLURM_TASK ?= $(STATE)/%.done
SLURM_LAST ?= slurm-summary
SLURM_LAST_NAME ?= summary
SLURM_DIR := $(abspath $(SLURM_OUT))/.slurm
ifndef SLURM_SUB
SLURM_SUB := $(SLURM_DIR)/$(shell date -u +%Y%m%dT%H%M%S)-$(shell echo $$PPID)
endif

define slurm_nl


endef
# The variables a task runs with, as the submitting make computed them (CHUNK included: the
# chunks' names must not depend on the node's core count). Each task runs its tools with
# the CPUs SLURM gives it (--cpus-per-task in SLURM_FLAGS, else 1), unless THREADS= is given.
define slurm_vars
# Written by pipelines/slurm.mk for the tasks of one submission.
$(subst $(slurm_nl) ,$(slurm_nl),$(foreach v,$(SLURM_VARS),override $(v) := $($(v))$(slurm_nl)))$(if $(filter command line environment,$(origin THREADS)),override THREADS := $(THREADS),override THREADS = $$$${SLURM_CPUS_PER_TASK:-1})
endef

# make on this makefile with the submission's variables, outside of this make (no jobserver).
slurm_run = env -u MAKEFLAGS -u MFLAGS -u MAKELEVEL $(SLURM_MAKE) --no-print-directory \
  -f $(SLURM_SUB)/vars.mk -f $(SLURM_SELF) CLUSTER=slurm SLURM_SUB=$(SLURM_SUB)

# What waits for this submission later (NO_WAIT=1, or an interrupted wait).
slurm_collect_command = $(SLURM_MAKE) --no-print-directory -f $$sub/vars.mk -f $(SLURM_SELF) \
  CLUSTER=slurm SLURM_SUB=$$sub slurm-collect

# Waits for the submission's jobs (squeue lists them until they end: polled every 0.2 s for
# the first 10 s, a short batch's end is seen at once, then every 1 s, then 5 s), then prints its report
# and fails unless every chunk succeeded.
define slurm_collect
sub=$(SLURM_SUB); jobs=$$(cat $$sub/jobs 2>/dev/null) || { \
  echo "$(SLURM_NAME): no SLURM submission in $$sub" >&2; exit 1; }; \
polls=0; for j in $$jobs; do \
  while [ -n "$$(squeue -h -j $$j -o %i 2>/dev/null)" ]; do \
    polls=$$((polls + 1)); if [ $$polls -lt 50 ]; then sleep 0.2; elif [ $$polls -lt 150 ]; then sleep 1; else sleep 5; fi; \
  done; \
done; \
if [ ! -f $$sub/status ]; then \
  echo "$(SLURM_NAME): the $(SLURM_LAST_NAME) job ($${jobs##* }) did not complete (cancelled?): $$sub/$(SLURM_LAST_NAME).log" >&2; \
  tail -n 20 $$sub/$(SLURM_LAST_NAME).log >&2 2>/dev/null; exit 1; \
fi; \
if [ "$$(cat $$sub/status)" = 0 ]; then cat $$sub/report; else cat $$sub/report >&2; exit 1; fi
endef

.PHONY: slurm-batch slurm-collect slurm-summary slurm-stale
# The chunks not up to date, as a local run would see them: those that 'make -n --trace' of
# this goal would update (one make over all chunks, in their order).
slurm-stale: $(CHUNK_NAMES:%=$(STATE)/%.done)
# The submission (the goal of 'all' with CLUSTER=slurm).
slurm-batch:
	$(shell mkdir -p $(SLURM_SUB))$(file >$(SLURM_SUB)/vars.mk,$(slurm_vars))
	@command -v sbatch >/dev/null || { echo "$(SLURM_NAME): CLUSTER=slurm: no sbatch on PATH" >&2; exit 1; }
	@sub=$(SLURM_SUB); mkdir -p $(STATE); \
	$(slurm_run) -n --trace slurm-stale >$$sub/stale.log 2>&1 || { \
	  echo "$(SLURM_NAME): which chunks to run: make -n failed:" >&2; tail -n 20 $$sub/stale.log >&2; exit 1; }; \
	sed -n "s/.* update target '.*\/\([^/]*\)\.done' due to: .*/\1/p" $$sub/stale.log >$$sub/chunks; \
	n=$$(wc -l <$$sub/chunks); \
	printf '#!/bin/sh\n# One chunk of %s per array task: the local recipe of that chunk.\nc=$$(sed -n "$${SLURM_ARRAY_TASK_ID}p" %s)\necho "$(SLURM_NAME): SLURM job $${SLURM_ARRAY_JOB_ID}_$${SLURM_ARRAY_TASK_ID} on $$(hostname): chunk $$c"\nexec %s $(subst %,$$c,$(SLURM_TASK))\n' \
	  $(SLURM_SELF) $$sub/chunks '$(slurm_run)' >$$sub/chunk.sh; \
	array=; dep=; \
	if [ $$n -gt 0 ]; then \
	  array=$$(sbatch --parsable $(SLURM_FLAGS) --array=1-$$n --job-name=defrecon-chunks \
	    --chdir=$(CURDIR) --output=$$sub/chunk-%a.log $$sub/chunk.sh | cut -d';' -f1); \
	  [ -n "$$array" ] || { echo "$(SLURM_NAME): sbatch of the chunks' job array failed" >&2; exit 1; }; \
	  dep=--dependency=afterany:$$array; \
	fi; \
	printf '#!/bin/sh\n# The batch %s, after the array.\nexec %s SLURM_ARRAY=%s %s\n' \
	  $(SLURM_LAST_NAME) '$(slurm_run)' "$$array" $(SLURM_LAST) >$$sub/$(SLURM_LAST_NAME).sh; \
	summary=$$(sbatch --parsable $(SLURM_FLAGS) $$dep --job-name=defrecon-$(SLURM_LAST_NAME) \
	  --chdir=$(CURDIR) --output=$$sub/$(SLURM_LAST_NAME).log $$sub/$(SLURM_LAST_NAME).sh | cut -d';' -f1); \
	[ -n "$$summary" ] || { echo "$(SLURM_NAME): sbatch of the $(SLURM_LAST_NAME) job failed" >&2; \
	  [ -n "$$array" ] && scancel $$array; exit 1; }; \
	echo $$array $$summary >$$sub/jobs; ln -sfn $(notdir $(SLURM_SUB)) $(SLURM_DIR)/last; \
	echo "$(SLURM_NAME): SLURM: $$n of $(words $(CHUNK_NAMES)) chunk(s) to run$${array:+ in job array $$array}, $(SLURM_LAST_NAME) job $$summary; logs in $$sub"; \
	if [ -n "$(NO_WAIT)" ]; then \
	  echo "$(SLURM_NAME): not waiting (NO_WAIT); to wait and collect the result:"; \
	  echo "  $(slurm_collect_command)"; exit 0; \
	fi; \
	trap 'echo "$(SLURM_NAME): interrupted; the jobs go on (scancel $$array $$summary stops them); to wait and collect the result:" >&2; \
	  echo "  $(slurm_collect_command)" >&2; exit 130' INT TERM HUP; \
	$(slurm_collect)

# Waits for a submission (SLURM_SUB=, printed by NO_WAIT=1) and reports as a waiting run would.
slurm-collect:
	@$(slurm_collect)

# The summary job: summary.json as locally, then the failed chunks of this submission (no
# stamp newer than the submission's chunk list, or errors listed) into its "cluster" part and
# the report; status 1 when any.
slurm-summary:
	@$(BIN)/reconstruct -q --summarize $(OUT) $(STEMS:%=--photo %) || true
	@python3 $(SLURM_PIPELINES)slurm_summary.py $(SLURM_SUB) $(STATE) $(OUT)/summary.json "$(SLURM_ARRAY)" \
	  "$(words $(STEMS)) photo(s) in $(words $(CHUNK_NAMES)) chunk(s) of up to $(CHUNK); summary in $(OUT)/summary.json"
