# Each target creates .venv when missing and installs the project into it first.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test bench bench-quick lint clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e ".[test,bench]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/kinesynth run scenarios/reach.yaml --out results/reach

test: $(STAMP)
	$(BIN)/ruff check kinesynth tests benchmarks examples
	$(BIN)/python -m pytest -q

# make bench: every benchmark (tens of minutes); make bench-quick (or make bench ARGS=--quick): under a minute
bench: $(STAMP)
	$(BIN)/python benchmarks/run_all.py $(ARGS)

bench-quick: $(STAMP)
	$(BIN)/python benchmarks/run_all.py --quick

lint: $(STAMP)
	$(BIN)/ruff check kinesynth tests benchmarks examples
	$(BIN)/ruff format --check kinesynth tests benchmarks examples

clean:
	rm -rf $(VENV) results
