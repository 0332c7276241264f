# parawrist: install into a local virtualenv and run the main job, the tests or the benchmarks.
#
#   make demo    create $(VENV) if missing, install the package, run the sentry scenario (out/sentry/)
#   make warmup  install, then compile the kinematics kernels once (numba's cache), saying which
#   make test    create $(VENV) if missing, install the package with its `test` extra at the tested
#                versions (constraints.txt), run pytest
#   make test-stored   the tests of numbers stored on disk again, on the maths library's other code paths
#   make bench   run the benchmarks (`python -m benchmarks`)
#   make lint    ruff (style and errors) and mypy (types), configured in pyproject.toml
#   make smoke   the benchmarks and studies in --quick mode: they run, nothing is timed against a target
#   make constraints   write constraints.txt: the versions installed in $(VENV) (after a green `make test`)
#   make clean   remove build leftovers, caches and the install stamps (keeps $(VENV))
#   make distclean   clean, and remove $(VENV) too
#
# Dependencies live in pyproject.toml only, as ranges.  The test target installs `.[test]` within
# them at the versions CI tested, pinned in constraints.txt (`pip install -c`); `demo` installs the
# plain ranges, as a user's `pip install` does.  When the tests need more optional dependencies
# (mujoco, dask, pymoo, scikit-fuzzy, ...), add them to the `test` extra there (directly, or as
# "parawrist[mujoco,dask]"), not here, then `make constraints`.  A stamp file per install depends on
# pyproject.toml (and constraints.txt), so editing them reinstalls on the next run.

PY ?= python3
VENV ?= .venv

BIN := $(VENV)/bin
PIP := $(BIN)/python -m pip
export PIP_DISABLE_PIP_VERSION_CHECK := 1
export PIP_ROOT_USER_ACTION := ignore

.PHONY: all demo warmup test test-stored bench lint smoke check constraints clean distclean
.DEFAULT_GOAL := demo

all: test demo

# The virtualenv itself (only if missing: an existing one is reused).
$(BIN)/python:
	$(PY) -m venv $(VENV)

# The package alone (editable): what `demo` and `bench` need.
$(VENV)/.stamp-install: pyproject.toml | $(BIN)/python
	$(PIP) install -q -e .
	@touch $@

# The package with the test extra, at the tested versions.
$(VENV)/.stamp-test: pyproject.toml constraints.txt | $(BIN)/python
	$(PIP) install -q -c constraints.txt -e '.[test]'
	@touch $@

# The main job: every controller on every sentry scenario variant (paper §9), under a minute.
demo: $(VENV)/.stamp-install
	$(BIN)/parawrist sentry --out out/sentry --progress
	@echo "report: out/sentry/report.html"

# Compile (or load from numba's cache) the kernels of the kinematics once, naming each module compiled
# (parawrist._core.jit.report_compiles); `parawrist ... --progress` names them too.
warmup: $(VENV)/.stamp-install
	$(BIN)/python -c "import sys; from parawrist._core import jit; jit.report_compiles(sys.stderr); \
	import parawrist as pw; d = pw.Design.preset('paper-optimized'); q = [0.1, 0.05, 0.0]; legs = pw.ik(d, q); \
	pw.fk(d, legs); pw.fk_all(d, legs); pw.jacobian(d, q); print('parawrist: kernels ready', file=sys.stderr)"

# pytest's own exit status is make's (5 = no tests collected is a failure).
test: $(VENV)/.stamp-test
	$(BIN)/python -m pytest

# The tests that compare with numbers stored on disk (marker stored_numbers, tolerance
# STORED_REL_TOL in tests/conftest.py), again on the maths library's other code paths: glibc's libm
# without its AVX2/FMA versions of sin, cos, ..., and numba's code for a generic CPU, compiled into a
# cache of its own (removed after) so that it neither reuses nor replaces the host's.
test-stored: $(VENV)/.stamp-test
	GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2 $(BIN)/python -m pytest -m stored_numbers
	cache=$$(mktemp -d) && trap 'rm -rf "$$cache"' EXIT && \
	    NUMBA_CPU_NAME=generic NUMBA_CACHE_DIR="$$cache" $(BIN)/python -m pytest -m stored_numbers

bench: $(VENV)/.stamp-install
	$(BIN)/python -m benchmarks

lint: $(VENV)/.stamp-test
	$(BIN)/ruff check src tests benchmarks studies
	$(BIN)/mypy

smoke: $(VENV)/.stamp-test
	$(BIN)/python -m benchmarks --quick
	$(BIN)/python -m studies --all --quick

# What CI runs: lint and types, the tests, then the smoke runs.
check: lint test smoke

# The versions installed in $(VENV) as constraints.txt (header: how to move to newer releases).
constraints: | $(BIN)/python
	@{ echo "# The dependency versions the tests ran green with: $(VENV) on Python" \
	       "$$($(BIN)/python -c 'import platform as p; print(p.python_version(), p.system(), p.machine())')."; \
	   echo "# \`make test\`, \`make lint\` and \`make smoke\` install with \`-c constraints.txt\`, so a test run"; \
	   echo "# sees what CI saw.  The package itself keeps ranges (pyproject.toml): \`make demo\` and"; \
	   echo "# \`pip install .\` do not read this file."; \
	   echo "#"; \
	   echo "# Regenerate (the packages installed in .venv, without parawrist):  make constraints"; \
	   echo "# To move to newer releases:  .venv/bin/python -m pip install -U -e '.[test]'; make test; make constraints"; \
	   $(PIP) freeze --exclude-editable | grep -iv '^parawrist\b'; } > constraints.txt.tmp \
	    || { rm -f constraints.txt.tmp; exit 1; }
	@mv constraints.txt.tmp constraints.txt
	@echo "constraints.txt: $$(grep -cv '^#' constraints.txt) packages"

clean:
	rm -rf build dist .pytest_cache .hypothesis src/*.egg-info
	rm -f $(VENV)/.stamp-install $(VENV)/.stamp-test
	find src tests benchmarks -name __pycache__ -type d -prune -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV)
