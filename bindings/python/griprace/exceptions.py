"""The GripRace exceptions.

Every error raised by GripRace is a :class:`GripRaceError`. Each subclass also subclasses the
builtin exception GripRace raised before the hierarchy existed, so ``except ValueError`` and
``except FileNotFoundError`` keep working::

    GripRaceError
    ├── ConfigError        (ValueError)         a bad option: names the key path and the range
    ├── TrackError         (ValueError)         a malformed track/map/table/scenario file: file:line
    ├── SolverError        (ValueError)         a solver that did not converge: status, iterations
    ├── InvalidInputError  (ValueError)         a bad argument: shape, range, NaN
    ├── DataNotFoundError  (FileNotFoundError)  a file that does not exist
    ├── GripRaceIOError    (OSError)            any other I/O failure
    └── InternalError      (RuntimeError)       a bug in GripRace (a Rust panic, caught)

A Python driver's, estimator's or callback's own exception is raised unchanged.
"""

from __future__ import annotations

__all__ = [
    "ConfigError",
    "DataNotFoundError",
    "GripRaceError",
    "GripRaceIOError",
    "InternalError",
    "InvalidInputError",
    "SolverError",
    "TrackError",
]


class GripRaceError(Exception):
    """Base class of every GripRace error."""


class ConfigError(GripRaceError, ValueError):
    """An invalid configuration value (the message names the key path and the expected range)."""


class TrackError(GripRaceError, ValueError):
    """A malformed track, GripMap, g-g-g-v table or scenario file (``file:line: what``)."""


class SolverError(GripRaceError, ValueError):
    """A numerical solver (the raceline OCP) that did not converge."""


class InvalidInputError(GripRaceError, ValueError):
    """An invalid argument: wrong shape, out of range, NaN."""


class DataNotFoundError(GripRaceError, FileNotFoundError):
    """A file that does not exist."""


class GripRaceIOError(GripRaceError, OSError):
    """Any other I/O failure."""


class InternalError(GripRaceError, RuntimeError):
    """A bug in GripRace: a Rust panic caught at the boundary (please report it)."""
