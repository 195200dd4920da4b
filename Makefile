# Two commands: `make run` (the main job on the CPU) and `make test` (the test suite).
# Both create the virtual environment .venv on first use from pyproject.toml, pinned to the
# measured versions in constraints.txt.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

$(BIN)/.installed: pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt -e ".[dev]"
	touch $@

.PHONY: run test test-slow install
install: $(BIN)/.installed

# The main job: a 10,000-instance K x B x target sweep of 3-DOF reaches, then its report.
# A finished store is not redone; an interrupted one resumes (--resume).
run: $(BIN)/.installed
	$(BIN)/warp-ep sweep sweeps/reach_grid.toml --out outputs/reach_grid.zarr --resume
	$(BIN)/warp-ep report outputs/reach_grid.zarr

test: $(BIN)/.installed
	$(BIN)/python -m pytest

test-slow: $(BIN)/.installed
	$(BIN)/python -m pytest -m slow
