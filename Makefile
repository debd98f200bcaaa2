# GripRace: the two newcomer commands are `make demo` and `make test` (see README.md).
VENV   ?= .venv
PYTHON ?= python3
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip --disable-pip-version-check

.PHONY: demo test install-dev python-deps lint lint-rust lint-python venv clean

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
## dependencies with `cargo test`; `make demo` builds the release one); stubtest (mypy, in the
## test extra) checks the hand-written stubs _core.pyi against the compiled module
## (bindings/python/stubtest-allowlist.txt: the accepted differences), then pytest, beside the
## Rust tests (each mostly on one core; the Rust output follows pytest's).
test: install-dev
	cargo test --workspace --no-run
	@mkdir -p $(VENV)/logs
	@cargo test --workspace > $(VENV)/logs/cargo-test.log 2>&1 & rust=$$!; \
	$(PY) -m mypy.stubtest griprace._core --mypy-config-file bindings/python/stubtest.ini \
		--allowlist bindings/python/stubtest-allowlist.txt; st=$$?; \
	$(PY) -m pytest -q --durations=5 --basetemp=$(VENV)/pytest-t $(PYTEST_T); pt=$$?; \
	$(PY) -m pytest -q --durations=10 -p no:cacheprovider --basetemp=$(VENV)/pytest-a \
		$(PYTEST_A) > $(VENV)/logs/pytest-a.log 2>&1 & pya=$$!; \
	$(PY) -m pytest -q --durations=15 -p no:cacheprovider --basetemp=$(VENV)/pytest-b tests \
		$(addprefix --ignore=,$(PYTEST_A) $(PYTEST_T)); py=$$?; \
	wait $$pya; pa=$$?; echo "== pytest $(PYTEST_A) (exit $$pa)"; cat $(VENV)/logs/pytest-a.log; \
	wait $$rust; rc=$$?; echo "== cargo test --workspace (exit $$rc)"; \
	cat $(VENV)/logs/cargo-test.log; \
	[ $$st -eq 0 ] && [ $$pt -eq 0 ] && [ $$py -eq 0 ] && [ $$pa -eq 0 ] && [ $$rc -eq 0 ]

## The Python tests: first the timing-sensitive ones (interrupt latency: beside `cargo test`
## only, as before), then two pytest processes side by side (whole files each: their module
## fixtures stay in one process): these files, and the rest. Once `cargo test` is done the
## second core would otherwise idle while one pytest process runs alone.
PYTEST_T := tests/test_hardening.py
PYTEST_A := tests/test_benchmark.py tests/test_raceline.py tests/test_training.py

## The editable install with the test extras (what `make test` runs on). A no-op while the stamp
## file is newer than every tracked file it builds from (`make -B install-dev` forces it).
INSTALL_INPUTS := pyproject.toml Cargo.toml Cargo.lock \
	$(shell git ls-files env-core agents bindings 2>/dev/null)
install-dev: $(VENV)/.install-dev.stamp

$(VENV)/.install-dev.stamp: $(VENV)/.python-deps.stamp $(INSTALL_INPUTS)
	MATURIN_PEP517_ARGS="--profile dev" $(PIP) install -e '.[$(EXTRAS)]'
	@touch $@

## The extras `make install-dev` and `make python-deps` install: the tests' (pytest, ruff, mypy,
## Ray), the pygame window's and the training libraries' (Stable-Baselines3, PyTorch, RLlib:
## about 5 GB, mostly PyTorch's CUDA libraries; `make EXTRAS=test,human ...` leaves them out, and
## the training smoke tests then skip, except under CI, where they fail).
EXTRAS ?= test,human,rl

## The package's Python dependencies with its extras $(EXTRAS) (ruff and mypy pinned in the
## test extra), read from pyproject.toml: what `make lint-python` needs, and all `install-dev`
## needs besides the extension itself. Kept apart so that CI installs them while cargo builds.
python-deps: $(VENV)/.python-deps.stamp

$(VENV)/.python-deps.stamp: $(PY) pyproject.toml
	$(PIP) install -q 'tomli>=2; python_version < "3.11"'
	$(PY) -c 'import sys; t = __import__("tomllib" if sys.version_info >= (3, 11) else "tomli"); \
		p = t.load(open("pyproject.toml", "rb"))["project"]; x = p["optional-dependencies"]; \
		print(*p["dependencies"], *(r for e in "$(EXTRAS)".split(",") for r in x[e]), sep="\n")' \
		> $(VENV)/requirements.txt
	$(PIP) install -q -r $(VENV)/requirements.txt
	@touch $@

## Formatting and clippy on every crate and target, ruff (lint and format) and mypy on the
## Python side. The two halves run side by side (the Python half is mostly pip downloads and one
## mypy process); not with `make -j`, whose jobserver would hold cargo to fewer jobs. Clippy has
## a target directory of its own: its metadata-only builds share nothing with `make test`'s, and
## so the two can run at the same time (as .ci/run does) without waiting for cargo's lock.
lint:
	$(MAKE) --no-print-directory lint-python & py=$$!; \
	$(MAKE) --no-print-directory lint-rust; rust=$$?; \
	wait $$py && exit $$rust

lint-rust:
	cargo fmt --all --check
	$(PYTHON) scripts/check_feature_pins.py
	$(PYTHON) scripts/check_dev_profile.py
	cargo clippy --workspace --all-targets --target-dir target/clippy -- -D warnings

PY_SOURCES := bindings/python tests scripts examples _griprace_autoreg.py

## The Python lint needs no build, only the dependencies (so that mypy sees the same
## third-party types as the installed package); mypy reads _core.pyi, not the module.
lint-python: $(VENV)/.python-deps.stamp
	$(VENV)/bin/ruff check $(PY_SOURCES)
	$(VENV)/bin/ruff format --check $(PY_SOURCES)
	$(PY) -m mypy --cache-dir $(VENV)/mypy-cache

clean:
	rm -rf $(VENV) .venv-lint out
