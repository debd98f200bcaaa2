"""Start-up hook that registers ``GripRace-v0`` and the task ids with Gymnasium without importing
griprace.

A wheel install of griprace puts this module and ``griprace-autoreg.pth`` (one line:
``import _griprace_autoreg``) into site-packages, so that a plain
``gymnasium.make("GripRace-v0")`` works in a program that never imports griprace. Gymnasium 1.x
no longer reads package entry points, hence the hook.

At interpreter start-up this only puts a finder on ``sys.meta_path`` (about 0.1 ms; numpy, the
Rust extension and gymnasium itself stay unloaded). When ``gymnasium.envs.registration`` is
first imported, the finder lets the normal import run and then calls its ``register`` with
*string* entry points, so griprace is imported only by ``make``. griprace's own
``register_envs()`` (run by ``import griprace``) skips the id when it already exists.

``pip install -e .`` does not install the ``.pth`` (maturin ships ``include``d files in wheels
only): editable installs use ``import griprace`` or ``gymnasium.make("griprace:GripRace-v0")``.
Any failure here is reported as a warning and never breaks the import of gymnasium.
"""

from __future__ import annotations

import sys

TYPE_CHECKING = False
if TYPE_CHECKING:  # annotations only: importlib.abc and typing cost tens of ms at start-up
    import types
    from collections.abc import Sequence
    from importlib.machinery import ModuleSpec
    from typing import Any

_TARGET = "gymnasium.envs.registration"

#: Same as ``griprace._register.SPECS`` (kept identical; the test-suite compares them).
_TASK_IDS = (
    "GripRace-TimeTrial-Oval-v0",
    "GripRace-TimeTrial-Road-v0",
    "GripRace-Overtake-v0",
    "GripRace-GripAware-v0",
    "GripRace-GripAware-v1",
)
SPECS: list[dict[str, Any]] = [
    {
        "id": env_id,
        "entry_point": "griprace.env:GripRaceEnv",
        "vector_entry_point": "griprace.vector:GripRaceVecEnv",
        "nondeterministic": False,
        "kwargs": kwargs,
    }
    for env_id, kwargs in [("GripRace-v0", {})] + [(t, {"task": t}) for t in _TASK_IDS]
]


def _register(module: types.ModuleType) -> None:
    for spec in SPECS:
        try:
            if spec["id"] not in module.registry:
                module.register(**spec)
        except Exception as exc:  # pragma: no cover - never break gymnasium's import
            import warnings

            warnings.warn(
                f"griprace start-up hook could not register {spec['id']}: {exc!r}",
                RuntimeWarning,
                stacklevel=2,
            )


class _Loader:
    """Runs the real loader, then registers the id; everything else is delegated."""

    def __init__(self, inner: Any) -> None:
        self._inner = inner

    def create_module(self, spec: ModuleSpec) -> types.ModuleType | None:
        return self._inner.create_module(spec)

    def exec_module(self, module: types.ModuleType) -> None:
        self._inner.exec_module(module)
        _register(module)

    def __getattr__(self, name: str) -> Any:  # get_source, get_code, is_package, ...
        return getattr(self._inner, name)


class _Finder:
    """Waits for ``gymnasium.envs.registration`` and wraps its loader (then removes itself)."""

    def find_spec(
        self,
        fullname: str,
        path: Sequence[str] | None,
        target: types.ModuleType | None = None,
    ) -> ModuleSpec | None:
        if fullname != _TARGET:
            return None
        try:
            sys.meta_path.remove(self)
        except ValueError:  # pragma: no cover
            pass
        for finder in sys.meta_path:
            find = getattr(finder, "find_spec", None)
            if find is None:
                continue
            spec = find(fullname, path, target)
            if spec is not None:
                if spec.loader is not None:
                    spec.loader = _Loader(spec.loader)
                return spec
        return None


def install() -> None:
    """Registers now if gymnasium's registry is already loaded, else waits for it (idempotent)."""
    module = sys.modules.get(_TARGET)
    if module is not None:
        _register(module)
    elif not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.insert(0, _Finder())


install()
