# `make test` and `make validate` do their own set-up on a fresh machine.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
FS     := $(VENV)/bin/finite-screw
STAMP  := $(VENV)/.installed

.PHONY: install test validate bench sweep-tests clean corpus peers

install: $(STAMP)

# torch is pinned to the CPU build that lies on this machine's disk; an
# unpinned torch would pull a CUDA build of several GB.
# setup.py builds the C call path (finite_screw/evaluators/numba/_fastcall.c) in place.
$(STAMP): pyproject.toml setup.py finite_screw/evaluators/numba/_fastcall.c
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[all]'
	touch $(STAMP)

test: $(STAMP)
	$(PY) -m pytest -q

# The main job: every example-robot-data robot, >= 1000 configurations each,
# against every peer (Pinocchio, pytorch-kinematics, MuJoCo, Drake; every pair,
# in 2 worker processes) (results/agreement.*), the group
# laws over 1e5 random screws, the float32 error of the torch backend, the
# per-robot sweep tests, the MJCF/SDF corpus against MuJoCo and Drake, the
# second-order quantities against Pinocchio, and results/README.md, the summary of all of it.
# The corpus packages ship the MJCF/URDF files of the corpus sweep; only
# their XML is needed, so they are installed without their dependencies
# (which is why this is a target and not a pip extra).
CORPUS_STAMP := $(VENV)/.corpus
corpus: $(CORPUS_STAMP)
$(CORPUS_STAMP): $(STAMP)
	$(PY) -m pip install -q --no-deps dm-control gymnasium-robotics gymnasium robosuite robosuite-models
	touch $(CORPUS_STAMP)

# The scoreboard's peers (pybullet, roboticstoolbox, kinpy, ikpy, yourdfpy, urchin,
# pytransform3d, mjx: docs/peers.md), for validate and bench only; torch stays the CPU build.
PEERS_STAMP := $(VENV)/.peers
peers: $(PEERS_STAMP)
$(PEERS_STAMP): $(STAMP)
	$(PY) -m pip install -q -e '.[peers]' torch==2.13.0
	touch $(PEERS_STAMP)

validate: $(STAMP) $(CORPUS_STAMP) $(PEERS_STAMP)
	$(FS) validate --robots all --configs 1000 --peers pinocchio,pytorch-kinematics,mujoco,drake --jobs 2 --out results
	$(PY) -m finite_screw.validation.core_residuals --cases 100000 --seed 0 --out results
	$(PY) -m finite_screw.validation.float32_error --out results
	$(PY) -m pytest -q -m sweep
	$(PY) -m finite_screw.validation.corpus --configs 20 --out results
	$(PY) -m finite_screw.validation.second_order --configs 1000 --out results
	$(PY) -m finite_screw.validation.closed_loops --out results
	# Every installed peer on every robot; its exit code flags the libraries' own defects
	# (yourdfpy's), which the scoreboard attributes: the scoreboard fails on an unattributed one.
	$(FS) validate --robots all --configs 100 --peers all --jobs 2 --out results/scoreboard || true
	# The summary is written either way; the scoreboard's exit status is validate's.
	$(PY) -m finite_screw.validation.scoreboard --out results --sweep results/scoreboard; \
	  status=$$?; $(PY) -m finite_screw.validation.summarize; exit $$status

bench: $(STAMP) $(PEERS_STAMP)
	$(FS) bench --out results
	$(PY) -m finite_screw.validation.summarize

clean:
	rm -rf $(VENV) build *.egg-info finite_screw/evaluators/numba/_fastcall*.so
