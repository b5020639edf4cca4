# Two entry points, `make demo` and `make test`; each installs what it needs first
# (Debian packages, a Python virtual environment, the build) and is quick when all
# of it is already in place.
SHELL := /bin/bash
VENV ?= $(CURDIR)/.venv
PY := $(VENV)/bin/python
BUILD ?= $(CURDIR)/build
JOBS ?= 2
APT_PACKAGES := build-essential cmake ninja-build pkg-config ccache libeigen3-dev liboctomap-dev \
  liburdfdom-dev libassimp-dev libgtest-dev python3 python3-venv python3-dev
VENV_STAMP := $(VENV)/.closerange-requirements

.PHONY: demo test test-cpp test-python build bench bench-stages setup clean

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
# (run in the build dir: Ninja compiles by relative path, which the benches' data paths follow;
# the reach bench finds TIAGo through EXAMPLE_ROBOT_DATA_DIR)
bench-stages: build
	cd $(BUILD) && EXAMPLE_ROBOT_DATA_DIR=$$($(PY) -c "import sysconfig; print(sysconfig.get_paths()['purelib'] + '/cmeel.prefix/share/example-robot-data')") \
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

clean:
	rm -rf $(BUILD) python/closerange/_core*.so
