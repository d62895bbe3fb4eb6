# defrecon: the two commands that do everything on a fresh Debian 12 machine are
#   make demo   (install what is missing, build, run the pipelines on sample_data/)
#   make test   (install what is missing, build, run the whole test suite)

BUILD_DIR ?= build
BUILD_TYPE ?= Release
# WERROR=ON|OFF sets warnings-as-errors; unset keeps what the build folder has (no rebuild).
WERROR ?=
CMAKE_FLAGS := $(if $(WERROR),-DDEFRECON_WERROR=$(WERROR))
JOBS ?= 2
PREFIX ?= /usr/local
BIN := $(abspath $(BUILD_DIR))/bin
DEMO_OUT ?= demo_out

# npm installs three.js for the batch report at build time (lib/report/web): Debian's npm (with
# its nodejs) only where there is no npm, as a Node.js from elsewhere brings its own. chromium:
# the report's browser test (tests/report_tool_test.cc).
NPM_PACKAGE := $(if $(shell command -v npm 2>/dev/null),,npm)
# Debian 12 packages the project builds, tests and runs with.
DEB_PACKAGES := build-essential cmake pkg-config \
  libopencv-dev libopencv-contrib-dev libeigen3-dev libceres-dev libcgal-dev libssl-dev \
  libflann-dev libsqlite3-dev sqlite3 libtbb-dev nlohmann-json3-dev libcli11-dev \
  libjpeg62-turbo-dev libpng-dev libtiff-dev \
  libgtest-dev colmap opencv-doc python3-skimage time help2man lintian chromium $(NPM_PACKAGE)
# Only for make fuzz (clang with libFuzzer, ~300 MB): not installed by deps.
FUZZ_PACKAGES := clang libclang-rt-14-dev

.PHONY: all deps fuzz-deps build test test-sanitize fuzz demo eval eval-models calibrate-confidence eval-confidence eval-hard install package bench bench-slurm format clean

all: build

# $(call install_packages,LIST): the Debian packages of LIST that are missing, installed as
# root, else the apt-get line to run.
define install_packages
	@missing=$$(for p in $(1); do \
	    dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q '^install ok installed' || echo $$p; \
	  done); \
	if [ -z "$$missing" ]; then echo "deps: all Debian packages present"; \
	elif [ "$$(id -u)" = 0 ]; then \
	  echo "deps: installing $$missing"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing; \
	else \
	  echo "deps: missing packages; run as root:"; \
	  echo "  apt-get update && apt-get install -y --no-install-recommends $$missing"; exit 1; \
	fi
endef

deps:
	$(call install_packages,$(DEB_PACKAGES))

fuzz-deps:
	$(call install_packages,$(FUZZ_PACKAGES))

$(BUILD_DIR)/CMakeCache.txt:
	cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=$(BUILD_TYPE) $(CMAKE_FLAGS)

build: deps $(BUILD_DIR)/CMakeCache.txt
	cmake -S . -B $(BUILD_DIR) $(CMAKE_FLAGS) > /dev/null
	cmake --build $(BUILD_DIR) -j$(JOBS)

test: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j$(JOBS)

# The suite built with AddressSanitizer and UndefinedBehaviorSanitizer, in its own folder; the
# orchestration tests (kill -9 and resume, SLURM: about 9 of the 22 minutes of sanitized test
# time at ab6dc0e) only in the plain suite, where they test the same processes.
SANITIZE_DIR ?= build-sanitize
test-sanitize: deps
	cmake -S . -B $(SANITIZE_DIR) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDEFRECON_SANITIZE=ON $(CMAKE_FLAGS)
	cmake --build $(SANITIZE_DIR) -j$(JOBS)
	cd $(SANITIZE_DIR) && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
	  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ctest --output-on-failure -j$(JOBS) \
	  -LE orchestration

# Coverage-guided fuzzing of every reader of a file format (fuzz/: libFuzzer with AddressSanitizer
# and UndefinedBehaviorSanitizer, built by clang in build-fuzz/): the seeds come from
# sample_data/ and the tools' own outputs (fuzz/make_seeds.sh, with the tools of build/), then
# each target runs FUZZ_SECONDS on one core under nice, one after the other, its corpus kept in
# build-fuzz/corpus/<target>/ for the next run. Fails if any finds an exception other than
# defrecon::Error, a crash, a sanitizer report, a hang over 10 s or 2 GB of memory; the input
# goes to build-fuzz/findings/<target>/, the log beside it.
FUZZ_DIR ?= build-fuzz
FUZZ_SECONDS ?= 600
FUZZ_TARGETS := $(patsubst fuzz/fuzz_%.cc,%,$(filter-out fuzz/fuzz_target.cc,$(wildcard fuzz/fuzz_*.cc)))
fuzz: build fuzz-deps
	CC=clang CXX=clang++ cmake -S . -B $(FUZZ_DIR) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDEFRECON_FUZZ=ON
	cmake --build $(FUZZ_DIR) --target fuzzers -j$(JOBS)
	JOBS=$(JOBS) fuzz/make_seeds.sh $(BIN) $(FUZZ_DIR)/seeds
	@failed=; for t in $(FUZZ_TARGETS); do \
	  mkdir -p $(FUZZ_DIR)/corpus/$$t $(FUZZ_DIR)/findings/$$t; \
	  dict=$(FUZZ_DIR)/seeds/$$t.dict; log=$(FUZZ_DIR)/findings/$$t.log; \
	  echo "fuzz: $$t, $(FUZZ_SECONDS) s"; \
	  nice -n 10 $(FUZZ_DIR)/fuzz/fuzz_$$t $(FUZZ_DIR)/corpus/$$t $(FUZZ_DIR)/seeds/$$t \
	    $$([ -f $$dict ] && echo -dict=$$dict) -max_len=1048576 -timeout=10 -rss_limit_mb=2048 \
	    -max_total_time=$(FUZZ_SECONDS) -print_final_stats=1 \
	    -artifact_prefix=$(FUZZ_DIR)/findings/$$t/ > $$log 2>&1 || failed="$$failed $$t"; \
	  grep -E '^#[0-9]+.*DONE|SUMMARY' $$log | tail -n 1; \
	done; \
	if [ -n "$$failed" ]; then \
	  echo "fuzz: findings in:$$failed (inputs in $(FUZZ_DIR)/findings/<target>/, logs beside)"; exit 1; \
	fi; echo "fuzz: no findings in $(words $(FUZZ_TARGETS)) targets"

