# crazyland: two commands on a fresh machine.
#   make bench   creates .venv, installs, runs the benchmark on the embedded defaults
#   make test    creates .venv if needed, runs the tests
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
# headless rendering for MuJoCo (EGL); set MUJOCO_GL yourself to override
export MUJOCO_GL ?= egl

.PHONY: install bench test test-slow lint perf clean

$(STAMP): pyproject.toml setup.py $(wildcard suite/csrc/*)
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	# torch first, pinned to its CPU build (docs/design.md: installing)
	$(BIN)/python -m pip install --quiet torch==2.13.0
	$(BIN)/python -m pip install --quiet -e '.[rl,gym,viz,data,dev,cluster,bench]'
	touch $(STAMP)

install: $(STAMP)

# writes bench-results/ (untracked): a fresh clone stays clean; `crazyland bench
# --update-board` refreshes the committed leaderboard/
bench: $(STAMP)
	$(BIN)/crazyland bench

test: $(STAMP)
	$(BIN)/python -m pytest -q

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports --no-cache
	$(BIN)/python .ci/archmetrics.py --check
	$(BIN)/mypy

perf: $(STAMP)
	$(BIN)/crazyland perf --json bench-results/perf.json

clean:
	rm -rf $(VENV) build *.egg-info suite/_quadrotor*.so
