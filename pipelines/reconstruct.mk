# Batch reconstruction: a folder of photos -> one result folder per photo.
#   make -f pipelines/reconstruct.mk IMAGES=dir DB=file OUT=dir [BIN=dir] -jN
# recognize -> detect-warp -> reconstruct for every photo, incrementally: a photo whose
# outputs are newer than the photo, its camera file and the database is skipped. Then
# OUT/summary.json gathers counts and timings. With -k, a photo that fails does not stop
# the others (its error is printed, and it is listed under "failed" in the summary).

PIPELINES := $(dir $(lastword $(MAKEFILE_LIST)))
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
RECOGNIZE_FLAGS ?=
DETECT_FLAGS ?=
RECONSTRUCT_FLAGS ?=

EXTENSIONS := jpg jpeg png JPG JPEG PNG tif tiff
PHOTOS := $(foreach e,$(EXTENSIONS),$(wildcard $(IMAGES)/*.$(e)))
STEMS := $(sort $(basename $(notdir $(PHOTOS))))
RESULTS := $(STEMS:%=$(OUT)/%/result.json)
# Named explicitly so they are not intermediate files: a deleted step output is redone.
STEPS := $(STEMS:%=$(OUT)/%/hypotheses.json) $(STEMS:%=$(OUT)/%/warps/.done)

.PHONY: all
.DELETE_ON_ERROR:
.SECONDEXPANSION:

all: $(OUT)/summary.json
$(OUT)/summary.json: | $(STEPS)

# The camera files that apply to a photo (BRIEF §3) are inputs too.
CAMERAS = $$(wildcard $(IMAGES)/$$*.camera.yml $(IMAGES)/camera.yml)

define recognize_rule
$(OUT)/%/hypotheses.json: $(IMAGES)/%.$(1) $(CAMERAS) $(DB)
	$(BIN)/recognize -q $(RECOGNIZE_FLAGS) --db $(DB) -o $(OUT) $$<
endef
$(foreach e,$(EXTENSIONS),$(eval $(call recognize_rule,$(e))))

$(OUT)/%/warps/.done: $(OUT)/%/hypotheses.json
	$(BIN)/detect-warp -q $(DETECT_FLAGS) --db $(DB) $(OUT)/$*
	@touch $@

$(OUT)/%/result.json: $(OUT)/%/warps/.done
	$(BIN)/reconstruct -q $(RECONSTRUCT_FLAGS) --db $(DB) --force $(OUT)/$*

$(OUT)/summary.json: $(RESULTS)
	$(BIN)/reconstruct --summarize $(OUT) $(STEMS:%=--photo %)

.PRECIOUS: $(OUT)/%/hypotheses.json $(OUT)/%/warps/.done