demo: build
	@rm -rf $(DEMO_OUT)
	$(MAKE) --no-print-directory -f pipelines/ingest.mk OBJECTS=sample_data/objects \
	  DB=$(DEMO_OUT)/objects.db WORK=$(DEMO_OUT)/work BIN=$(BIN) -j$(JOBS)
	$(BIN)/objectdb --db $(DEMO_OUT)/objects.db list
	$(MAKE) --no-print-directory -f pipelines/reconstruct.mk IMAGES=sample_data/real \
	  DB=$(DEMO_OUT)/objects.db OUT=$(DEMO_OUT)/out BIN=$(BIN) -j$(JOBS)
	@echo
	@echo "demo: object database   $(DEMO_OUT)/objects.db  ($(BIN)/objectdb --db $(DEMO_OUT)/objects.db list)"
	@echo "demo: results per photo $(DEMO_OUT)/out/<stem>/result.json, <name>.ply, overlay.png"
	@echo "demo: batch summary     $(DEMO_OUT)/out/summary.json"
	@echo "demo: batch report      $(DEMO_OUT)/out/report/index.html (open it in a browser)"
	@echo "demo: measured accuracy on the synthetic evaluation set: make eval"

# The fixed synthetic evaluation set (sample_data/eval): ingest, reconstruct, compare with
# the ground truth.
EVAL_OUT ?= eval_out
eval: build
	$(MAKE) --no-print-directory -f pipelines/ingest.mk OBJECTS=sample_data/eval/objects \
	  DB=$(EVAL_OUT)/objects.db WORK=$(EVAL_OUT)/work BIN=$(BIN) -j$(JOBS)
	$(MAKE) --no-print-directory -f pipelines/reconstruct.mk IMAGES=sample_data/eval/images \
	  DB=$(EVAL_OUT)/objects.db OUT=$(EVAL_OUT)/out BIN=$(BIN) -j$(JOBS)
	$(BIN)/evaluate $(EVAL_OUT)/out sample_data/eval/gt --write-json $(EVAL_OUT)/evaluation.json

# The deformation models against the isometric one on the photos made for them (after eval).
eval-models: eval
	bench/eval_models.sh $(EVAL_OUT) $(BIN)

# The confidence model (lib/reconstruction/confidence.h): fitted on synth-scene sets of the
# calibration seeds (bench/calibrate_confidence.sh rewrites confidence_model.json; rebuild
# after), measured on a held-out seed never used in fitting.
CONFIDENCE_OUT ?= confidence_out
HELDOUT_SEED ?= 9001
HELDOUT_PHOTOS ?= 100
calibrate-confidence: build
	bench/calibrate_confidence.sh $(CONFIDENCE_OUT) $(BIN)
eval-confidence: build
	bench/confidence_set.sh $(CONFIDENCE_OUT)/heldout-$(HELDOUT_SEED) $(BIN) $(HELDOUT_SEED) \
	  $(HELDOUT_PHOTOS) | sed -n '/^detection/p;/^confidence/,$$p'

# The hard cases of issue 17 (bends to 180 degrees, low-texture and hidden sheets) on a random
# synth-scene set, broken down by what makes them hard (bench/hard_set.sh); HARD_CUSHIONS=N
# makes N of its 7 database objects non-developable cushions.
HARD_OUT ?= hard_out
HARD_SEED ?= 9301
HARD_PHOTOS ?= 100
HARD_CUSHIONS ?= 0
eval-hard: build
	NON_DEVELOPABLE=$(HARD_CUSHIONS) bench/hard_set.sh $(HARD_OUT)/seed-$(HARD_SEED) $(BIN) \
	  $(HARD_SEED) $(HARD_PHOTOS)

bench: build
	cmake --build $(BUILD_DIR) -j$(JOBS) --target benchmarks
	@for b in $(BUILD_DIR)/bench/bench_*; do [ -x $$b ] && $$b; done
	bench/bench_scale.sh $(BUILD_DIR)

# The cluster's overhead on the evaluation batch (root: starts a single-node SLURM cluster).
bench-slurm: build
	bench/bench_slurm.sh $(BUILD_DIR)

install: build
	cmake --install $(BUILD_DIR) --prefix $(PREFIX)

# The Debian package (CPack): $(BUILD_DIR)/defrecon_<version>_<arch>.deb, installed into /usr
# with the tools, pipelines, schemas and man pages, depending on the Debian packages it needs.
package: build
	cmake --build $(BUILD_DIR) --target package -j$(JOBS)
	@if command -v lintian >/dev/null; then lintian $(BUILD_DIR)/defrecon_*.deb; fi
	@echo "package: $$(ls $(BUILD_DIR)/defrecon_*.deb); install with apt-get install ./<file>"

format:
	find lib tools tests bench -name '*.h' -o -name '*.cc' | xargs clang-format -i

clean:
	rm -rf $(BUILD_DIR) $(DEMO_OUT) $(EVAL_OUT)
