# Two commands do all set-up on a fresh clone: `make test` and `make demo`.
# Each creates .venv with python3 -m venv and installs what it needs.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
PIP := $(BIN)/pip install -q -c constraints.txt
SRC := uav_env baselines agents scripts tests

.PHONY: test test-fast demo lint format type bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

$(VENV)/.stamp-dev: pyproject.toml constraints.txt | $(BIN)/python
	$(PIP) -e '.[dev,ompl]'
	touch $@

$(VENV)/.stamp-base: pyproject.toml constraints.txt | $(BIN)/python
	$(PIP) -e .
	touch $@

# CI runs exactly this: lint, types, then the whole suite on 2 workers.
test: lint type
	$(BIN)/python -m pytest -n 2 -q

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

type: $(VENV)/.stamp-dev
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
