# Two entry points, `make demo` and `make test`; each installs what it needs first
# (Debian packages, a Python virtual environment, the build) and is quick when all
# of it is already in place.
SHELL := /bin/bash
VENV ?= $(CURDIR)/.venv
PY := $(VENV)/bin/python
BUILD ?= $(CURDIR)/build
JOBS ?= 2
APT_PACKAGES := build-essential cmake ninja-build pkg-config ccache libeigen3-dev liboctomap-dev \
  liburdfdom-dev libassimp-dev libgtest-dev python3 python3-venv python3-dev clang-format clang-14 libclang-rt-14-dev
VENV_STAMP := $(VENV)/.closerange-requirements

.PHONY: demo test test-cpp test-python build develop wheel format lint bench bench-stages setup clean \
  test-asan test-asan-cpp test-asan-python test-tsan fuzz

RUN_PY := PYTHONPATH=$(CURDIR)/python $(PY)

demo: build
	$(RUN_PY) -m closerange demo --out $(CURDIR)/out/demo

# EXAMPLE_ROBOT_DATA_DIR: the C++ tests on TIAGo (example-robot-data, a Python requirement) skip without it
ERD_DIR = $$($(PY) -c "import sysconfig; print(sysconfig.get_paths()['purelib'] + '/cmeel.prefix/share/example-robot-data')")

test: build
	cd $(BUILD) && EXAMPLE_ROBOT_DATA_DIR=$(ERD_DIR) ctest --output-on-failure -j$(JOBS) --timeout 600
	cd $(CURDIR) && $(RUN_PY) -m pytest -q -p no:cacheprovider tests/python

test-cpp: build
	cd $(BUILD) && EXAMPLE_ROBOT_DATA_DIR=$(ERD_DIR) ctest --output-on-failure -j$(JOBS) --timeout 600

test-python: build
	cd $(CURDIR) && $(RUN_PY) -m pytest -q -p no:cacheprovider tests/python

bench: build
	$(RUN_PY) -m closerange bench

# The C++ micro-benchmarks of single stages (render, reach, classify, dist), pinned to one core;
# `make bench-stages STAGES=render` runs one.
# (run in the build dir: Ninja compiles by relative path, which the benches' data paths follow;
# the reach bench finds TIAGo through EXAMPLE_ROBOT_DATA_DIR)
bench-stages: build
	cd $(BUILD) && EXAMPLE_ROBOT_DATA_DIR=$(ERD_DIR) \
	  $$(command -v taskset >/dev/null && echo taskset -c 0) $(BUILD)/closerange_bench $(STAGES)

setup: $(VENV_STAMP)

