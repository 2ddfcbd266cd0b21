# Two entry points on a fresh machine: `make demo` (simulated mission, live tree view) and `make test`.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install demo test fuzz lint bench clean

$(STAMP): pyproject.toml constraints.txt Makefile
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[dev,ray,sb3]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/bt-nav run trees/encinitas_low.yaml --seed 25 --speed 20x

lint: $(STAMP)
	$(BIN)/ruff check bt_nav tests benchmarks
	$(BIN)/ruff format --check bt_nav tests benchmarks
	$(BIN)/mypy bt_nav
	$(BIN)/lint-imports

test: lint
	$(BIN)/pytest -n auto

# Hours of fresh random examples (HYPOTHESIS_PROFILE=fuzz, tests/fuzzing.py); failures stay in .hypothesis/.
fuzz: $(STAMP)
	HYPOTHESIS_PROFILE=fuzz $(BIN)/pytest -p no:xdist -x tests/test_driver_fuzz.py

bench: $(STAMP)
	for b in benchmarks/*.py; do $(BIN)/python $$b; done

clean:
	rm -rf $(VENV) build *.egg-info
