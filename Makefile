# Two commands set everything up on a fresh machine: `make solve` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install solve test test-all lint export bench reproduce clean

install: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

solve: install
	$(BIN)/mountopt solve problems/oem.yaml

test: install
	$(BIN)/python -m pytest -q -n 2 -m "not slow"

test-all: install
	$(BIN)/python -m pytest -q -n 2

# Every table and figure of the paper's studies, and the optimization, into results/oem/;
# the 13-DOF vehicle's modes before and after its optimization into results/vehicle13/.
OEM := problems/oem.yaml
OUT := results/oem
VEHICLE := problems/vehicle13.yaml
VEHICLE_OUT := results/vehicle13
reproduce: install
	for variant in 6dof 9dof 12dof; do \
	  $(BIN)/mountopt modes $(OEM) --variant $$variant --out $(OUT) > /dev/null; done
	$(BIN)/mountopt compare $(OEM) --out $(OUT)
	$(BIN)/mountopt sweep $(OEM) --out $(OUT)
	$(BIN)/mountopt sensitivity $(OEM) --method local --positions --out $(OUT)
	$(BIN)/mountopt sensitivity $(OEM) --method sobol --samples 1024 --out $(OUT)
	$(BIN)/mountopt frf $(OEM) --excitation idle --variants 6dof,12dof --loss-factor 0.1 --out $(OUT)
	$(BIN)/mountopt static $(OEM) --variant 6dof --out $(OUT)
	$(BIN)/mountopt tra $(OEM) --out $(OUT)
	$(BIN)/mountopt isolation $(OEM) --excitation idle_to_drive --out $(OUT)
	$(BIN)/mountopt solve $(OEM) --out $(OUT)
	$(BIN)/mountopt solve $(OEM) --solver sqpmethod --out $(OUT)/sqpmethod
	$(BIN)/mountopt pareto $(OEM) --out $(OUT)
	$(BIN)/mountopt modes $(VEHICLE) --out $(VEHICLE_OUT) > /dev/null
	$(BIN)/mountopt solve $(VEHICLE) --out $(VEHICLE_OUT)
	$(BIN)/mountopt modes $(VEHICLE_OUT)/optimized.yaml --out $(VEHICLE_OUT)/after > /dev/null
	$(BIN)/mountopt robustness $(OEM) --design $(OUT)/optimized.yaml --samples 100000 --corners --out $(OUT) > /dev/null
	$(BIN)/mountopt solve $(OEM) --robust worst_case --out $(OUT)/robust > /dev/null
	$(BIN)/mountopt robustness $(OEM) --design $(OUT)/robust/optimized.yaml --samples 100000 --corners --out $(OUT)/robust > /dev/null
	$(BIN)/mountopt solve $(OEM) --robust sigma --out $(OUT)/robust_sigma > /dev/null

export: install
	$(BIN)/mountopt export problems/oem.yaml --format all

bench: install
	$(BIN)/python benchmarks/bench.py

lint: install
	$(BIN)/ruff check mountopt tests benchmarks
	$(BIN)/ruff format --check mountopt tests benchmarks

clean:
	rm -rf $(VENV) build *.egg-info
