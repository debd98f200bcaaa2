"""GripRace: autonomous racing on 3D ribbon tracks with a spatial grip map (GripMap).

The heavy lifting is done in Rust (``griprace._core``); this package re-exports it::

    import griprace
    track = griprace.Track.builtin("lvms_oval")
    gm = griprace.GripMap.uniform(track, s_dim=1236, n_dim=32, theta=0.9)
    gm.lookup(100.0, 1.5)

Numeric convention of every method: scalar inputs give Python floats, array inputs (any
shape, broadcast together) give float64 numpy arrays of the broadcast shape.
"""

from ._core import (
    FEATURE_SCHEMA_VERSION,
    GripMap,
    ScenarioCore,
    Track,
    bench_planner,
    builtin_scenarios,
    builtin_tracks,
    feature_columns,
    generate_gg,
    load_gg,
    optimize_raceline,
    render_png,
)
from ._core import __version__ as _core_version
from .exceptions import (
    ConfigError,
    DataNotFoundError,
    GripRaceError,
    GripRaceIOError,
    InternalError,
    InvalidInputError,
    SolverError,
    TrackError,
)

__version__ = "0.1.0"

if _core_version != __version__:  # pragma: no cover - only on a stale editable build
    import warnings

    warnings.warn(
        f"griprace {__version__} loaded a stale extension module ({_core_version}); "
        "run `pip install -e .` again after Rust changes",
        RuntimeWarning,
        stacklevel=2,
    )

from . import dataset, drivers, learning
from ._register import register_envs
from .env import GripRaceEnv
from .multi import GripRaceParallelEnv, parallel_env
from .vector import GripRaceVecEnv

register_envs()

__all__ = [
    "ConfigError",
    "DataNotFoundError",
    "FEATURE_SCHEMA_VERSION",
    "GripRaceError",
    "GripRaceIOError",
    "InternalError",
    "InvalidInputError",
    "SolverError",
    "TrackError",
    "GripMap",
    "ScenarioCore",
    "Track",
    "bench_planner",
    "builtin_scenarios",
    "builtin_tracks",
    "dataset",
    "drivers",
    "feature_columns",
    "generate_gg",
    "learning",
    "load_gg",
    "optimize_raceline",
    "render_png",
    "GripRaceEnv",
    "GripRaceParallelEnv",
    "GripRaceVecEnv",
    "parallel_env",
    "register_envs",
    "__version__",
]
