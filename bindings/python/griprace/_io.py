"""Atomic file writes: every file griprace produces is written to a temporary file in the same
directory, flushed to disk and renamed over the target, so an error or an interruption (Ctrl-C,
SIGKILL) leaves the old file as it was, never truncated or half-written."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "wb") -> Iterator[IO[Any]]:
    """A file object for writing ``path`` (``mode``: ``"wb"`` or ``"w"``); the file appears at
    ``path`` only when the ``with`` block ends without an exception."""
    p = Path(path)
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=".griprace-", suffix=".tmp")
    try:
        with os.fdopen(fd, mode) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)  # mkstemp's 0600 is for the temporary file only
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def check_output_dir(path: str | os.PathLike[str], what: str) -> Path:
    """Creates the directory ``path`` if needed and checks that files can be written in it,
    before any work starts; raises ``OSError`` naming ``what`` (e.g. ``--out``) otherwise."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise NotADirectoryError(f"{what} {os.fspath(p)!r} is a file, not a directory")
    p.mkdir(parents=True, exist_ok=True)
    if not os.access(p, os.W_OK | os.X_OK):
        raise PermissionError(f"{what} {os.fspath(p)!r}: the directory is not writable")
    return p


def check_output_file(path: str | os.PathLike[str], what: str) -> Path:
    """Checks before any work starts that the file ``path`` can be written: not a directory, its
    directory exists (it is created) and is writable; raises ``OSError`` naming ``what``."""
    p = Path(path)
    if p.is_dir():
        raise IsADirectoryError(f"{what} {os.fspath(p)!r} is a directory, expected a file path")
    check_output_dir(p.parent if str(p.parent) else ".", what)
    return p
