"""Executors for independent tasks: benchmark episodes, dataset rollouts, learning sweeps.

:func:`map_tasks` runs ``fn(task)`` for every task and hands each result to ``on_result(k,
result)`` as it arrives (in completion order; ``k`` is the task's index, so callers put the
results back in task order and get the same output whatever the number of workers):

* ``"local"`` (the default): in this process when ``workers == 1``, else a pool of ``workers``
  processes (``multiprocessing``'s *spawn* start: nothing of this process is forked into the
  workers, which ignore Ctrl-C; ``fn`` and the tasks must be picklable, ``fn`` a module-level
  function);
* ``"thread"``: a pool of threads in this process (for work that releases the GIL);
* ``"ray"``: Ray tasks (``pip install 'griprace[ray]'``), on the cluster at ``address`` or on a
  local Ray instance started for the call (``workers`` CPUs) and shut down after it.

A Ctrl-C (``KeyboardInterrupt``) stops the workers — the pool terminated, the Ray tasks
cancelled — and is raised again after the results already received were handed over.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from typing import Any

from .exceptions import ConfigError

__all__ = ["EXECUTORS", "map_tasks"]

#: The executors :func:`map_tasks` knows.
EXECUTORS = ("local", "thread", "ray")


def _ignore_sigint() -> None:
    """A pool worker's initializer: Ctrl-C is the parent's to handle."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _indexed(arg: tuple[Callable[[Any], Any], int, Any]) -> tuple[int, Any]:
    fn, k, task = arg
    return k, fn(task)


def map_tasks(
    fn: Callable[[Any], Any],
    tasks: Sequence[Any],
    on_result: Callable[[int, Any], None],
    workers: int = 1,
    executor: str = "local",
    address: str | None = None,
) -> None:
    """Runs ``fn(task)`` for every task (see the module docs); ``on_result(k, result)`` per
    finished task. Bad ``workers`` or ``executor`` raise :class:`griprace.ConfigError`."""
    if executor not in EXECUTORS:
        raise ConfigError(f"executor = {executor!r}: expected one of {EXECUTORS}")
    if not isinstance(workers, int) or not 1 <= workers <= 1024:
        raise ConfigError(f"workers = {workers!r} must be a whole number in [1, 1024]")
    if address is not None and executor != "ray":
        raise ConfigError(f"address = {address!r} needs executor = 'ray'")
    if not tasks:
        return
    if executor == "ray":
        _map_ray(fn, tasks, on_result, workers, address)
    elif executor == "thread":
        with ThreadPoolExecutor(max_workers=workers) as threads:
            futures = {threads.submit(fn, t): k for k, t in enumerate(tasks)}
            try:
                for f in as_completed(futures):
                    on_result(futures[f], f.result())
            except KeyboardInterrupt:
                for f in futures:
                    f.cancel()
                raise
    elif workers == 1:
        for k, t in enumerate(tasks):
            on_result(k, fn(t))
    else:
        ctx = mp.get_context("spawn")
        pool = ctx.Pool(min(workers, len(tasks)), initializer=_ignore_sigint)
        try:
            args = [(fn, k, t) for k, t in enumerate(tasks)]
            for k, r in pool.imap_unordered(_indexed, args):
                on_result(k, r)
            pool.close()
        except BaseException:
            pool.terminate()
            raise
        finally:
            pool.join()


def _map_ray(
    fn: Callable[[Any], Any],
    tasks: Sequence[Any],
    on_result: Callable[[int, Any], None],
    workers: int,
    address: str | None,
) -> None:
    try:
        import ray
    except ImportError:  # pragma: no cover - depends on the install
        raise ConfigError("executor = 'ray' needs Ray: pip install 'griprace[ray]'") from None
    started = False
    if not ray.is_initialized():
        if address is None:
            ray.init(
                num_cpus=workers,
                include_dashboard=False,
                log_to_driver=False,
                configure_logging=False,
                runtime_env={"env_vars": _forwarded_env()},
            )
        else:
            ray.init(address=address, log_to_driver=False, configure_logging=False)
        started = True
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(_indexed)
        pending = [remote.remote((fn, k, t)) for k, t in enumerate(tasks)]
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                k, r = ray.get(done[0])
                on_result(k, r)
        except BaseException:
            for ref in pending:
                ray.cancel(ref, force=True)
            raise
    finally:
        if started:
            ray.shutdown()


def _forwarded_env() -> dict[str, str]:
    """The variables a local Ray instance's workers need from this process."""
    keep = ("GRIPRACE_DATA", "CI", "PYTHONPATH")
    return {k: v for k, v in os.environ.items() if k in keep}
