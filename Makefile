# driver_sim: `make demo` runs the main job, `make test` the whole test suite.
# Both set everything up first (`make setup`, idempotent: it redoes only what changed).
SHELL := /bin/bash
.SHELLFLAGS := -eo pipefail -c
PIP_QUIET := 2>&1 | { grep -v "is ignored: it is neither a file nor a directory" || true; }
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
VENV_ABS := $(abspath $(VENV))
MSG_BUILD := build/cmake-msg_defs

REQS := requirements/ros.txt requirements/rosidl-build.txt requirements/core.txt \
        requirements/dev.txt
MSG_SRC := $(wildcard msg_defs/msg/*.msg msg_defs/srv/*.srv) msg_defs/CMakeLists.txt \
           msg_defs/package.xml cmake/fix_ros_wheel_includes.cmake
PKG_SRC := $(shell find driver_sim -name '*.py' -o -name py.typed) $(wildcard params/*.* \
           params/*/*.* launch/*.py) setup.py setup.cfg package.xml resource/driver_sim

# Nothing may leave this machine: localhost-only discovery, a private domain, logs in /tmp.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_LOG_DIR ?= $(abspath build/ros_log)
export AMENT_PREFIX_PATH := $(VENV_ABS)
export PYTHONDONTWRITEBYTECODE := 1

.PHONY: setup test demo lint bench clean

setup: $(VENV)/.stamp-package

$(PY):
	$(PYTHON) -m venv $(VENV)

$(VENV)/.stamp-deps: $(REQS) | $(PY)
	$(PY) -m pip install --quiet --disable-pip-version-check $(addprefix -r ,$(REQS)) $(PIP_QUIET)
	touch $@

$(VENV)/.stamp-msgs: $(VENV)/.stamp-deps $(MSG_SRC)
	rm -rf $(MSG_BUILD) && mkdir -p build
	cmake -S msg_defs -B $(MSG_BUILD) -DCMAKE_INSTALL_PREFIX=$(VENV_ABS) \
	  -DCMAKE_PREFIX_PATH=$(VENV_ABS) -DPython3_EXECUTABLE=$(VENV_ABS)/bin/python \
	  -DCMAKE_PROJECT_INCLUDE=$(abspath cmake/fix_ros_wheel_includes.cmake) \
	  -DBUILD_TESTING=OFF > build/cmake-msg_defs.log 2>&1 || \
	  { cat build/cmake-msg_defs.log; exit 1; }
	cmake --build $(MSG_BUILD) -j2 >> build/cmake-msg_defs.log 2>&1 || \
	  { tail -50 build/cmake-msg_defs.log; exit 1; }
	cmake --install $(MSG_BUILD) >> build/cmake-msg_defs.log 2>&1
	$(PY) -c 'import driver_sim_msgs.msg'
	touch $@

$(VENV)/.stamp-package: $(VENV)/.stamp-msgs $(PKG_SRC)
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --force-reinstall . $(PIP_QUIET)
	rm -rf build/lib build/bdist* build/ros2_run driver_sim.egg-info
	touch $@

# One process by default. TEST_WORKERS=N: N pytest-xdist workers, the node tests one unit on
# one worker and the rest a file at a time at niceness 10 (test/conftest.py); on 2 cores the
# real-time node tests then miss their bounds, and the node unit alone takes ~13 min.
TEST_WORKERS ?= 0
XDIST := $(if $(filter-out 0,$(TEST_WORKERS)),-n $(TEST_WORKERS) --dist loadfile)
test: setup
	@mkdir -p $(ROS_LOG_DIR)
	DRIVER_SIM_RUN_SLOW=1 $(PY) -m pytest $(XDIST) test

lint: setup
	$(VENV)/bin/ruff check driver_sim test bench
	$(VENV)/bin/mypy

demo: setup
	@mkdir -p $(ROS_LOG_DIR)
	$(VENV)/bin/driver-sim demo --out demo_out

bench: setup
	$(PY) bench/lqr_synthesis.py

clean:
	rm -rf $(VENV) build demo_out
