# Two entry points (see README): `make demo` runs the main job on shipped defaults,
# `make test` runs lint, types and the test suite. Both create .venv/ when it is missing.
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint typecheck nagini clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

# The demo's campaign runs the proved program core and shield: prove them first (cached).
demo: $(STAMP) nagini
	$(BIN)/hprl-verify proofs/
	$(BIN)/hprl demo

lint: $(STAMP)
	$(BIN)/ruff check .

# mypy cannot follow setuptools' editable-install finder, so it checks an installed copy
# of the package (same files, real `hprl.*` module names).
typecheck: $(STAMP)
	rm -rf build/typecheck
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation --target build/typecheck .
	cd build/typecheck && ../../$(BIN)/mypy --config-file ../../pyproject.toml -p hprl

# Nagini 1.3.1 in its own venv (.venv-nagini/, needs Python 3.12+ and Java): the proof
# tests and `hprl-verify` use it; a no-op once it is there (docs/verify.md).
nagini: $(STAMP)
	$(BIN)/hprl-verify --provision

test: lint typecheck nagini
	$(BIN)/pytest

clean:
	rm -rf build $(VENV) .venv-nagini .hprl-verify
