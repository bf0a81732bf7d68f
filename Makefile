# `make test` and `make validate` do their own set-up on a fresh machine.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
FS     := $(VENV)/bin/finite-screw
STAMP  := $(VENV)/.installed

.PHONY: install test validate bench sweep-tests clean

install: $(STAMP)

# torch is pinned to the CPU build that lies on this machine's disk; an
# unpinned torch would pull a CUDA build of several GB.
$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[all]'
	touch $(STAMP)

test: $(STAMP)
	$(PY) -m pytest -q

# The main job: every example-robot-data robot, >= 1000 configurations each,
# regenerating results/agreement.*; then the per-robot sweep tests.
validate: $(STAMP)
	$(FS) validate --robots all --configs 1000 --out results
	$(PY) -m pytest -q -m sweep

bench: $(STAMP)
	$(FS) bench --out results

clean:
	rm -rf $(VENV) build *.egg-info
