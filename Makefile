# GripRace: the two newcomer commands are `make demo` and `make test` (see README.md).
VENV   ?= .venv
PYTHON ?= python3
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip --disable-pip-version-check

.PHONY: demo test lint venv clean

## The project's virtual environment (created once).
$(PY):
	$(PYTHON) -m venv $(VENV)

venv: $(PY)

## Build and install the package, then run the paper's Las Vegas outside pass without and with
## the GripMap: a table on stdout, the result JSON and the plots in out/.
demo: $(PY)
	$(PIP) install .
	$(VENV)/bin/griprace demo --out out

## Editable install with the test extras (a dev-profile extension: it shares the compiled
## dependencies with `cargo test`; `make demo` builds the release one), Rust tests, then pytest.
test: $(PY)
	MATURIN_PEP517_ARGS="--profile dev" $(PIP) install -e '.[test,human]'
	cargo test --workspace
	$(PY) -m pytest -q tests

## Formatting and clippy on every crate and target.
lint:
	cargo fmt --all --check
	cargo clippy --workspace --all-targets -- -D warnings

clean:
	rm -rf $(VENV) out
