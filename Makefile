# The two commands of a fresh machine: `make demo` (main job) and `make test` (tests).
# Both create .venv first when it is missing (Python 3.11, pinned requirements.txt).
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# Localhost-only DDS, fast discovery, logs out of $HOME (shared notes/ros2_wheels.md).
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export FASTRTPS_DEFAULT_PROFILES_FILE := $(CURDIR)/msg_config/fast_announce.xml
export ROS_LOG_DIR ?= $(CURDIR)/log/ros
unexport RMW_IMPLEMENTATION

.PHONY: setup demo test bench clean

setup: $(STAMP)

# pip install -e . also compiles the C kernel (rpr_flex_ros/model/kernel/*.c) in place.
$(STAMP): requirements.txt setup.py $(wildcard rpr_flex_ros/model/kernel/*)
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11) and "Python 3.11 is required, found " + sys.version.split()[0])'
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --disable-pip-version-check -r requirements.txt
	$(BIN)/python -m pip install -q --disable-pip-version-check --no-deps -e .
	touch $(STAMP)

# Into out/demo/ (untracked): the committed reference bags in bags/ stay as they are.
demo: setup
	$(BIN)/rpr-flex demo --output out/demo

test: setup
	$(BIN)/python -m pytest -q test

# The Exudyn baseline lives in its own venv (never mixed with the project's).
EXU_VENV := .venv-exudyn
$(EXU_VENV)/.installed: benchmarks/requirements-exudyn.txt
	test -x $(EXU_VENV)/bin/python || $(PYTHON) -m venv $(EXU_VENV)
	$(EXU_VENV)/bin/python -m pip install -q --disable-pip-version-check -r benchmarks/requirements-exudyn.txt
	touch $@

bench: setup $(EXU_VENV)/.installed
	$(BIN)/python benchmarks/bench_solver.py --exudyn $(EXU_VENV)/bin/python
	$(BIN)/python benchmarks/bench_recorder.py

clean:
	rm -rf $(VENV) $(EXU_VENV) build *.egg-info log rpr_flex_ros/model/_kernel*.so
