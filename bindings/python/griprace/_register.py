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

#: The versioned tasks (docs/tasks.md): presets of the options, made to be learned as they are;
#: each id is also the value of the ``task`` option. The same list as the Rust core's
#: (``griprace._core.tasks()``; ``tests/test_tasks.py`` compares them).
TASK_IDS: tuple[str, ...] = (
    "GripRace-TimeTrial-Oval-v0",
    "GripRace-TimeTrial-Road-v0",
    "GripRace-Overtake-v0",
    "GripRace-GripAware-v0",
    "GripRace-GripAware-v1",
)


def _spec(env_id: str, kwargs: dict[str, Any]) -> dict[str, Any]:
    return {
        "id": env_id,
        "entry_point": "griprace.env:GripRaceEnv",
        "vector_entry_point": "griprace.vector:GripRaceVecEnv",
        "nondeterministic": False,
        "kwargs": kwargs,
    }


#: Everything passed to :func:`gymnasium.register`, one dict per id: :data:`ENV_ID` first, then
#: the tasks (``kwargs={"task": id}``; the caller's keywords override the task's options).
#: String entry points, so nothing heavy is imported before ``make``. No
#: ``max_episode_steps``: the env truncates itself at ``max_time`` (and ``max_laps``), in
#: simulated seconds.
SPECS: list[dict[str, Any]] = [_spec(ENV_ID, {})] + [_spec(t, {"task": t}) for t in TASK_IDS]

#: The spec of :data:`ENV_ID`.
SPEC: dict[str, Any] = SPECS[0]


def register_envs() -> None:
    """Registers every id of :data:`SPECS` with Gymnasium, once (a second call, or the start-up
    hook having registered them already, is a no-op, so Gymnasium never warns about overriding
    an id)."""
    import gymnasium

    for spec in SPECS:
        if spec["id"] not in gymnasium.registry:
            gymnasium.register(**spec)


__all__ = ["ENV_ID", "SPEC", "SPECS", "TASK_IDS", "register_envs"]
