# forcenet: two commands to start - `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-$(shell cat pyproject.toml | cksum | cut -d' ' -f1)
export MPLBACKEND := Agg

.PHONY: demo test test-all bench bench-quick lint format venv clean docs

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[dev]"
	rm -f $(VENV)/.installed-*; touch $(STAMP)

venv: $(STAMP)

## demo: set up .venv, reproduce the paper's quick preset, print where the report is
demo: $(STAMP)
	$(VENV)/bin/forcenet reproduce --preset quick --out runs/quick --html
	@echo "report: $(CURDIR)/runs/quick/report.html (also report.md, report.json)"

## test: set up .venv and run the whole test suite (slow tests excluded; see test-all),
## in TEST_JOBS processes (pytest-xdist; TEST_JOBS=0 runs in this process)
TEST_JOBS ?= 2
test: $(STAMP)
	$(PY) -m pytest -q -m "not slow" --timeout=900 -n $(TEST_JOBS) --dist loadfile

## test-all: every test, including the long physics runs marked slow
test-all: $(STAMP)
	$(PY) -m pytest -q --timeout=3600 -n $(TEST_JOBS) --dist loadfile

## bench: every benchmark at full size (long: tens of minutes on 2 cores), JSON in benchmarks/results/
bench: $(STAMP)
	mkdir -p benchmarks/results
	for b in benchmarks/bench_*.py; do \
	  n=$$(basename $$b .py); $(PY) $$b --json benchmarks/results/$$n.json || exit 1; done

## bench-quick: every benchmark at reduced size (a few minutes)
bench-quick: $(STAMP)
	mkdir -p benchmarks/results/quick
	$(PY) benchmarks/bench_engine.py --json benchmarks/results/quick/bench_engine.json \
	  --steps 500 --repeat 1 --prepare-n 1000 --skip-baseline --presets quick-hydrostatic
	$(PY) benchmarks/bench_pymunk.py --json benchmarks/results/quick/bench_pymunk.json \
	  --sizes 300 --steps 200 --max-steps 20000
	$(PY) benchmarks/bench_tails.py --json benchmarks/results/quick/bench_tails.json --n 10000
	$(PY) benchmarks/bench_stiffness.py --json benchmarks/results/quick/bench_stiffness.json \
	  --sizes 2000 --repeat 1
	$(PY) benchmarks/bench_graph.py --json benchmarks/results/quick/bench_graph.json \
	  --contacts 20000 --repeat 1
	$(PY) benchmarks/bench_io.py --json benchmarks/results/quick/bench_io.json \
	  --sizes 1000 --frames 5
	$(PY) benchmarks/bench_ensemble.py --json benchmarks/results/quick/bench_ensemble.json \
	  --n 200 --members 4

## docs: the site - user guides (docs/*.md, MyST) and API reference (autosummary + numpydoc) -
## in docs/_build/html, warnings are errors
docs: $(STAMP)
	rm -rf docs/_build docs/api/generated
	$(PY) -m sphinx -W --keep-going -b html -q -c docs/api docs docs/_build/html
	@echo "documentation: $(CURDIR)/docs/_build/html/index.html"

lint: $(STAMP)
	$(VENV)/bin/ruff check forcenet sims tests benchmarks examples
	$(VENV)/bin/ruff format --check forcenet sims tests benchmarks examples

format: $(STAMP)
	$(VENV)/bin/ruff format forcenet sims tests benchmarks examples
	$(VENV)/bin/ruff check --fix forcenet sims tests benchmarks examples

clean:
	rm -rf $(VENV) runs build *.egg-info docs/_build docs/api/generated
