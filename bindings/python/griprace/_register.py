"""Registration of the Gymnasium ids of GripRace.

Gymnasium 1.x has no plugin entry points: an id exists only once something calls
:func:`gymnasium.register`. ``import griprace`` calls :func:`register_envs`;
``gymnasium.make("griprace:GripRace-v0")`` imports the package itself, and the optional start-up
hook ``_griprace_autoreg`` (installed as ``griprace-autoreg.pth`` with a wheel install) registers
the same spec without importing griprace, numpy or the Rust extension. Keep :data:`SPEC` and the
copy in ``_griprace_autoreg.py`` (repo root) identical; ``tests/test_env.py`` checks it.
"""

from __future__ import annotations

from typing import Any

#: The single-agent id: ``gymnasium.make(ENV_ID)`` and ``gymnasium.make_vec(ENV_ID, n)``.
ENV_ID = "GripRace-v0"

#: Everything passed to :func:`gymnasium.register` for :data:`ENV_ID`. String entry points, so
#: nothing heavy is imported before ``make``. No ``max_episode_steps``: the env truncates
#: itself at ``max_time`` (and ``max_laps``), in simulated seconds.
SPEC: dict[str, Any] = {
    "id": ENV_ID,
    "entry_point": "griprace.env:GripRaceEnv",
    "vector_entry_point": "griprace.vector:GripRaceVecEnv",
    "nondeterministic": False,
}


def register_envs() -> None:
    """Registers :data:`ENV_ID` with Gymnasium, once (a second call, or the start-up hook having
    registered it already, is a no-op, so Gymnasium never warns about overriding an id)."""
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(**SPEC)


__all__ = ["ENV_ID", "SPEC", "register_envs"]
