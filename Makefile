# hopperflow: the two commands of the README, and a few more.
#   make run      install dependencies, build, run the default hopper case (out/default)
#   make test     install dependencies, build, run every test (ctest)
#   make asan     the unit tests under -fsanitize=address,undefined
#   make figures  draw the theory figures (Fig. 3, Fig. 6 curves) into figures/
#   make fuzz     the fuzz targets (tests/fuzz) with clang, each fuzzed FUZZ_SECONDS (300)
BUILD   ?= build
JOBS    ?= 2
PYTHON  ?= /usr/bin/python3
CMAKE_FLAGS ?=

.PHONY: all deps build run test asan figures clean

all: build

deps:
	@scripts/install-deps

$(BUILD)/CMakeCache.txt:
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS)

build: deps $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j$(JOBS)

run: build
	$(BUILD)/hopperflow run --out out/default

test: build
	cd $(BUILD) && ctest --output-on-failure -j$(JOBS)

asan: deps
	cmake -S . -B $(BUILD)-asan -DCMAKE_BUILD_TYPE=Debug -DHF_SANITIZE=ON
	cmake --build $(BUILD)-asan -j$(JOBS)
	cd $(BUILD)-asan && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
	    ctest --output-on-failure -j$(JOBS) -L unit

figures: build
	$(PYTHON) tools/plot_theory.py --hopperflow $(BUILD)/hopperflow --out figures

clean:
	rm -rf $(BUILD) $(BUILD)-asan

# Fuzzing (tests/fuzz/run.sh, docs/architecture.md): the libFuzzer targets of the readers of
# outside data, built with clang under ASan and UBSan in $(FUZZ_BUILD). `make fuzz` replays
# the corpus and fuzzes each target FUZZ_SECONDS; `make fuzz-ci` the same for 25 s each (CI).
FUZZ_BUILD   ?= $(BUILD)-fuzz
FUZZ_SECONDS ?= 300

.PHONY: fuzz fuzz-ci fuzz-build

fuzz-build: deps
	cmake -S . -B $(FUZZ_BUILD) -DCMAKE_C_COMPILER=clang -DCMAKE_BUILD_TYPE=Debug -DHF_FUZZ=ON \
	    -DBUILD_TESTING=OFF
	nice -n 10 cmake --build $(FUZZ_BUILD) -j$(JOBS)

fuzz: fuzz-build
	tests/fuzz/run.sh --build $(FUZZ_BUILD) --seconds $(FUZZ_SECONDS)

fuzz-ci: fuzz-build
	tests/fuzz/run.sh --build $(FUZZ_BUILD) --seconds 25
