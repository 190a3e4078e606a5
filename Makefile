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

# The suite in two phases: everything in parallel (pytest.ini: -n 2) but the tests that measure
# the node's timing, then those alone (-n 0), so the parallel suite's diagnosis fits do not take
# the cores the simulator's loop needs. CI exports RIDE7DOF_STRICT_TIMING=1 (.ci/run).
TIMING_TESTS := test/test_node_fuzz.py test/test_node_load.py
test: $(STAMP)
	$(PY) -m pytest $(addprefix --ignore=,$(TIMING_TESTS))
	$(PY) -m pytest -n 0 $(TIMING_TESTS)

lint: $(STAMP)
	$(PY) -m flake8 ride7dof_ros test bench

bench: $(STAMP)
	$(PY) bench/offline.py
	$(PY) bench/realtime.py
	$(PY) bench/gap_benchmark.py

clean:
	rm -rf $(VENV) build install log out .pytest_cache
