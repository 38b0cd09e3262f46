# Everything a user needs on a fresh machine: `make demo` and `make test`.
# Both build the virtualenv in .venv and reuse it while pyproject.toml is unchanged.

# pyenv machines need the version named; elsewhere python3.12 is simply on PATH.
export PYENV_VERSION ?= $(shell pyenv versions --bare 2>/dev/null | grep -m1 '^3\.12')
PYTHON ?= python3.12
VENV := .venv
STAMP := $(VENV)/.installed

# Offscreen rendering through EGL (Mesa llvmpipe on CPU machines, the driver on GPU machines).
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl
export HF_HUB_DISABLE_XET ?= 1
export TOKENIZERS_PARALLELISM ?= false

# Two test processes, one test file each at a time (module fixtures are built once): on a 2-core machine
# one process's interpreter start-ups and simulator builds overlap the other's work. Files go out in
# collection order, slow files first (tests/conftest.py), not xdist's default of most tests first.
# TEST_WORKERS=0 runs everything in this process. The run ends with its 15 slowest setups and calls: where the
# suite's time goes on the machine that ran it (the suite's budget is set on the slowest 2-core kind).
TEST_WORKERS ?= 2
PYTEST_ARGS ?=
DEMO_ARGS ?=

.PHONY: venv test lint demo bench clean

venv: $(STAMP)

# uv installs the venv: it resolves to the same packages as pip and installs them in under a minute where pip
# takes minutes, most of its time spent unpacking and byte-compiling one file after another. It compiles the
# bytecode at install, as pip does: where PYTHONDONTWRITEBYTECODE is set nothing else would, and every
# console script would compile LeRobot's whole import tree again at each start. uv is itself installed from
# PyPI into the venv. It does not read pip.conf: behind a package mirror set UV_DEFAULT_INDEX, or install
# with pip alone (INSTALLER=pip).
INSTALLER ?= uv

$(STAMP): pyproject.toml
	@test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
ifeq ($(INSTALLER),uv)
	$(VENV)/bin/python -m pip install -q 'uv>=0.5'
	$(VENV)/bin/uv pip install -q --python $(VENV)/bin/python --compile-bytecode -e '.[all,test]'
else ifeq ($(INSTALLER),pip)
	$(VENV)/bin/python -m pip install -q --upgrade pip
	$(VENV)/bin/python -m pip install -q -e '.[all,test]'
else
	$(error INSTALLER must be uv or pip, not '$(INSTALLER)')
endif
	@touch $@

test: $(STAMP)
	$(VENV)/bin/python -m pytest -q -n $(TEST_WORKERS) --dist loadfile --no-loadscope-reorder --durations=15 $(PYTEST_ARGS)

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests benchmarks examples
	$(VENV)/bin/ruff format --check src tests benchmarks examples

demo: $(STAMP)
	$(VENV)/bin/python examples/demo.py $(DEMO_ARGS)

bench: $(STAMP)
	$(VENV)/bin/python benchmarks/train_step.py
	$(VENV)/bin/python benchmarks/inference.py
	$(VENV)/bin/python benchmarks/sim_step.py
	$(VENV)/bin/python benchmarks/encoder_flops.py

clean:
	rm -rf $(VENV) outputs
