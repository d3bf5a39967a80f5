# capscale — set-up, demo, tests, benchmarks, data and figures.
PY      ?= python3
VENV    ?= .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed

.PHONY: install demo test test-slow bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(STAMP)

install: $(STAMP)

## demo: install into .venv, then solve and print a small default case
demo: $(STAMP)
	$(BIN)/capscale demo

## test: the fast test suite (what CI runs)
test: $(STAMP)
	$(BIN)/python -m pytest -m "not slow" -q

## test-slow: long validation runs (convergence tables, reach)
test-slow: $(STAMP)
	$(BIN)/python -m pytest -m slow -q

## bench: single-threaded benchmarks (numbers quoted in notes)
bench: $(STAMP)
	NUMBA_NUM_THREADS=1 $(BIN)/python benchmarks/bench_solver.py

clean:
	find . -name '*.nbi' -delete -o -name '*.nbc' -delete
	rm -rf .pytest_cache build
