# The two commands of the README: `make reproduce` and `make test`.
# Each creates .venv from environment.txt when it is missing or out of date
# (quick when it is there), installs mirrorlab into it, then runs its job.

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.mirrorlab-installed
NBVAL := --nbval --nbval-sanitize-with tests/nbval_sanitize.cfg --nbval-cell-timeout 600

.PHONY: reproduce test test-fast bench notebooks student-copy course clean-venv

$(STAMP): environment.txt pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info[:2] == (3, 11) else "mirrorlab needs Python 3.11 (pybullet has wheels up to 3.11): install it, or run make PYTHON=/path/to/python3.11")'
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -r environment.txt
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $(STAMP)

## reproduce: evaluate the shipped checkpoints, write figures/results.md and the figures
reproduce: $(STAMP)
	$(BIN)/python -m mirrorlab reproduce

## test: the whole suite, nbval on every notebook included
# one torch/OpenMP thread per process: two test workers (and their notebook kernels)
# share 2 cores, and oversubscribed OpenMP threads spin instead of working; the
# notebooks' stored outputs were made with one thread too; and in float32 (MIRRORLAB_BF16=0): bfloat16
# convolutions shift printed errors by a tenth of a millimetre, and which one a CPU runs depends on the CPU
test: $(STAMP)
	$(BIN)/lint-imports
	OMP_NUM_THREADS=1 MIRRORLAB_BF16=0 $(BIN)/python -m pytest -n 2 --dist loadscope --no-loadscope-reorder tests notebooks $(NBVAL)

## test-fast: the unit tests only, without the notebooks
test-fast: $(STAMP)
	$(BIN)/python -m pytest -n 2 tests

## bench: speed benchmark (env-only ceiling, mirrorlab PPO, Stable-Baselines3 PPO)
bench: $(STAMP)
	$(BIN)/python benchmarks/speed.py

## notebooks: re-run every notebook in place, storing its outputs (their pictures in a 256-colour palette)
notebooks: $(STAMP)
	OMP_NUM_THREADS=1 MIRRORLAB_BF16=0 $(BIN)/python -m jupyter nbconvert --to notebook --execute --inplace notebooks/*.ipynb
	$(BIN)/python -m mirrorlab.course.images notebooks/*.ipynb

## student-copy: the notebooks with their solutions replaced by `raise NotImplementedError()`, in student/
student-copy: $(STAMP)
	$(BIN)/python -m mirrorlab student-copy student

## course: the student copy (above), opened in JupyterLab: the notebooks a learner works in.
# The solved notebooks in notebooks/ stay the reference that nbval tests. JupyterLab refuses to start as root
# (most containers) without --allow-root, so it gets that flag when `id -u` is 0 (LAB_USER_ID=... to override).
LAB_USER_ID ?= $(shell id -u)
course: student-copy
	$(BIN)/jupyter lab student/$(if $(filter 0,$(LAB_USER_ID)), --allow-root,)

clean-venv:
	rm -rf $(VENV)
