# Object ingestion: object folders -> object database.
#   make -f pipelines/ingest.mk OBJECTS=dir DB=file [WORK=dir] [BIN=dir] [CHUNK=n] -jN
# The objects are cut into chunks of CHUNK (default: one chunk per core, at most 32
# objects each); a chunk's recipe runs sfm-template once over its objects, then
# mesh-and-flatten once over those whose template changed, writing them in one transaction.
# Each tool runs with its share of the cores (THREADS, default cores / N). Incremental: a
# second run does nothing; a new or changed object folder (its manifest or any file in it)
# redoes its chunk, where sfm-template skips the objects whose contents and options are
# unchanged and mesh-and-flatten the templates already in the database. An object that fails
# does not stop the others: the recognition index is brought up to date over every object
# that went in, then the failures are listed and make exits non-zero.
# CLUSTER=slurm (default: local) runs the chunks' templates (sfm-template) as a SLURM job array,
# each task writing only its objects' WORK/<name>/, then one writer job puts them into the
# database, prunes and indexes (the only job writing the database); SLURM_FLAGS= passed to
# sbatch, NO_WAIT=1 not waiting for them (pipelines/slurm.mk).

PIPELINES := $(dir $(lastword $(MAKEFILE_LIST)))
# The tools, unless BIN= is given: installed pipelines have a bin.mk beside them (written at
# installation) naming the tools installed with them, else those on PATH; the source tree's
# pipelines have none and take the build folder's.
-include $(PIPELINES)bin.mk
BIN ?= $(abspath $(PIPELINES)../build/bin)
ifndef OBJECTS
$(error set OBJECTS=<folder of object folders>)
endif
ifndef DB
$(error set DB=<object database file>)
endif
WORK ?= $(basename $(DB))_work
INDEX ?= $(DB).rindex
SFM_FLAGS ?=
MESH_FLAGS ?=
INDEX_FLAGS ?=
include $(PIPELINES)chunks.mk

# Object folders (those with an object.json) whose names are not object names ([a-z0-9_-]+,
# which make can hold) are refused, named at the end of every run; the others go on.
object_name_re := ^[a-z0-9_-]+$$
object_folders = cd '$(OBJECTS)' 2>/dev/null && \
  for f in */object.json; do [ -e "$$f" ] && printf '%s\n' "$${f%/object.json}"; done
NAMES := $(sort $(shell $(object_folders) | LC_ALL=C grep -E '$(object_name_re)'))
CHUNK ?= $(call auto_chunk,$(words $(NAMES)))
STATE := $(WORK)/.chunks
INDEXED := $(WORK)/.indexed
PRUNED := $(WORK)/.pruned

# A database deleted or replaced since the last run: everything must go in again.
ifeq ($(wildcard $(DB)),)
$(shell rm -rf $(STATE) $(INDEXED) $(PRUNED) $(NAMES:%=$(WORK)/%/.ingested))
endif

REFUSED := $(filter-out 0,$(shell ($(object_folders)) | LC_ALL=C grep -cvE '$(object_name_re)'))

# The batch: the chunks, the pruning and the index, here (make -j) or as SLURM jobs.
BATCH := $(call batch_target,$(if $(NAMES),$(INDEXED)))

.PHONY: all refused
all: $(BATCH) $(if $(REFUSED),refused)

# Named on every run (a second run has nothing else to say), after the others went in.
refused: $(BATCH)
	@($(object_folders)) | LC_ALL=C grep -vE '$(object_name_re)' | while IFS= read -r f; do \
	  echo "ingest.mk: error: $(OBJECTS)/$$f: not an object name (expected [a-z0-9_-]+, the name of its object); rename the folder" >&2; done; \
	echo "ingest.mk: $(REFUSED) object folder(s) refused, listed above; the others are in" >&2; exit 1

