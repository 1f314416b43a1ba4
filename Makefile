# The two commands of the README: `make demo` and `make test`. Both create .venv when missing.
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.dtwm-installed
export PYTHONDONTWRITEBYTECODE := 1

.PHONY: venv test test-fast demo train-default clean

$(STAMP): requirements.txt requirements-dev.txt setup.py setup.cfg package.xml $(wildcard scripts/* config/*.yaml)
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -r requirements-dev.txt
	$(BIN)/pip install -q --no-deps --no-build-isolation -e .
	$(BIN)/python tools/install_data_files.py
	touch $(STAMP)

venv: $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest -q tests

# The half without DDS and without models (markers set in tests/conftest.py): seconds.
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not ros and not slow" tests

demo: $(STAMP)
	$(BIN)/python -m dtwm_ros.demo --out demo_out

# Retrain the bundled tiny checkpoint (model/default/) on a synthetic corpus, CPU, <= 28 min (--max-minutes).
train-default: $(STAMP)
	$(BIN)/python -m dtwm_model.train_default --out model/default

clean:
	rm -rf demo_out build install log
