# The whole set-up: `make demo` and `make test`. Each target installs the dependencies
# (idempotently), configures and builds as needed, then runs.
BUILD_DIR ?= build
DEMO_DIR ?= demo-output
JOBS ?= $(shell nproc)

.PHONY: all deps configure build test demo bench format clean test-sanitize test-sanitize-ci fuzz

all: build

deps:
	@scripts/install-deps

$(BUILD_DIR)/build.ninja: | deps
	cmake -S . -B $(BUILD_DIR) -G Ninja -DCMAKE_BUILD_TYPE=Release

configure: deps $(BUILD_DIR)/build.ninja

build: configure
	cmake --build $(BUILD_DIR) -j $(JOBS)

test: build
	ctest --test-dir $(BUILD_DIR) --output-on-failure -j $(JOBS)

demo: build
	$(BUILD_DIR)/apps/longhaul demo --out $(DEMO_DIR)

bench: build
	@for b in $(BUILD_DIR)/benchmarks/bench_*; do \
	  echo "== $$b"; $$b --benchmark_repetitions=5 --benchmark_report_aggregates_only=true || exit 1; \
	done

format:
	find models problems estimation prediction apps benchmarks tests \
	  -name '*.h' -o -name '*.cc' | xargs clang-format -i

clean:
	rm -rf $(BUILD_DIR)

# The whole suite under AddressSanitizer and UndefinedBehaviorSanitizer (docs/testing.md), in its own
# build dir; any report stops the test that made it; .ci/run runs it after `make test`.
# SANITIZE_EXCLUDE (a ctest -E pattern) leaves out the end-to-end demo test, the slowest (45 s of
# the suite's ~90 s in Release, 14 min under the sanitizers on a loaded machine; everything it runs
# is tested piece by piece), to keep CI within its time; `make test` runs it. The Python module and
# its pytest suite are not built there (-DLONGHAUL_PYTHON=OFF; CMake also turns it off for any
# -fsanitize build): an extension under ASan needs libasan preloaded into the python interpreter,
# and the module's code is the library's, which the GoogleTest suite covers under the sanitizers. -g1 (line tables:
# the reports keep file and line) compiles the heaviest translation units in half the time of -g.
SANITIZE_DIR ?= build-sanitize
SANITIZE_EXCLUDE ?= ^Cli\.DemoWritesTheReportAndItsFigures$$
SANITIZE_FLAGS = -fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all -fno-omit-frame-pointer

$(SANITIZE_DIR)/build.ninja: | deps
	cmake -S . -B $(SANITIZE_DIR) -G Ninja -DCMAKE_BUILD_TYPE=Release \
	  -DCMAKE_CXX_FLAGS_RELEASE="-O1 -g1 -DNDEBUG" -DCMAKE_CXX_FLAGS="$(SANITIZE_FLAGS)" \
	  -DCMAKE_EXE_LINKER_FLAGS="$(SANITIZE_FLAGS)" -DCMAKE_SHARED_LINKER_FLAGS="$(SANITIZE_FLAGS)" \
	  -DLONGHAUL_BUILD_BENCHMARKS=OFF -DLONGHAUL_PYTHON=OFF

test-sanitize: deps $(SANITIZE_DIR)/build.ninja
	cmake --build $(SANITIZE_DIR) -j $(JOBS)
	ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	ctest --test-dir $(SANITIZE_DIR) --output-on-failure -j $(JOBS) -E '$(SANITIZE_EXCLUDE)'

# A quicker part of test-sanitize for a developer's loop: the sanitizer build of the models, the
# readers, the plant and the prediction with their tests and every fuzz corpus replay but the study
# spec's (everything that links no Ceres solver, Ipopt or MPI).
SANITIZE_CI_TARGETS = test_models test_formats test_constructed test_default_road \
  test_powertrain_file test_plant test_prediction test_drive_comparison test_uncertainty \
  test_driver3 test_hardening replay_measurement_log replay_road_csv replay_road_matrix \
  replay_road_vdri replay_road_plan replay_truck replay_powertrain replay_vecto_trace \
  replay_driver_file
test-sanitize-ci: deps $(SANITIZE_DIR)/build.ninja
	cmake --build $(SANITIZE_DIR) -j $(JOBS) --target $(SANITIZE_CI_TARGETS)
	ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	ctest --test-dir $(SANITIZE_DIR) --output-on-failure -j $(JOBS) \
	  -E '$(SANITIZE_EXCLUDE)|_NOT_BUILT|^fuzz_replay\.study_spec$$|^(Cli|MheCli|SimulateCli|FitDriverCli|PredictCli|CompareCli|DriverMheCli|UncertaintyCli|EvaluateCli|EstimateCli|StudyCli|SizeLimitsCli)\.'

# Fuzz targets (fuzz/README.md): built with clang's libFuzzer, AddressSanitizer and
# UndefinedBehaviorSanitizer in their own build dir, each run for FUZZ_SECONDS on a scratch copy
# of its corpus (fuzz/corpus/<target>, which `make test` replays). A crash stops with the input
# that made it, saved as $(FUZZ_DIR)/crash-* ; add it to the corpus once fixed.
FUZZ_DIR ?= build-fuzz
FUZZ_SECONDS ?= 60
FUZZ_TARGETS = measurement_log road_csv road_matrix road_vdri road_plan truck powertrain vecto_trace driver_file study_spec
FUZZ_FLAGS = -fsanitize=fuzzer-no-link,address,undefined,float-cast-overflow -fno-sanitize-recover=all

$(FUZZ_DIR)/build.ninja: | deps
	CC=clang CXX=clang++ cmake -S . -B $(FUZZ_DIR) -G Ninja -DCMAKE_BUILD_TYPE=Release \
	  -DCMAKE_CXX_FLAGS_RELEASE="-O1 -g -DNDEBUG" -DCMAKE_CXX_FLAGS="$(FUZZ_FLAGS)" \
	  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
	  -DLONGHAUL_FUZZ=ON -DLONGHAUL_BUILD_TESTS=OFF -DLONGHAUL_BUILD_BENCHMARKS=OFF -DLONGHAUL_PYTHON=OFF

fuzz: deps $(FUZZ_DIR)/build.ninja
	cmake --build $(FUZZ_DIR) -j $(JOBS) --target longhaul_fuzzers
	@for t in $(FUZZ_TARGETS); do \
	  echo "== fuzz_$$t ($(FUZZ_SECONDS) s)"; \
	  rm -rf $(FUZZ_DIR)/corpus/$$t && mkdir -p $(FUZZ_DIR)/corpus/$$t && \
	  cp fuzz/corpus/$$t/* $(FUZZ_DIR)/corpus/$$t/ && \
	  $(FUZZ_DIR)/fuzz/fuzz_$$t -max_total_time=$(FUZZ_SECONDS) -timeout=10 -rss_limit_mb=2048 \
	    -malloc_limit_mb=1024 -max_len=65536 -print_final_stats=1 \
	    -artifact_prefix=$(FUZZ_DIR)/ $(FUZZ_DIR)/corpus/$$t || exit 1; \
	done
