# Shared by ingest.mk and reconstruct.mk: items (photos, objects) cut into chunks, the unit of
# work of one tool process, of one 'make -j' job and of one cluster task.

CORES := $(shell nproc 2>/dev/null || echo 1)
# make hands -jN to recipes only (not to the parse), so these expand inside recipes: each
# tool gets cores / N threads, and OpenCV's pool the same (tools/common/tool_main.cc).
JOBS = $(or $(patsubst -j%,%,$(filter -j%,$(MAKEFLAGS))),1)
THREADS ?= $$(( $(CORES) / $(JOBS) > 0 ? $(CORES) / $(JOBS) : 1 ))

# Default chunk size for n items: one chunk per core, and at most 32 items, so a failure or
# a re-run costs little. Each chunk pays its processes' start-up once, so more chunks than
# cores cost more than they balance (README, batch throughput).
auto_chunk = $(shell n=$(1); c=$$(( (n + $(CORES) - 1) / $(CORES) )); \
  [ $$c -lt 1 ] && c=1; [ $$c -gt 32 ] && c=32; echo $$c)
# Chunks as "first-last" item positions (1-based), from one shell call.
chunk_ids = $(if $(filter-out 0,$(1)),$(join $(shell seq 1 $(2) $(1)),$(addprefix -,$(shell \
  seq $(2) $(2) $$(( $(1) + $(2) - 1 ))))))
# The items of chunk $(1) in the list $(2), and the chunk's name: its first and last items,
# so that state files follow the chunk's contents, not only its position.
chunk_items = $(wordlist $(firstword $(subst -, ,$(1))),$(lastword $(subst -, ,$(1))),$(2))
chunk_name = $(firstword $(call chunk_items,$(1),$(2)))..$(lastword $(call chunk_items,$(1),$(2)))

# The list $(1) in chunks of CHUNK: their names, and one rule per chunk from the template
# $(2), called with the chunk's name and its items.
chunk_names_of = $(foreach c,$(call chunk_ids,$(words $(1)),$(CHUNK)),$(call chunk_name,$(c),$(1)))
define_chunks = $(foreach c,$(call chunk_ids,$(words $(1)),$(CHUNK)),\
  $(eval $(call $(2),$(call chunk_name,$(c),$(1)),$(call chunk_items,$(c),$(1)))))

# Where the batch runs: CLUSTER=slurm as SLURM jobs (pipelines/slurm.mk, target slurm-batch),
# else here with make -j, the local target $(1). A CLUSTER of some other meaning in the
# environment is not ours: local.
CLUSTER ?= local
ifneq ($(CLUSTER),slurm)
ifneq ($(CLUSTER),local)
ifneq ($(origin CLUSTER),environment)
$(error CLUSTER=$(CLUSTER): expected local or slurm)
endif
endif
endif
batch_target = $(if $(filter slurm,$(CLUSTER)),slurm-batch,$(1))

# End of a chunk's recipe, after its tools set rc (0: all items succeeded): a complete chunk
# is stamped done; a failed one keeps its errors in <chunk>.failed, and the recipe still
# succeeds, so the later steps (index, summary) run over what did work; 'report_failures'
# makes the pipeline fail at the very end.
finish_chunk = cat $(1).err >&2; \
  if [ $$rc = 0 ]; then rm -f $(1).err; touch $(1).done; \
  else grep -h 'error:' $(1).err > $(1).failed || echo "$(1): failed" > $(1).failed; fi

# Names make can hold, and tools take as stems: letters, digits, '.', '_', '+', '-'. Files of
# folder $(1) matching the shell patterns $(2): those with such names ('names_of', at parse
# time), and a shell command printing the others exactly ('unnameable', for recipes).
safe_name_re := ^[A-Za-z0-9._+-]+$$
names_in = cd '$(1)' 2>/dev/null && for f in $(2); do [ -e "$$f" ] && printf '%s\n' "$$f"; done
names_of = $(shell $(call names_in,$(1),$(2)) | LC_ALL=C grep -E '$(safe_name_re)')
unnameable = ($(call names_in,$(1),$(2))) | LC_ALL=C grep -vE '$(safe_name_re)'
# Words of $(1) whose stems (basenames) occur more than once.
same_stems = $(foreach s,$(shell printf '%s\n' $(basename $(1)) | sort | uniq -d),$(filter $(s).%,$(1)))

# The failures of the chunks $(1) (their <chunk>.failed files), then exit 1; nothing when none.
report_failures = failed=$$(cat $(1) 2>/dev/null); \
  if [ -n "$$failed" ]; then \
    echo "$$failed" >&2; \
    echo "$(2): errors in $$(ls $(1) 2>/dev/null | wc -l) chunk(s), listed above" >&2; \
    exit 1; \
  fi
