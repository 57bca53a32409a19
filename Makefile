# Set-up, demo and tests. Each target creates .venv and installs what it needs.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   ?= .venv
# The CPU build of torch 2.13.0; override for a CUDA machine, e.g. make TORCH="torch>=2.2" test
TORCH  ?= torch==2.13.0
EXTRAS ?= dev,mo,bench,deploy
BIN     = $(VENV)/bin
# pytest worker processes (pytest-xdist); 1 runs the suite in one process
WORKERS ?= 2

.PHONY: install table demo test test-heavy test-all lint format clean

$(BIN)/.installed: pyproject.toml Makefile
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q "$(TORCH)"
	$(BIN)/python -m pip install -q -e ".[$(EXTRAS)]"
	touch $@

install: $(BIN)/.installed

# Ray for the heavy tests (the Ray clusters) and `mujoco_table.py --ray`
$(BIN)/.installed-ray: $(BIN)/.installed
	$(BIN)/python -m pip install -q -e ".[ray]"
	touch $@

table: install  ## the main job: the MuJoCo comparison table on the smoke budget
	$(BIN)/python examples/mujoco_table.py --budget smoke --out results/smoke $(ARGS)

demo: install  ## the core alone: per-component returns and dynamic weights on Hopper-v5
	$(BIN)/rewdecomp demo $(ARGS)

test: install  ## the default (fast) test suite
	$(BIN)/python -m pytest -q -n $(WORKERS) --dist worksteal $(ARGS)

test-heavy: install $(BIN)/.installed-ray  ## the end-to-end runs: trainings, command lines, resumed runs, grids, Ray clusters (CI runs them)
	$(BIN)/python -m pytest -q -n $(WORKERS) -m heavy $(ARGS)

test-all: install $(BIN)/.installed-ray  ## every test, the slow and heavy ones included
	$(BIN)/python -m pytest -q -n $(WORKERS) -m "slow or heavy or not slow" $(ARGS)

lint: install
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: install
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

clean:
	rm -rf $(VENV) *.egg-info .pytest_cache .ruff_cache
