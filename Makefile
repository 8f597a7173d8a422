# Two commands do all set-up on a fresh clone: `make test` and `make demo`.
# Each creates .venv with python3 -m venv and installs what it needs.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
PIP := $(BIN)/pip install -q -c constraints.txt
SRC := uav_env baselines agents scripts tests
# ray[rllib] pins gymnasium to one release, so RLlib gets a venv of its own (inside .venv, so
# .gitignore and `make clean` cover it). It is the low end of the gymnasium range that
# pyproject.toml declares, .venv (whose gymnasium is the newest the range admits) the high end.
RLLIB_VENV := $(VENV)/rllib
RLLIB_BIN := $(RLLIB_VENV)/bin
RLLIB_PIP := $(RLLIB_BIN)/pip install -q -c constraints.txt
# The extras whose client libraries make test installs: a missing one is an error, not a skip.
REQUIRE := UAV_FORMATION_REQUIRE_CLIENTS

.PHONY: test test-fast demo lint format type bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

$(VENV)/.stamp-dev: pyproject.toml constraints.txt | $(BIN)/python
	$(PIP) -e '.[dev,ompl]'
	touch $@

$(VENV)/.stamp-clients: $(VENV)/.stamp-dev
	$(PIP) -e '.[dev,ompl,clients]'
	touch $@

$(RLLIB_BIN)/python: | $(BIN)/python
	$(PYTHON) -m venv $(RLLIB_VENV)
	$(RLLIB_BIN)/pip install -q --upgrade pip

$(RLLIB_VENV)/.stamp: pyproject.toml constraints.txt | $(RLLIB_BIN)/python
	$(RLLIB_PIP) -e '.[dev,ompl,clients,rllib]'
	touch $@

$(VENV)/.stamp-base: pyproject.toml constraints.txt | $(BIN)/python
	$(PIP) -e .
	touch $@

# CI runs exactly this: lint, types, then the whole suite on 2 workers at both ends of the
# gymnasium range: in .venv/rllib (gymnasium as ray[rllib] pins it; SB3, TorchRL, and RLlib
# on its own, as Ray's processes take both cores) and in .venv (the newest gymnasium; SB3 and
# TorchRL).
test: lint type $(VENV)/.stamp-clients $(RLLIB_VENV)/.stamp
	$(REQUIRE)=clients,rllib $(RLLIB_BIN)/python -m pytest -n 2 -q -m 'not rllib'
	$(REQUIRE)=clients,rllib $(RLLIB_BIN)/python -m pytest -q -m rllib
	$(REQUIRE)=clients $(BIN)/python -m pytest -n 2 -q -m 'not rllib'

test-fast: $(VENV)/.stamp-dev
	$(BIN)/python -m pytest -n 2 -q -m 'not slow'

demo: $(VENV)/.stamp-base
	$(BIN)/uav-formation demo --out runs/demo

lint: $(VENV)/.stamp-dev
	$(BIN)/ruff check $(SRC)
	$(BIN)/ruff format --check $(SRC)

format: $(VENV)/.stamp-dev
	$(BIN)/ruff format $(SRC)
	$(BIN)/ruff check --fix $(SRC)

# the clients extra too: agents.ppo is type-checked against stable-baselines3 and torch
type: $(VENV)/.stamp-clients
	$(BIN)/mypy

$(VENV)/.stamp-bench: $(VENV)/.stamp-dev
	$(PIP) -e '.[dev,ompl,bench]'
	touch $@

bench: $(VENV)/.stamp-bench
	$(BIN)/python scripts/bench_world.py
	$(BIN)/python scripts/bench_planners.py
	$(BIN)/python scripts/bench_env.py
	$(BIN)/python scripts/bench_flight.py

clean:
	rm -rf $(VENV) runs .pytest_cache .mypy_cache .ruff_cache
