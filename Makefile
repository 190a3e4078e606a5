# Two commands for a new user: `make demo` and `make test`. Each sets up .venv by itself.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test venv lint bench clean

venv: $(STAMP)

$(STAMP): requirements.txt requirements-test.txt setup.py package.xml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q -r requirements-test.txt
	$(PY) -m pip install -q --no-deps -e .
	touch $(STAMP)

demo: $(STAMP)
	$(PY) -m ride7dof_ros.demo

test: $(STAMP)
	$(PY) -m pytest

lint: $(STAMP)
	$(PY) -m flake8 ride7dof_ros test bench

bench: $(STAMP)
	$(PY) bench/offline.py
	$(PY) bench/realtime.py
	$(PY) bench/gap_benchmark.py

clean:
	rm -rf $(VENV) build install log out .pytest_cache
