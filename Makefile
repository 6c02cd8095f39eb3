# Each target creates .venv and installs the project (with the solver and dev extras) when that
# has not happened yet or pyproject.toml changed, so on a fresh clone one command is enough.
# EXTRAS=scip,dev leaves out the commercial solvers' free editions (their tests then skip).
PYTHON ?= python3
EXTRAS ?= solvers,dev
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: test test-slow bench bench-sizes bench-scip bench-polish bench-editions lint library clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --upgrade pip
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[$(EXTRAS)]'
	touch $(STAMP)

lint: $(STAMP)
	$(BIN)/ruff check .

test: lint
	$(BIN)/python -m pytest -q

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow

bench: $(STAMP)
	$(BIN)/python benchmarks/energy.py --out results/energy_timing.md
	$(BIN)/python benchmarks/model_sizes.py --sizes 16 64 --repeats 3

# The README's tables (the 128x128 models take most of an hour to build and write 3 times).
bench-sizes: $(STAMP)
	$(BIN)/python benchmarks/model_sizes.py --sizes 16 64 128 --repeats 3 --out results/model_sizes.md

bench-polish: $(STAMP)
	$(BIN)/python benchmarks/polish.py --sizes 16 64 256 512 --repeats 3 --highs-up-to 64 --lbfgs-up-to 256 --out results/polish_methods.md

bench-scip: $(STAMP)
	$(BIN)/python benchmarks/scip_convexity.py --repeats 3 --time-limit 30 --out results/scip_convexity.md

bench-editions: $(STAMP)
	$(BIN)/python benchmarks/edition_limits.py --out results/edition_limits.md

library: $(STAMP)
	$(BIN)/bendbench library

clean:
	rm -rf $(VENV) build *.egg-info
