# The two commands of the README: `make demo` and `make test`. Both create .venv when missing.
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.dtwm-installed
# uv installs the requirements (tools/install_requirements.py: pip's own configuration, three
# times faster than pip on two cores); where it cannot be had (the line's leading `-`), pip does.
UV := uv==0.13.*
# Bytecode is written once, for the modules that are imported, under the venv (the source tree
# stays clean): the install compiles none (uv never does unasked, pip gets --no-compile), which
# skips every file of torch, transformers and the rest that is never imported.
export PYTHONPYCACHEPREFIX := $(CURDIR)/$(VENV)/pycache
# ... which needs bytecode writing on, whatever the calling shell says.
unexport PYTHONDONTWRITEBYTECODE

.PHONY: venv lint test test-failed test-fast demo train-default clean

$(STAMP): $(wildcard requirements*.txt) setup.py setup.cfg pyproject.toml package.xml $(wildcard scripts/* config/*.yaml)
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	-$(BIN)/pip install -q '$(UV)'
	$(BIN)/python tools/install_requirements.py -q -r requirements-dev.txt
	$(BIN)/pip install -q --no-compile --no-deps --no-build-isolation -e .
	$(BIN)/python tools/install_data_files.py
	touch $(STAMP)

venv: $(STAMP)

# Two pytest-xdist workers, one file each at a time (module fixtures built once): on two cores the
# suite's waits on DDS and child processes overlap (3.5 min instead of 6; tests/conftest.py gives
# each worker its own ROS domain and one OpenMP thread). TEST_WORKERS=0 runs it in one process.
TEST_WORKERS ?= 2
# --no-loadscope-reorder: files go out in collection order, longest first (tests/conftest.py
# LONG_FIRST), not by their number of tests.
XDIST := $(if $(filter 0,$(TEST_WORKERS)),,-n $(TEST_WORKERS) --dist loadfile --no-loadscope-reorder)

# pyflakes, pycodestyle and import order (pyproject.toml's [tool.ruff]); `ruff check --fix .` mends most.
lint: $(STAMP)
	$(BIN)/python -m ruff check .

test: $(STAMP)
	$(BIN)/python -m pytest -q $(XDIST) tests

# The tests the last run failed, once more, in one process (CI's second chance for a DDS or
# child-process timing flake on a loaded machine; a real failure fails twice).
test-failed: $(STAMP)
	$(BIN)/python -m pytest -q --last-failed --last-failed-no-failures none tests

# The half without DDS and without models (markers set in tests/conftest.py): seconds.
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q $(XDIST) -m "not ros and not slow" tests

demo: $(STAMP)
	$(BIN)/python -m dtwm_ros.demo --out demo_out

# Retrain the bundled tiny checkpoint (model/default/) on a synthetic corpus, CPU, <= 50 min (--max-minutes).
train-default: $(STAMP)
	$(BIN)/python -m dtwm_model.training.train_default --out model/default

clean:
	rm -rf demo_out build install log
