# parawrist: install into a local virtualenv and run the main job, the tests or the benchmarks.
#
#   make demo    create $(VENV) if missing, install the package, run the sentry scenario (out/sentry/)
#   make test    create $(VENV) if missing, install the package with its `test` extra, run pytest
#   make bench   run the benchmarks (`python -m benchmarks`)
#   make lint    ruff (style and errors) and mypy (types), configured in pyproject.toml
#   make smoke   the benchmarks and studies in --quick mode: they run, nothing is timed against a target
#   make clean   remove build leftovers, caches and the install stamps (keeps $(VENV))
#   make distclean   clean, and remove $(VENV) too
#
# Dependencies live in pyproject.toml only.  The test target installs `.[test]`; when the
# tests need more optional dependencies (mujoco, dask, pymoo, scikit-fuzzy, ...), add them to
# the `test` extra there (directly, or as "parawrist[mujoco,dask]"), not here.  A stamp file per
# install depends on pyproject.toml, so editing it reinstalls on the next run.

PY ?= python3
VENV ?= .venv

BIN := $(VENV)/bin
PIP := $(BIN)/python -m pip
export PIP_DISABLE_PIP_VERSION_CHECK := 1
export PIP_ROOT_USER_ACTION := ignore

.PHONY: all demo test bench lint smoke check clean distclean
.DEFAULT_GOAL := demo

all: test demo

# The virtualenv itself (only if missing: an existing one is reused).
$(BIN)/python:
	$(PY) -m venv $(VENV)

# The package alone (editable): what `demo` and `bench` need.
$(VENV)/.stamp-install: pyproject.toml | $(BIN)/python
	$(PIP) install -q -e .
	@touch $@

# The package with the test extra.
$(VENV)/.stamp-test: pyproject.toml | $(BIN)/python
	$(PIP) install -q -e '.[test]'
	@touch $@

# The main job: every controller on every sentry scenario variant (paper §9), under a minute.
demo: $(VENV)/.stamp-install
	$(BIN)/parawrist sentry --out out/sentry --progress
	@echo "report: out/sentry/report.html"

# pytest's own exit status is make's (5 = no tests collected is a failure).
test: $(VENV)/.stamp-test
	$(BIN)/python -m pytest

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

clean:
	rm -rf build dist .pytest_cache .hypothesis src/*.egg-info
	rm -f $(VENV)/.stamp-install $(VENV)/.stamp-test
	find src tests benchmarks -name __pycache__ -type d -prune -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV)
