# One-command setup: every target creates the venv and the colcon build it needs on first use.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
VENV_STAMP := $(VENV)/.installed
EDITABLE_STAMP := $(VENV)/.editable
WS := ros2_ws
BUILD_STAMP := $(WS)/install/.built
PACKAGES := uav_payload_core uav_payload_ros uav_payload_sim uav_payload_estimation uav_payload_control uav_payload_analysis uav_payload_offline uav_payload_bringup
PKG_SOURCES := $(shell find src -name setup.py -o -name package.xml -o -name setup.cfg -o -name '*.launch.py' 2>/dev/null) $(wildcard config/*.yaml config/*.json config/*.xml config/*.rviz)
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export PYTHONDONTWRITEBYTECODE := 1

.PHONY: all venv build test test-full demo bench results compare clean

all: build

venv: $(EDITABLE_STAMP)

$(VENV_STAMP): requirements.txt requirements-worker.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	touch $@

# The packages themselves, editable, so that the venv's python imports them without sourcing.
# Then the campaigns' compiled Riccati steps, into numba's cache (once, not in every test process).
$(EDITABLE_STAMP): $(VENV_STAMP) $(wildcard src/*/setup.py)
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps $(addprefix -e src/,$(PACKAGES))
	$(PY) -c 'from uav_payload_control.riccati import compile_kernels; compile_kernels()'
	touch $@

build: $(BUILD_STAMP)

# colcon runs with the venv's interpreter, so the installed executables' shebangs point at it. The venv
# is the prefix of the ROS wheels' CMake packages (ament_cmake, the rosidl generators) for tf2_msgs.
$(BUILD_STAMP): $(EDITABLE_STAMP) $(PKG_SOURCES) $(wildcard src/*/msg/*.msg src/*/CMakeLists.txt)
	cd $(WS) && PATH=$(CURDIR)/$(VENV)/bin:$$PATH AMENT_PREFIX_PATH=$(CURDIR)/$(VENV) CMAKE_PREFIX_PATH=$(CURDIR)/$(VENV) \
	  ../$(VENV)/bin/colcon --log-base log build \
	  --base-paths src --symlink-install --executor sequential --event-handlers console_direct-
	touch $@

# Two xdist workers: the live tests one after another on one of them (tests/conftest.py), the offline tests
# spread beside them. The full-size live flights (marker slow) are in make test-full.
test: build
	source $(WS)/install/setup.bash && $(PY) -m pytest -q -n 2 --dist loadgroup -m 'not slow' --durations=25 tests

test-full: build
	source $(WS)/install/setup.bash && $(PY) -m pytest -q -n 2 --dist loadgroup --durations=25 tests

# DURATION=60 make demo cuts the demo short; HOLD sets the seconds per setpoint; DEMO_ARGS=--step flies
# the paper's step setpoints instead of the shaped references.
DURATION ?= 0
DEMO_ARGS ?=
HOLD ?= 8
demo: build
	source $(WS)/install/setup.bash && $(PY) -m uav_payload_bringup.demo --params-file config/uav_payload.yaml \
	  --hold $(HOLD) --duration $(DURATION) $(DEMO_ARGS)

# Every benchmark in its own process (benchmarks/results.py lists them); make results writes their figures to
# docs/results.md as well.
bench: build
	source $(WS)/install/setup.bash && $(PY) benchmarks/results.py

results: build
	source $(WS)/install/setup.bash && $(PY) benchmarks/results.py --out docs/results.md

compare: build
	source $(WS)/install/setup.bash && $(VENV)/bin/uav_payload_compare --out out/compare

clean:
	rm -rf $(VENV) $(WS)/build $(WS)/install $(WS)/log
