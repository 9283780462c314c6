# The two commands of a fresh machine: `make demo` (main job) and `make test` (tests).
# Both create .venv first when it is missing (Python 3.11, pinned requirements.txt).
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# Localhost-only DDS (no multicast out of eth0), fast discovery (the Fast DDS profile cuts
# ~3 s to ~0.3 s), logs out of $HOME (rclpy.init fails when HOME is unset without it).
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export FASTRTPS_DEFAULT_PROFILES_FILE := $(CURDIR)/msg_config/fast_announce.xml
export ROS_LOG_DIR ?= $(CURDIR)/log/ros
unexport RMW_IMPLEMENTATION

.PHONY: setup demo closedloop closedloop-bags test test-quick lint bench clean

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

# The closed-loop study through the nodes (the simulator running each law in its own loop)
# into out/closedloop; closedloop-bags regenerates the committed study, bags/closedloop.
closedloop: setup
	$(BIN)/rpr-flex closedloop --output out/closedloop

closedloop-bags: setup
	$(BIN)/rpr-flex closedloop --output bags/closedloop

test: setup
	$(BIN)/python -m pytest -q test

# The quick tier (about a minute on a quiet machine): physics and CLI, no ROS process, no
# long run (pytest markers ros and slow, setup.cfg).
test-quick: setup
	$(BIN)/python -m pytest -q -m "not ros and not slow" test

# pyflakes, pycodestyle and PEP 257 docstrings (ruff.toml).
lint: setup
	$(BIN)/ruff check .

# The Exudyn baseline lives in its own venv (never mixed with the project's).
EXU_VENV ?= .venv-exudyn
$(EXU_VENV)/.installed: benchmarks/requirements-exudyn.txt
	test -x $(EXU_VENV)/bin/python || $(PYTHON) -m venv $(EXU_VENV)
	$(EXU_VENV)/bin/python -m pip install -q --disable-pip-version-check -r benchmarks/requirements-exudyn.txt
	touch $@

# docs/performance.md from one run of the benchmarks on this machine (each figure beside its
# same-run baseline, Exudyn's for the solver, `uptime` per benchmark): solver and closed-loop
# cost, the error budget of the 3-RPR, pipeline, lockstep, sweep, recorder. ~20-30 min.
bench: setup $(EXU_VENV)/.installed
	$(BIN)/python benchmarks/performance_page.py --exudyn $(EXU_VENV)/bin/python --output docs/performance.md

clean:
	rm -rf $(VENV) $(EXU_VENV) build *.egg-info log rpr_flex_ros/model/_kernel*.so
