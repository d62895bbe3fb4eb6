# Batch reconstruction: a folder of photos -> one result folder per photo.
#   make -f pipelines/reconstruct.mk IMAGES=dir DB=file OUT=dir [BIN=dir] [CHUNK=n] -jN
# The photos are cut into chunks of CHUNK (default: one chunk per core, at most 32
# photos each); each chunk is one target whose recipe runs recognize, detect-warp and
# reconstruct once over all its photos, so process start-up, index and object loading are paid
# per chunk, not per photo. Each tool runs with its share of the cores (THREADS, default
# cores / N). Incremental: a chunk whose photos, camera files, database and index are older
# than its last complete run is skipped; inside a chunk, each tool skips the photos whose
# outputs are newer than their inputs. A photo that fails does not stop the others: its error
# is printed, the other chunks and photos go on, OUT/summary.json lists it under "failed",
# and make exits non-zero at the end.
# At the end, after OUT/summary.json, the HTML report of the batch OUT/report/index.html (tools/
# report: photos, objects in 3D, failures, plots; opens from disk), written again whenever the
# summary is; REPORT=0 skips it, REPORT_FLAGS= goes to the tool (e.g. --evaluation FILE).
# CLUSTER=slurm (default: local) runs the chunks as a SLURM job array and the summary as a last
# job, SLURM_FLAGS= passed to sbatch, NO_WAIT=1 not waiting for them (pipelines/slurm.mk); there
# the report is not written by the jobs: run the target 'report' (same variables) after them.

PIPELINES := $(dir $(lastword $(MAKEFILE_LIST)))
# The tools, unless BIN= is given: installed pipelines have a bin.mk beside them (written at
# installation) naming the tools installed with them, else those on PATH; the source tree's
# pipelines have none and take the build folder's.
-include $(PIPELINES)bin.mk
BIN ?= $(abspath $(PIPELINES)../build/bin)
ifndef IMAGES
$(error set IMAGES=<folder of photos>)
endif
ifndef DB
$(error set DB=<object database file>)
endif
ifndef OUT
$(error set OUT=<output folder>)
endif
INDEX ?= $(DB).rindex
RECOGNIZE_FLAGS ?=
DETECT_FLAGS ?=
RECONSTRUCT_FLAGS ?=
REPORT ?= 1
REPORT_FLAGS ?=
include $(PIPELINES)chunks.mk

PHOTO_PATTERNS := *.jpg *.jpeg *.png *.JPG *.JPEG *.PNG *.tif *.tiff *.TIF *.TIFF
# Photos whose names make cannot hold (a space, ':', '$'...) and photos sharing a stem
# (p.jpg, p.png: one OUT/p/) are refused, named at the end; the others go on.
NAMED := $(sort $(call names_of,$(IMAGES),$(PHOTO_PATTERNS)))
SAME_STEM := $(call same_stems,$(NAMED))
PHOTOS := $(addprefix $(IMAGES)/,$(filter-out $(SAME_STEM),$(NAMED)))
STEMS := $(sort $(basename $(notdir $(PHOTOS))))
$(foreach p,$(PHOTOS),$(eval PHOTO_$(basename $(notdir $(p))) := $(p)))
CHUNK ?= $(call auto_chunk,$(words $(STEMS)))
STATE := $(OUT)/.chunks

UNNAMEABLE := $(filter-out 0,$(shell $(call unnameable,$(IMAGES),$(PHOTO_PATTERNS)) | wc -l))

# The batch: the chunks, the summary and the report, here (make -j) or as SLURM jobs.
BATCH := $(call batch_target,batch-end)

.PHONY: all refused batch-end report
all: $(BATCH) $(if $(SAME_STEM)$(UNNAMEABLE),refused)

# Named on every run (a second run has nothing else to say), after the others are done.
refused: $(BATCH)
	@for f in $(SAME_STEM); do \
	  echo "reconstruct.mk: error: $(IMAGES)/$$f: another photo has the stem '$${f%.*}' (their results would share $(OUT)/$${f%.*}/); rename one" >&2; done; \
	$(call unnameable,$(IMAGES),$(PHOTO_PATTERNS)) | while IFS= read -r f; do \
	  echo "reconstruct.mk: error: $(IMAGES)/$$f: a name make cannot hold (use letters, digits, '.', '_', '+', '-'); rename it" >&2; done; \
	echo "reconstruct.mk: photos refused, listed above; the others are done" >&2; exit 1

# The camera files that apply to a photo (<stem>.camera.yml, camera.yml) are inputs too; a
# photo without a result forces its chunk (a deleted result is redone).
photo_inputs = $(PHOTO_$(1)) $(wildcard $(IMAGES)/$(1).camera.yml) \
  $(if $(wildcard $(OUT)/$(1)/result.json),,FORCE)

define chunk_rule
$(STATE)/$(1).done: $(foreach s,$(2),$(call photo_inputs,$(s))) $(wildcard $(IMAGES)/camera.yml) \
    $(DB) $(wildcard $(INDEX))
	@mkdir -p $(STATE) && rm -f $(STATE)/$(1).failed $(STATE)/$(1).err
	@echo "reconstruct.mk: chunk $(1): $(words $(2)) photo(s)"
	@rc=0; \
	$(BIN)/recognize -q -j $$(THREADS) $(RECOGNIZE_FLAGS) --db $(DB) --index $(INDEX) -o $(OUT) \
	  $(foreach s,$(2),$(PHOTO_$(s))) 2>>$(STATE)/$(1).err || rc=1; \
	$(BIN)/detect-warp -q -j $$(THREADS) $(DETECT_FLAGS) --db $(DB) $(2:%=$(OUT)/%) \
	  2>>$(STATE)/$(1).err || rc=1; \
	$(BIN)/reconstruct -q -j $$(THREADS) $(RECONSTRUCT_FLAGS) --db $(DB) $(2:%=$(OUT)/%) \
	  2>>$(STATE)/$(1).err || rc=1; \
	$$(call finish_chunk,$(STATE)/$(1))
endef
CHUNK_NAMES := $(call chunk_names_of,$(STEMS))
$(call define_chunks,$(STEMS),chunk_rule)

$(OUT)/summary.json: $(CHUNK_NAMES:%=$(STATE)/%.done)
	@$(BIN)/reconstruct -q --summarize $(OUT) $(STEMS:%=--photo %) || true
	@echo "reconstruct.mk: $(words $(STEMS)) photo(s) in $(words $(CHUNK_NAMES)) chunk(s) of up to $(CHUNK); summary in $@"

# The report shows the failed photos too, so it comes before the failures end the run.
report_command = $(BIN)/report -q --db $(DB) $(REPORT_FLAGS) $(OUT) && \
  echo "reconstruct.mk: report in $(OUT)/report/index.html (open it in a browser)"
$(OUT)/report/index.html: $(OUT)/summary.json
	@$(report_command)

batch-end: $(OUT)/summary.json $(if $(filter 0,$(REPORT)),,$(OUT)/report/index.html)
	@$(call report_failures,$(CHUNK_NAMES:%=$(STATE)/%.failed),reconstruct.mk)

# The report of what OUT holds now, written again: after a CLUSTER=slurm batch, whose jobs
# do not write it.
report:
	@$(report_command)

.PHONY: FORCE
FORCE:

ifeq ($(CLUSTER),slurm)
SLURM_PIPELINE := $(lastword $(filter %reconstruct.mk,$(MAKEFILE_LIST)))
include $(PIPELINES)slurm.mk
endif