# Debian packages: installed only when one of them is missing.
.apt-checked: Makefile
	@missing=$$(for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "closerange: installing Debian packages:" $$missing; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq $$missing; \
	fi
	@touch $@

$(VENV_STAMP): requirements.txt .apt-checked
	@test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --disable-pip-version-check -r requirements.txt
	@touch $@

# The development build: CMake in $(BUILD) (tests, benchmarks), the extension beside the Python
# sources, so that `make demo` / `make test` run the package from python/ (PYTHONPATH).
# Into the checkout's own venv (.venv) it also makes an editable install — scikit-build-core's
# editable mode, build folder build-editable — so that `.venv/bin/closerange` and
# `import closerange` work anywhere. A venv passed in from outside (VENV=...) is not given one
# (EDITABLE=1 forces it): the editable finder comes before PYTHONPATH, so a venv shared by
# several checkouts would run the last-installed checkout's code in all of them.
EDITABLE ?= $(if $(filter $(CURDIR)/.venv,$(VENV)),1,0)

build: $(VENV_STAMP)
	@test -f $(BUILD)/CMakeCache.txt || cmake -S $(CURDIR) -B $(BUILD) -G Ninja \
	  -DCMAKE_BUILD_TYPE=Release -DPython_EXECUTABLE=$(PY) $(CMAKE_ARGS)
	cmake --build $(BUILD) -j$(JOBS)
	@if [ "$(EDITABLE)" = 1 ]; then $(MAKE) --no-print-directory develop; fi

develop: $(VENV_STAMP)
	CMAKE_BUILD_PARALLEL_LEVEL=$(JOBS) $(PY) -m pip install -q --disable-pip-version-check --no-build-isolation \
	  --no-deps -e $(CURDIR) -Cbuild-dir=$(CURDIR)/build-editable

# The wheel, as `pip wheel .` builds it (dist/).
wheel: $(VENV_STAMP)
	$(PY) -m pip wheel -q --no-deps -w $(CURDIR)/dist $(CURDIR)

# Sanitizer builds, each in its own folder (gcc's ASan, UBSan and TSan; asserts on, -O2 -g1).
# `make test-asan`: the C++ tests and the Python tests against an ASan+UBSan build;
# `make test-asan-cpp` the C++ tests only (CI); `make test-tsan`: the pipeline tests that
# run sensors on two threads (threads: 2), under ThreadSanitizer.
ASAN_BUILD ?= $(CURDIR)/build-asan
TSAN_BUILD ?= $(CURDIR)/build-tsan
SANITIZER_CMAKE := -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1" \
  -DCLOSERANGE_BUILD_BENCH=OFF -DPython_EXECUTABLE=$(PY)
ASAN_CHECKS := strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1
SANITIZER_ENV := UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ASAN_OPTIONS=detect_leaks=1:$(ASAN_CHECKS) \
  TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1

$(ASAN_BUILD)/CMakeCache.txt: | $(VENV_STAMP)
	cmake -S $(CURDIR) -B $(ASAN_BUILD) $(SANITIZER_CMAKE) -DCLOSERANGE_SANITIZE=address,undefined \
	  -DCLOSERANGE_PYTHON_DIR=$(ASAN_BUILD)/python/closerange

$(TSAN_BUILD)/CMakeCache.txt: | $(VENV_STAMP)
	cmake -S $(CURDIR) -B $(TSAN_BUILD) $(SANITIZER_CMAKE) -DCLOSERANGE_SANITIZE=thread -DCLOSERANGE_BUILD_PYTHON=OFF

test-asan-cpp: $(ASAN_BUILD)/CMakeCache.txt
	cmake --build $(ASAN_BUILD) -j$(JOBS) --target closerange_tests
	cd $(ASAN_BUILD) && EXAMPLE_ROBOT_DATA_DIR=$(ERD_DIR) $(SANITIZER_ENV) ctest --output-on-failure -j$(JOBS) --timeout 1200

# The Python package is mirrored (symbolic links) beside the sanitized extension. The interpreter
# is not built with ASan: the runtime is preloaded — with libstdc++, so that ASan's exception
# interceptor finds the real __cxa_throw (else the first C++ exception aborts) — and its leak check
# is off (CPython keeps objects alive until exit by design).
test-asan-python: $(ASAN_BUILD)/CMakeCache.txt
	cmake --build $(ASAN_BUILD) -j$(JOBS) --target _core
	@mkdir -p $(ASAN_BUILD)/python/closerange
	@for f in $(CURDIR)/python/closerange/*; do \
	  case $$(basename $$f) in _core*|__pycache__) ;; *) ln -sfn $$f $(ASAN_BUILD)/python/closerange/ ;; esac; \
	done
	@libasan=$$(ldd $(ASAN_BUILD)/python/closerange/_core*.so | awk '/libasan/ {print $$3}'); \
	  libstdcxx=$$(ldd $(ASAN_BUILD)/python/closerange/_core*.so | awk '/libstdc\+\+/ {print $$3}'); \
	  test -n "$$libasan" || { echo "test-asan: the extension does not link libasan"; exit 1; }; \
	  cd $(CURDIR) && $(SANITIZER_ENV) CLOSERANGE_ASAN=1 ASAN_OPTIONS=detect_leaks=0:$(ASAN_CHECKS) LD_PRELOAD="$$libasan $$libstdcxx" \
	  PYTHONPATH=$(ASAN_BUILD)/python $(PY) -m pytest -q -p no:cacheprovider tests/python

test-asan: test-asan-cpp test-asan-python

test-tsan: $(TSAN_BUILD)/CMakeCache.txt
	cmake --build $(TSAN_BUILD) -j$(JOBS) --target closerange_pipeline_tests
	$(SANITIZER_ENV) $(TSAN_BUILD)/closerange_pipeline_tests --gtest_filter='Pipeline.Parallel*:PipelineThreads.*'

# `make format` rewrites the tree in the house style (ruff format and ruff's safe fixes for Python,
# clang-format for C++); `make lint` checks the same without writing, runs mypy --strict on the
# package (stubs of `make build`), and builds everything with the warnings as errors in
# build-lint (LINT_BUILD=build reuses a build configured with CMAKE_ARGS=-DCLOSERANGE_WERROR=ON,
# as CI does).
LINT_BUILD ?= $(CURDIR)/build-lint
CXX_SOURCES = $$(git -C $(CURDIR) ls-files '*.cpp' '*.hpp')
RUFF := $(VENV)/bin/ruff

format: $(VENV_STAMP)
	cd $(CURDIR) && $(RUFF) format . && $(RUFF) check --fix --quiet .
	cd $(CURDIR) && clang-format -i $(CXX_SOURCES)

lint: build
	cd $(CURDIR) && $(RUFF) format --check --quiet . && $(RUFF) check --quiet .
	cd $(CURDIR) && clang-format --dry-run -Werror $(CXX_SOURCES)
	@test -f $(LINT_BUILD)/CMakeCache.txt || cmake -S $(CURDIR) -B $(LINT_BUILD) -G Ninja \
	  -DCMAKE_BUILD_TYPE=Release -DCLOSERANGE_WERROR=ON -DPython_EXECUTABLE=$(PY) \
	  -DCLOSERANGE_PYTHON_DIR=$(LINT_BUILD)/python/closerange
	@grep -q '^CLOSERANGE_WERROR:BOOL=ON' $(LINT_BUILD)/CMakeCache.txt || \
	  { echo "lint: $(LINT_BUILD) is not configured with -DCLOSERANGE_WERROR=ON"; exit 1; }
	cmake --build $(LINT_BUILD) -j$(JOBS)
	cd $(CURDIR) && $(VENV)/bin/mypy

# Fuzzing: each libFuzzer harness (C++, own build dir) and atheris harness (Python) for
# FUZZ_SECONDS, seeded from tests/fuzz/corpus/<harness>; new inputs land in $(FUZZ_DIR)/corpus,
# crashes in $(FUZZ_DIR)/crashes (a harness that crashes stops; the others still run; exit 1). `make fuzz FUZZ_SECONDS=600 FUZZ_HARNESSES="mesh urdf"`.
FUZZ_SECONDS ?= 60
FUZZ_BUILD ?= $(CURDIR)/build-fuzz
FUZZ_DIR ?= $(CURDIR)/out/fuzz
FUZZ_CPP := conversions mesh urdf
FUZZ_PY := setup bag messages
FUZZ_HARNESSES ?= $(FUZZ_CPP) $(FUZZ_PY)

fuzz: build
	@test -f $(FUZZ_BUILD)/CMakeCache.txt || CXX=clang++-14 CC=clang-14 cmake -S $(CURDIR) -B $(FUZZ_BUILD) -G Ninja \
	  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCLOSERANGE_BUILD_FUZZ=ON -DCLOSERANGE_BUILD_TESTS=OFF \
	  -DCLOSERANGE_BUILD_PYTHON=OFF -DCLOSERANGE_BUILD_BENCH=OFF
	cmake --build $(FUZZ_BUILD) -j$(JOBS) --target $(addprefix fuzz_,$(FUZZ_CPP))
	@status=0; for h in $(FUZZ_HARNESSES); do \
	  mkdir -p $(FUZZ_DIR)/corpus/$$h $(FUZZ_DIR)/crashes/$$h; \
	  echo "fuzz $$h: $(FUZZ_SECONDS) s"; \
	  if [ -x $(FUZZ_BUILD)/fuzz_$$h ]; then \
	    LSAN_OPTIONS=suppressions=$(CURDIR)/tests/fuzz/lsan.supp $(FUZZ_BUILD)/fuzz_$$h -max_total_time=$(FUZZ_SECONDS) -max_len=65536 -rss_limit_mb=2048 -print_final_stats=1 \
	      -artifact_prefix=$(FUZZ_DIR)/crashes/$$h/ $(FUZZ_DIR)/corpus/$$h $(CURDIR)/tests/fuzz/corpus/$$h || status=1; \
	  else \
	    PYTHONPATH=$(CURDIR)/python $(PY) $(CURDIR)/tests/fuzz/fuzz_python.py $$h -max_total_time=$(FUZZ_SECONDS) \
	      -max_len=65536 -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix=$(FUZZ_DIR)/crashes/$$h/ \
	      $(FUZZ_DIR)/corpus/$$h $(CURDIR)/tests/fuzz/corpus/$$h || status=1; \
	  fi; \
	done; \
	if [ $$status != 0 ]; then echo "fuzz: crashes in $(FUZZ_DIR)/crashes"; fi; exit $$status

clean:
	rm -rf $(LINT_BUILD) $(BUILD) $(ASAN_BUILD) $(TSAN_BUILD) $(FUZZ_BUILD) python/closerange/_core*.so
