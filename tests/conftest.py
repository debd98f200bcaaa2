"""Shared fixtures of the Python test-suite.

Test data (real public tracks) is never copied into the repository: it is read from
``$GRIPRACE_DATA`` or from ``<repo>/../shared/data``. When it is missing the data tests are
skipped with a reason on a developer machine and *fail* under CI (``CI`` set).
"""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import griprace

REPO = Path(__file__).resolve().parent.parent


def _data_root() -> Path:
    env = os.environ.get("GRIPRACE_DATA")
    return Path(env) if env else REPO.parent / "shared" / "data"


@pytest.fixture(scope="session")
def data_dir() -> Path:
    root = _data_root()
    if not (root / "tum3d").is_dir():
        msg = f"test data not found at {root} (set $GRIPRACE_DATA or provide ../shared/data)"
        if os.environ.get("CI"):
            pytest.fail(msg)
        pytest.skip(msg)
    return root


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO


@pytest.fixture(scope="session")
def oval() -> griprace.Track:
    return griprace.Track.builtin("lvms_oval")


@pytest.fixture(scope="session")
def lvms(data_dir: Path) -> griprace.Track:
    return griprace.Track.from_file(str(data_dir / "tum3d" / "lvms_3d_smoothed.csv"))


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


def run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """``griprace ARGS`` in this process (``griprace.cli.main``), its stdout, stderr and exit code
    as a ``CompletedProcess``: what the CLI tests check, without a Python start-up and import
    per call. An exception the CLI does not turn into an exit code propagates (a traceback in a
    subprocess). The entry points themselves (``python -m``, the console script) and the
    signal tests run in subprocesses."""
    from griprace import cli

    out, err = io.StringIO(), io.StringIO()
    old = Path.cwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = cli.main(list(args))
            except SystemExit as e:  # argparse: usage errors (2), --help (0)
                rc = e.code if isinstance(e.code, int) else 1
    finally:
        os.chdir(old)
    return subprocess.CompletedProcess(["griprace", *args], rc, out.getvalue(), err.getvalue())


def need(module: str, extra: str = "rl") -> object:
    """Imports ``module`` (an optional library: Stable-Baselines3, PyTorch, RLlib); missing, the
    test is skipped with a reason on a developer machine and *fails* under CI, which installs
    the ``extra``."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as e:
        msg = f"{module} is not installed (pip install 'griprace[{extra}]'): {e}"
        if os.environ.get("CI"):
            pytest.fail(msg)
        pytest.skip(msg)
