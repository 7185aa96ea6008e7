# evtorque - thin wrapper over CMake and CTest.
#   make run     build, then start evtorqued on http://127.0.0.1:8080
#   make test    build with -Werror, run every test, then again with ASan + UBSan
#   make bench   build, then print the benchmark figures
BUILD      ?= build
SAN_BUILD  ?= build-san
JOBS       ?= $(shell nproc 2>/dev/null || echo 2)
CMAKE_ARGS ?=
# The Release build is profile-guided (CMakeLists.txt, docs/performance.md); PGO=0: plain.
PGO        ?= 1

.PHONY: all deps deps-build deps-dashboard deps-test build test test-plain test-sanitize test-tsan test-valgrind bench run schema clean dashboard fuzz soak format format-check

all: build

# The dashboard's Plotly, from npm with the lockfile, served by the daemon from static/vendor.
node_modules/plotly.js-dist-min/plotly.min.js: package.json package-lock.json
	npm ci --no-audit --no-fund
	touch $@

static/vendor/plotly.min.js: node_modules/plotly.js-dist-min/plotly.min.js
	mkdir -p static/vendor
	cp $< $@

dashboard: deps-dashboard static/vendor/plotly.min.js

# Packages by purpose (tools/deps.sh): compiling needs only the -dev packages; the dashboard
# needs npm; the tests need Python, chromium and nginx besides.
deps: deps-test
deps-build:
	@sh tools/deps.sh build
deps-dashboard:
	@sh tools/deps.sh dashboard
deps-test:
	@sh tools/deps.sh test

build: deps-build
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DEVTORQUE_WERROR=ON \
	    -DEVTORQUE_PGO=$(if $(filter 0,$(PGO)),OFF,ON) $(CMAKE_ARGS)
	cmake --build $(BUILD) -j$(JOBS)

test: test-plain test-sanitize

test-plain: deps-test dashboard build
	ctest --test-dir $(BUILD) --output-on-failure -j$(JOBS)

test-sanitize: deps-test dashboard
	cmake -S . -B $(SAN_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DEVTORQUE_WERROR=ON \
	    -DEVTORQUE_SANITIZE=address,undefined $(CMAKE_ARGS)
	cmake --build $(SAN_BUILD) -j$(JOBS)
	ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
	    ctest --test-dir $(SAN_BUILD) --output-on-failure -j$(JOBS)

# ThreadSanitizer over the whole suite (one test at a time, time bounds widened by CMake; a test
# that fails is run once more, its first output stays in the log: docs/reliability.md), and
# valgrind memcheck over the core tests; CI runs both after `make test` (.ci/run).
TSAN_BUILD ?= build-tsan
test-tsan: deps-test dashboard
	cmake -S . -B $(TSAN_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DEVTORQUE_WERROR=ON \
	    -DEVTORQUE_SANITIZE=thread $(CMAKE_ARGS)
	cmake --build $(TSAN_BUILD) -j$(JOBS)
	TSAN_OPTIONS=halt_on_error=1 ctest --test-dir $(TSAN_BUILD) --output-on-failure --repeat until-pass:2

CORE_TESTS = num veh perf cyc gbx inv bat mot dt alloc sim siz
test-valgrind: build
	@sh tools/deps.sh build valgrind
	for t in $(CORE_TESTS); do \
	    valgrind -q --error-exitcode=9 --leak-check=full $(BUILD)/test_$$t > /dev/null || exit 1; \
	done
	@echo "valgrind: $(words $(CORE_TESTS)) core tests clean"

bench: build
	$(BUILD)/bench_core
	sh tools/bench_batch.sh $(BUILD)/evtorque
	sh tools/bench_daemon.sh $(BUILD)/evtorqued

# A 60 s mixed load and soak at 64 connections (wrk, loopback); prints answers, latency, RSS.
soak: build
	sh tools/soak.sh $(BUILD)/evtorqued 60

run: build dashboard
	$(BUILD)/evtorqued --bind 127.0.0.1 --port 8080

# Regenerate schema/*.json (the spec's from the decoder's tables, the results' inferred from
# fresh outputs) and docs/spec-reference.md; tests check they are current.
schema: build
	sh tools/schemas.sh $(BUILD)/evtorque

# libFuzzer on each target of FUZZ_TARGETS for FUZZ_SECONDS (0: no time limit) or FUZZ_RUNS
# executions (-1: no limit), whichever comes first; new inputs go to a scratch corpus (copy a
# crash into tests/fuzz/corpus/NAME/ to keep it as a regression test). The 10-million runs of
# docs/reliability.md: make fuzz FUZZ_SECONDS=0 FUZZ_RUNS=10000000
FUZZ_BUILD   ?= build-fuzz
FUZZ_SECONDS ?= 60
FUZZ_RUNS    ?= -1
FUZZ_TARGETS ?= spec cycle_csv routes
fuzz: deps-build
	@sh tools/deps.sh clang libclang-rt-14-dev
	CC=clang CXX=clang++ cmake -S . -B $(FUZZ_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DEVTORQUE_WERROR=OFF \
	    -DEVTORQUE_FUZZ=ON -DEVTORQUE_SANITIZE=address,undefined
	cmake --build $(FUZZ_BUILD) -j$(JOBS) --target $(addprefix fuzz_,$(FUZZ_TARGETS))
	for f in $(FUZZ_TARGETS); do \
	    mkdir -p $(FUZZ_BUILD)/corpus-$$f && \
	    $(FUZZ_BUILD)/fuzz_$$f -max_total_time=$(FUZZ_SECONDS) -runs=$(FUZZ_RUNS) -max_len=65536 \
	        -timeout=30 -rss_limit_mb=2048 -print_final_stats=1 \
	        -artifact_prefix=$(FUZZ_BUILD)/crash-$$f- $(FUZZ_BUILD)/corpus-$$f tests/fuzz/corpus/$$f || exit 1; \
	done

# The C sources in the project's .clang-format style (Debian's clang-format 14); CI runs the check.
FORMAT_FILES = $(shell find core server tests tools -name '*.[ch]' -not -path '*/corpus/*' | sort)
format:
	clang-format -i $(FORMAT_FILES)

format-check:
	@sh tools/deps.sh clang-format
	clang-format --dry-run --Werror $(FORMAT_FILES)
	@echo "format: $(words $(FORMAT_FILES)) files as .clang-format says"

clean:
	rm -rf $(BUILD) $(SAN_BUILD) $(TSAN_BUILD) $(FUZZ_BUILD) static/vendor
