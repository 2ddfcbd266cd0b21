# Two entry points on a fresh machine: `make demo` (simulated mission, live tree view) and `make test`.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
# Each install has its own stamp: the demo needs only the runtime; tests, lint, benchmarks and fuzzing
# need the dev, Ray and Stable-Baselines3 extras too, so `make test` after `make demo` adds them.
RUNTIME := $(VENV)/.installed-runtime
DEV := $(VENV)/.installed-dev

.PHONY: install demo test fuzz lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(RUNTIME): pyproject.toml constraints.txt Makefile | $(BIN)/python
	$(BIN)/python -m pip install -q -c constraints.txt -e .
	touch $(RUNTIME)

$(DEV): pyproject.toml constraints.txt Makefile | $(BIN)/python
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[dev,ray,sb3]'
	touch $(DEV) $(RUNTIME)

install: $(DEV)

demo: $(RUNTIME)
	$(BIN)/bt-nav run trees/encinitas_low.yaml --seed 25 --speed 20x

lint: $(DEV)
	$(BIN)/ruff check bt_nav tests benchmarks
	$(BIN)/ruff format --check bt_nav tests benchmarks
	$(BIN)/mypy bt_nav
	$(BIN)/lint-imports

test: lint
	$(BIN)/pytest -n auto

# Hours of fresh random examples (HYPOTHESIS_PROFILE=fuzz, tests/fuzzing.py); failures stay in .hypothesis/.
fuzz: $(DEV)
	HYPOTHESIS_PROFILE=fuzz $(BIN)/pytest -p no:xdist -x tests/test_driver_fuzz.py

bench: $(DEV)
	for b in benchmarks/*.py; do $(BIN)/python $$b; done

clean:
	rm -rf $(VENV) build *.egg-info
