# drake_pinch: `make run` and `make test` set up a local virtual environment when it is missing.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: run test lint bench reproduce clean

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	touch $(STAMP)

run: $(STAMP)  ## the main job: the paper's 90° → 0° transition on the parallel object
	$(VENV)/bin/drake-pinch run paper-parallel --transition --out runs/paper-parallel-transition

test: $(STAMP)  ## the whole test suite (what CI runs)
	MPLBACKEND=Agg $(PY) -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/ruff check drake_pinch tests tools

bench: $(STAMP)
	$(PY) tools/bench.py

clean:
	rm -rf $(VENV) runs build *.egg-info
