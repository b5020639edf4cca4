# Two entry points, `make demo` and `make test`; each installs what it needs first
# (Debian packages, a Python virtual environment, the build) and is quick when all
# of it is already in place.
SHELL := /bin/bash
VENV ?= $(CURDIR)/.venv
PY := $(VENV)/bin/python
BUILD ?= $(CURDIR)/build
JOBS ?= 2
APT_PACKAGES := build-essential cmake ninja-build pkg-config ccache libeigen3-dev liboctomap-dev \
  liburdfdom-dev libassimp-dev libgtest-dev python3 python3-venv python3-dev clang-14 libclang-rt-14-dev
VENV_STAMP := $(VENV)/.closerange-requirements

.PHONY: demo test test-cpp test-python build bench bench-stages setup clean fuzz

demo: build
	$(PY) -m closerange demo --out $(CURDIR)/out/demo

test: build
	cd $(BUILD) && ctest --output-on-failure -j$(JOBS) --timeout 600
	cd $(CURDIR) && PYTHONPATH=$(CURDIR)/python $(PY) -m pytest -q -p no:cacheprovider tests/python

test-cpp: build
	cd $(BUILD) && ctest --output-on-failure -j$(JOBS) --timeout 600

test-python: build
	cd $(CURDIR) && PYTHONPATH=$(CURDIR)/python $(PY) -m pytest -q -p no:cacheprovider tests/python

bench: build
	$(PY) -m closerange bench

# The C++ micro-benchmarks of single stages (render, reach, classify, dist), pinned to one core;
# `make bench-stages STAGES=render` runs one.
bench-stages: build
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

build: $(VENV_STAMP)
	@test -f $(BUILD)/CMakeCache.txt || cmake -S $(CURDIR) -B $(BUILD) -G Ninja \
	  -DCMAKE_BUILD_TYPE=Release -DPython_EXECUTABLE=$(PY)
	cmake --build $(BUILD) -j$(JOBS)
	@site=$$($(PY) -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])'); \
	  echo "$(CURDIR)/python" > $$site/closerange-dev.pth; \
	  printf '#!%s\nimport sys\nfrom closerange.cli import main\nsys.exit(main())\n' $(PY) > $(VENV)/bin/closerange; \
	  chmod +x $(VENV)/bin/closerange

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
	rm -rf $(BUILD) $(FUZZ_BUILD) python/closerange/_core*.so
