# Two commands set everything up on a fresh machine: `make solve` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install solve test lint export bench clean

install: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

solve: install
	$(BIN)/mountopt solve problems/oem.yaml

test: install
	$(BIN)/python -m pytest -q

export: install
	$(BIN)/mountopt export problems/oem.yaml --format all

bench: install
	$(BIN)/python benchmarks/bench.py

lint: install
	$(BIN)/ruff check mountopt tests
	$(BIN)/ruff format --check mountopt tests

clean:
	rm -rf $(VENV) build *.egg-info
