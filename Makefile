PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-test

.PHONY: demo test bench lint clean venv validation-ch6

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@ $(VENV)/.installed

venv: $(VENV)/.installed

demo: $(VENV)/.installed
	$(BIN)/seaway run scenarios/six_ship_encounter.yaml --out out/demo --animate

test: $(STAMP)
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python benchmarks/run_all.py

# chapter 6: a thruster fails during an encounter, (a) MPCC, (b) adapted MPCC, (c) RAMPC;
# regenerates docs/validation-ch6.md (hours on 2 cores at the default 108 runs per planner)
validation-ch6: $(STAMP)
	$(BIN)/python benchmarks/validation_ch6.py --jobs 2 $(ARGS)

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks

clean:
	rm -rf out .pytest_cache