# Every file of an object folder is an input of its chunk.
object_inputs = $(OBJECTS)/$(1)/object.json $(wildcard $(OBJECTS)/$(1)/*)

# Recipe part: the templates of chunk $(1) (objects $(2)) newer than their stamp, or without
# one, into the database in one transaction; mesh-and-flatten stamps each object it committed,
# and a failure sets rc=1.
mesh_new_templates = todo=$$(for n in $(2); do t=$(WORK)/$$n/template.json; \
    [ -f $$t ] && ! [ $(WORK)/$$n/.ingested -nt $$t ] && echo $(WORK)/$$n; done); \
  if [ -n "$$todo" ]; then \
    mesh="$(BIN)/mesh-and-flatten -q -j $(THREADS) $(MESH_FLAGS) --db $(DB) --stamp .ingested"; \
    echo "$$mesh" $$todo; $$mesh $$todo 2>>$(STATE)/$(1).err || rc=1; \
  fi

define chunk_rule
$(STATE)/$(1).done: $(foreach n,$(2),$(call object_inputs,$(n)))
	@mkdir -p $(STATE) && rm -f $(STATE)/$(1).failed $(STATE)/$(1).err
	@echo "ingest.mk: chunk $(1): $(words $(2)) object(s)"
	@rc=0; sfm="$(BIN)/sfm-template -q -j $$(THREADS) $(SFM_FLAGS) --work $(WORK) $(2:%=$(OBJECTS)/%)"; \
	echo "$$$$sfm"; $$$$sfm 2>>$(STATE)/$(1).err || rc=1; \
	$$(call mesh_new_templates,$(1),$(2)); \
	$$(call finish_chunk,$(STATE)/$(1))
endef
# CLUSTER=slurm: a chunk in two parts, with the same prerequisites (so the same chunks are
# redone as locally). The array task of a chunk (slurm-templates-<chunk>) runs its
# sfm-template, which writes only WORK/<name>/ of its objects, its errors into the
# submission's <chunk>.err and its exit status into <chunk>.templated (none: the task did not
# complete, e.g. cancelled). The writer job, after the array, makes the index as locally, the
# chunk's recipe there being the second part: mesh-and-flatten over the chunk's templates newer
# than their stamp, in one transaction, when its task completed; the chunk fails when its task
# did not complete or any of its tools failed. A state folder of the submission, not STATE,
# since a make starting without the database clears STATE.
ifeq ($(CLUSTER),slurm)
define slurm_chunk_rule
.PHONY: slurm-templates-$(1)
slurm-templates-$(1):
	@rm -f $(SLURM_SUB)/$(1).err $(SLURM_SUB)/$(1).templated
	@echo "ingest.mk: chunk $(1): $(words $(2)) object(s): templates"
	@rc=0; sfm="$(BIN)/sfm-template -q -j $$(THREADS) $(SFM_FLAGS) --work $(WORK) $(2:%=$(OBJECTS)/%)"; \
	echo "$$$$sfm"; $$$$sfm 2>>$(SLURM_SUB)/$(1).err || rc=1; \
	cat $(SLURM_SUB)/$(1).err >&2; echo $$$$rc >$(SLURM_SUB)/$(1).templated; exit $$$$rc

$(STATE)/$(1).done: $(foreach n,$(2),$(call object_inputs,$(n)))
	@mkdir -p $(STATE) && rm -f $(STATE)/$(1).failed $(STATE)/$(1).err
	@echo "ingest.mk: chunk $(1): $(words $(2)) object(s): into the database"
	@rc=0; s=$(SLURM_SUB)/$(1); \
	if [ ! -f $$$$s.templated ]; then rc=1; \
	  echo "ingest.mk: error: chunk $(1): its templates task did not complete (log: $(SLURM_SUB)/chunk-$$$$(grep -nxF '$(1)' $(SLURM_SUB)/chunks | cut -d: -f1).log)" >>$(STATE)/$(1).err; \
	else \
	  cat $$$$s.err >>$(STATE)/$(1).err 2>/dev/null; [ "$$$$(cat $$$$s.templated)" = 0 ] || rc=1; \
	  $$(call mesh_new_templates,$(1),$(2)); \
	fi; \
	$$(call finish_chunk,$(STATE)/$(1))
endef

# The writer job: the chunks into the database, the pruning and the index (the local targets,
# in a make of their own), then the report of this submission's failed chunks.
.PHONY: slurm-writer
slurm-writer:
	@rc=0; $(if $(NAMES),$(slurm_run) SLURM_ARRAY=$(SLURM_ARRAY) $(INDEXED) || rc=$$?;) \
	SLURM_PIPELINE_NAME=ingest.mk SLURM_WRITER_RC=$$rc SLURM_WRITER_LOG=$(SLURM_SUB)/writer.log \
	  python3 $(SLURM_PIPELINES)slurm_summary.py $(SLURM_SUB) $(STATE) - "$(SLURM_ARRAY)" \
	  "$(words $(NAMES)) object(s) in $(words $(CHUNK_NAMES)) chunk(s) of up to $(CHUNK) into $(DB), index $(INDEX)"
endif

CHUNK_NAMES := $(call chunk_names_of,$(NAMES))
ifeq ($(CLUSTER),slurm)
SLURM_PIPELINE := $(lastword $(filter %ingest.mk,$(MAKEFILE_LIST)))
SLURM_OUT := $(WORK)
SLURM_VARS := OBJECTS DB WORK BIN INDEX CHUNK SFM_FLAGS MESH_FLAGS INDEX_FLAGS
SLURM_TASK := slurm-templates-%
SLURM_LAST := slurm-writer
SLURM_LAST_NAME := writer
include $(PIPELINES)slurm.mk
$(call define_chunks,$(NAMES),slurm_chunk_rule)
else
$(call define_chunks,$(NAMES),chunk_rule)
endif

# Objects whose folder was deleted leave the database (the folder of folders changes when one
# goes), after the ingestion so the database exists, and only when every chunk went in: a
# run that failed removes nothing.
$(PRUNED): $(OBJECTS) $(CHUNK_NAMES:%=$(STATE)/%.done)
	@if ls $(CHUNK_NAMES:%=$(STATE)/%.failed) >/dev/null 2>&1; then \
	  echo "ingest.mk: some objects failed; nothing pruned" >&2; \
	elif [ -f $(DB) ]; then echo "$(BIN)/objectdb -q --db $(DB) prune $(OBJECTS)"; \
	  $(BIN)/objectdb -q --db $(DB) prune $(OBJECTS) && touch $@; fi

# The recognition index, after every chunk, failed ones included: new and replaced objects
# are added on the current vocabulary tree (trained when there is none yet), removed ones
# dropped, and the index file rewritten; retraining is 'index-vocab --rebuild'. Then the
# failures of this run, if any, are listed, and make fails.
$(INDEXED): $(CHUNK_NAMES:%=$(STATE)/%.done) $(PRUNED)
	@if [ -f $(DB) ]; then \
	  echo "$(BIN)/index-vocab $(INDEX_FLAGS) --db $(DB) --index $(INDEX) --add"; \
	  $(BIN)/index-vocab $(INDEX_FLAGS) --db $(DB) --index $(INDEX) --add || exit 1; \
	else echo "ingest.mk: no object went into $(DB)" >&2; fi
	@touch $@
	@$(call report_failures,$(CHUNK_NAMES:%=$(STATE)/%.failed),ingest.mk)
