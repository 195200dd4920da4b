# Two commands: `make run` (the main job on the CPU) and `make test` (the test suite).
# Both create the virtual environment .venv on first use from pyproject.toml.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[dev]"
	touch $@

.PHONY: run test test-slow install
install: $(BIN)/.installed

run: $(BIN)/.installed
	$(BIN)/warp-ep reach --out outputs/reach

test: $(BIN)/.installed
	$(BIN)/python -m pytest

test-slow: $(BIN)/.installed
	$(BIN)/python -m pytest -m slow
