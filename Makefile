# visway: the two commands of the quick start are `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip

.PHONY: demo test lint typecheck unit quick bench install install-test clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip

$(VENV)/.installed: pyproject.toml | $(PY)
	$(PIP) install --quiet -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(PY)
	$(PIP) install --quiet -e '.[test,robots]'
	touch $(VENV)/.installed $@

install: $(VENV)/.installed
install-test: $(VENV)/.installed-test

demo: $(VENV)/.installed
	$(VENV)/bin/visway demo --out out

lint: $(VENV)/.installed-test
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

typecheck: $(VENV)/.installed-test
	$(VENV)/bin/mypy

unit: $(VENV)/.installed-test
	$(VENV)/bin/pytest -q

test: lint typecheck unit

# The suite without the long property and fuzz runs (marker `slow`); `make test` runs all.
quick: $(VENV)/.installed-test
	$(VENV)/bin/pytest -q -m 'not slow'

bench: | $(PY)
	$(PIP) install --quiet -e '.[test,bench]'
	cut -d' ' -f1-3 /proc/loadavg > benchmarks/bench.load
	$(VENV)/bin/pytest benchmarks -q -p no:cacheprovider --benchmark-min-rounds=5 \
		--benchmark-max-time=1.0 --benchmark-json=benchmarks/bench.json
	$(PY) -m benchmarks.report benchmarks/bench.json benchmarks/RESULTS.md

clean:
	rm -rf out .pytest_cache .mypy_cache .ruff_cache
