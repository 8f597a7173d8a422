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

# make test installs .venv/rllib's libraries while it makes .venv, and the project itself after
# .venv's: two editable installs of one tree at once would both rewrite uav_formation.egg-info.
# REQUIREMENTS prints the project's requirements and those of the extras it is given.
REQUIREMENTS := $(RLLIB_BIN)/python -c 'import sys, tomllib; \
	p = tomllib.load(open("pyproject.toml", "rb"))["project"]; \
	reqs = p["dependencies"] + [r for e in sys.argv[1:] for r in p["optional-dependencies"][e]]; \
	print("\n".join(r for r in reqs if not r.startswith(p["name"])))'

$(RLLIB_VENV)/.stamp-deps: pyproject.toml constraints.txt | $(RLLIB_BIN)/python
	$(REQUIREMENTS) dev ompl clients rllib > $(RLLIB_VENV)/requirements.txt
	$(RLLIB_PIP) -r $(RLLIB_VENV)/requirements.txt
	touch $@

$(RLLIB_VENV)/.stamp: $(RLLIB_VENV)/.stamp-deps | $(VENV)/.stamp-clients
	$(RLLIB_PIP) --no-deps -e .
	touch $@

$(VENV)/.stamp-base: pyproject.toml constraints.txt | $(BIN)/python
	$(PIP) -e .
	touch $@

# The tests that depend on the gymnasium release or on RLlib: gymnasium's code (spaces:
# sample, contains, seeding; data_equivalence) does work in them, or a library built on it
# does. These are PettingZoo's own API suites on the env (tests/env/test_api.py: parallel and
# AEC API, seeding, max_cycles, state, render, BlackDeath and SuperSuit's vector env; the same
# suites on v2 in test_v2.py) and the RL libraries on the env (tests/clients: SB3 + SuperSuit,
# TorchRL, RLlib, the gymnasium range check; tests/agents and tests/cli/test_train.py: SB3
# through agents), i.e. every test marked clients or rllib. A test module or function outside
# this list that uses one of them fails tests/clients/test_gymnasium_range.py. The rest of the
# suite touches gymnasium only through the env's Box spaces (built, sampled) and
# data_equivalence, which the API suites exercise at both ends.
GYMNASIUM_TESTS := tests/clients tests/env/test_api.py tests/agents tests/cli/test_train.py \
	tests/env/test_v2.py::test_pettingzoo_suites_pass_on_v2

# CI runs exactly this: lint and types (while .venv/rllib installs: two jobs), then the whole
# suite once on 2 workers in .venv (the newest gymnasium; SB3, TorchRL), then in .venv/rllib
# (gymnasium as ray[rllib] pins it, the low end of the range) the tests that depend on the
# gymnasium release, and the rllib tests on their own, as Ray's processes take both cores.
# --dist loadgroup: the tests of one xdist_group (they share expensive runs) on one worker.
test:
	$(MAKE) --no-print-directory -j2 --output-sync=target lint type $(RLLIB_VENV)/.stamp
	$(REQUIRE)=clients $(BIN)/python -m pytest -n 2 --dist loadgroup -q -m 'not rllib'
	$(REQUIRE)=clients,rllib $(RLLIB_BIN)/python -m pytest -n 2 --dist loadgroup -q -m 'not rllib' $(GYMNASIUM_TESTS)
	$(REQUIRE)=clients,rllib $(RLLIB_BIN)/python -m pytest -q -m rllib tests/clients

test-fast: $(VENV)/.stamp-dev
	$(BIN)/python -m pytest -n 2 --dist loadgroup -q -m 'not slow'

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
