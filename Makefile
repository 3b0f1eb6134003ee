# The whole set-up: `make demo` and `make test`. Each target installs the dependencies
# (idempotently), configures and builds as needed, then runs.
BUILD_DIR ?= build
DEMO_DIR ?= demo-output
JOBS ?= $(shell nproc)

.PHONY: all deps configure build test demo bench format clean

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
