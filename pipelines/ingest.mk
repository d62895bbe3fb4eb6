# Object ingestion: object folders -> object database.
#   make -f pipelines/ingest.mk OBJECTS=dir DB=file [WORK=dir] [BIN=dir] -jN
# Incremental: a second run does nothing; a new or changed object folder (its manifest or
# any file in it) is the only thing redone. sfm-template itself skips an object whose
# contents and options are unchanged, so a touched but unchanged photo costs a hash only.

PIPELINES := $(dir $(lastword $(MAKEFILE_LIST)))
BIN ?= $(abspath $(PIPELINES)../build/bin)
ifndef OBJECTS
$(error set OBJECTS=<folder of object folders>)
endif
ifndef DB
$(error set DB=<object database file>)
endif
WORK ?= $(basename $(DB))_work
SFM_FLAGS ?=
MESH_FLAGS ?=
INDEX_FLAGS ?=

NAMES := $(patsubst $(OBJECTS)/%/object.json,%,$(wildcard $(OBJECTS)/*/object.json))
INGESTED := $(NAMES:%=$(WORK)/%/.ingested)
INDEXED := $(WORK)/.indexed

# A database deleted or replaced since the last run: everything must go in again.
ifeq ($(wildcard $(DB)),)
$(shell rm -f $(INGESTED) $(INDEXED) $(WORK)/.pruned)
endif

.PHONY: all
.DELETE_ON_ERROR:
.SECONDEXPANSION:

all: $(INGESTED) $(if $(NAMES),$(INDEXED))

# Every file of the object folder is an input; the stamp records that sfm-template saw them.
$(WORK)/%/.checked: $(OBJECTS)/%/object.json $$(wildcard $(OBJECTS)/%/*)
	$(BIN)/sfm-template $(SFM_FLAGS) --work $(WORK) $(OBJECTS)/$*
	@touch $@

# template.json changes only when sfm-template rebuilt the object.
$(WORK)/%/template.json: $(WORK)/%/.checked ;

$(WORK)/%/.ingested: $(WORK)/%/template.json
	$(BIN)/mesh-and-flatten $(MESH_FLAGS) --db $(DB) $(WORK)/$*
	@touch $@

# Objects whose folder was deleted leave the database (the folder of folders changes when one
# goes), after the ingestion so the database exists.
PRUNED := $(WORK)/.pruned
$(PRUNED): $(OBJECTS) $(INGESTED)
	$(BIN)/objectdb --db $(DB) prune $(OBJECTS)
	@touch $@

# The recognition index, after every object that changed: new and replaced objects are added
# on the current vocabulary tree (trained when there is none yet), removed ones dropped;
# retraining is 'index-vocab --rebuild'.
$(INDEXED): $(INGESTED) $(PRUNED)
	$(BIN)/index-vocab $(INDEX_FLAGS) --db $(DB) --add
	@touch $@

.PRECIOUS: $(WORK)/%/.checked $(WORK)/%/template.json
