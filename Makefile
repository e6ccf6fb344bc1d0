# forcenet: two commands to start - `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-$(shell cat pyproject.toml | cksum | cut -d' ' -f1)
export MPLBACKEND := Agg

.PHONY: demo test test-all bench lint format venv clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[all]"
	rm -f $(VENV)/.installed-*; touch $(STAMP)

venv: $(STAMP)

## demo: set up .venv, reproduce the paper's quick preset, print where the report is
demo: $(STAMP)
	$(VENV)/bin/forcenet reproduce --preset quick --out runs/quick
	@echo "report: $(CURDIR)/runs/quick/report.md"

## test: set up .venv and run the whole test suite (slow tests excluded; see test-all)
test: $(STAMP)
	$(PY) -m pytest -q -m "not slow" --timeout=900

## test-all: every test, including the long physics runs marked slow
test-all: $(STAMP)
	$(PY) -m pytest -q --timeout=3600

bench: $(STAMP)
	mkdir -p benchmarks/results
	for b in benchmarks/bench_*.py; do \
	  n=$$(basename $$b .py); $(PY) $$b --json benchmarks/results/$$n.json || exit 1; done

lint: $(STAMP)
	$(VENV)/bin/ruff check forcenet sims tests benchmarks examples
	$(VENV)/bin/ruff format --check forcenet sims tests benchmarks examples

format: $(STAMP)
	$(VENV)/bin/ruff format forcenet sims tests benchmarks examples
	$(VENV)/bin/ruff check --fix forcenet sims tests benchmarks examples

clean:
	rm -rf $(VENV) runs build *.egg-info
