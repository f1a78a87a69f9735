"""Process pools, in one place: per-agent loops on forked processes, and work on spawned ones.

The initial-feasibility certificates solve one small problem per agent and check its
answer exactly, and ``certify check`` re-checks one witness per agent; agents are
independent, so such a loop runs on ``workers`` processes (standard library only).
Every solve is made without warm starts, so an agent's answer depends on its own data
only and the pool returns exactly what the serial loop would, in agent order (tested).
The pool needs the ``fork`` start method (Linux): the per-agent function and its data are
inherited by the workers, never pickled; where ``fork`` is unavailable, or the loop is
short, it runs in this process.
"""

from __future__ import annotations

import builtins
import multiprocessing as mp
import os
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from certify.trusted.core.rules import Refused

__all__ = ["map_agents", "SpawnPool", "spawned", "map_spawned", "MIN_PARALLEL", "default_workers"]

MIN_PARALLEL = 200
"""Below this many agents the loop runs in this process (starting workers costs more)."""

_TASK: Callable[[int], Any] | None = None


def _call(i: int) -> tuple[bool, Any]:
    """(True, result) or (False, (exception class name, message)): an exception travels
    as text, since not every exception can be rebuilt from its pickle."""
    assert _TASK is not None
    try:
        return True, _TASK(i)
    except Exception as exc:  # noqa: BLE001 - re-raised in the parent by _reraise
        return False, (type(exc).__name__, str(exc))


def _reraise(name: str, message: str) -> None:
    """Raise in the parent what a worker raised: the checker's refusal as itself, a
    built-in error as its class, anything else as a ValueError naming it (every one of
    them ends a check as a failure)."""

    if name == "Refused":
        raise Refused(message)
    cls = getattr(builtins, name, None)
    if isinstance(cls, type) and issubclass(cls, Exception):
        raise cls(message)
    raise ValueError(f"{name}: {message}")


def default_workers() -> int:
    """The worker count: ``MASCERT_WORKERS`` if set, else the CPUs this process may use."""
    env = os.environ.get("MASCERT_WORKERS")
    if env and env.isdigit() and int(env) > 0:
        return int(env)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def map_agents(
    task: Callable[[int], Any],
    count: int,
    *,
    workers: int | None = None,
    say: Callable[[str], None] | None = None,
    what: str = "agents",
) -> Iterator[Any]:
    """``task(i)`` for i = 0..count−1, yielded in order; progress lines every 5 s.

    The consumer may stop early (the pool is then terminated)."""
    global _TASK
    w = default_workers() if workers is None else workers
    parallel = w > 1 and count >= MIN_PARALLEL and "fork" in mp.get_all_start_methods()
    start = last = time.perf_counter()

    def tick(done: int) -> None:
        nonlocal last
        now = time.perf_counter()
        if say is not None and done and now - last >= 5.0:
            last = now
            eta = (now - start) / done * (count - done)
            say(f"{what}: {done}/{count}" + (f" on {w} processes" if parallel else "") + f", about {eta:.0f} s left")

    if not parallel:
        for i in range(count):
            tick(i)
            yield task(i)
        return
    _TASK = task
    try:
        with mp.get_context("fork").Pool(w) as pool:
            chunk = max(1, min(64, count // (8 * w)))
            for i, (ok, out) in enumerate(pool.imap(_call, range(count), chunksize=chunk)):
                tick(i)
                if not ok:
                    _reraise(*out)
                yield out
    finally:
        _TASK = None


def _one_thread() -> None:
    """A spawned worker's first act, before numpy is imported: one BLAS thread each, so
    the workers share the CPUs instead of oversubscribing them."""
    for key in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[key] = "1"


class SpawnPool:
    """Spawned worker processes kept for a whole run (fresh interpreters: each pays its
    imports once, not once per batch), started on first use.

    :meth:`map` yields ``fn(item)`` for every item, in order; the consumer may stop early,
    and the items not started are then cancelled.  One item, or one worker, runs here.  A
    pool that cannot start (e.g. a ``__main__`` that a fresh interpreter cannot import) or
    breaks leaves the rest to this process, with the same results, and stays in this
    process for the rest of the run.  Progress lines every 5 s."""

    def __init__(self, workers: int | None = None, *, say: Callable[[str], None] | None = None, what: str = "items"):
        self.workers = default_workers() if workers is None else workers
        self.say, self.what = say, what
        self._ex: Any = None
        self._broken = False

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[Any]:
        """``fn(item)`` for every item, in order (``fn`` module-level, items picklable)."""
        if self.workers <= 1 or len(items) < 2 or self._broken:
            for x in items:
                yield fn(x)
            return
        from concurrent.futures import ProcessPoolExecutor
        from concurrent.futures.process import BrokenProcessPool

        if self._ex is None:
            ctx = mp.get_context("spawn")
            self._ex = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx, initializer=_one_thread)
        done = 0
        start = last = time.perf_counter()
        futures: list[Any] = []
        try:
            futures = [self._ex.submit(fn, x) for x in items]
            for f in futures:
                got = f.result()
                done += 1
                now = time.perf_counter()
                if self.say is not None and now - last >= 5.0:
                    last = now
                    eta = (now - start) / done * (len(items) - done)
                    self.say(f"{self.what}: {done}/{len(items)} on {self.workers} processes, about {eta:.0f} s left")
                yield got
        except (BrokenProcessPool, OSError):
            if self.say is not None:
                self.say(f"{self.what}: the worker processes failed to start; continuing in this process")
            self._broken = True
            self.close()
            for x in items[done:]:
                yield fn(x)
        finally:
            for f in futures:
                f.cancel()

    def close(self) -> None:
        """Stop the workers (waiting for the ones running)."""
        if self._ex is not None:
            self._ex.shutdown(wait=True, cancel_futures=True)
            self._ex = None

    def __enter__(self) -> SpawnPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def spawned(
    fn: Callable[[Any], Any],
    items: Sequence[Any],
    *,
    workers: int | None = None,
    say: Callable[[str], None] | None = None,
    what: str = "items",
) -> Iterator[Any]:
    """``fn(item)`` for every item, yielded in order, on ``workers`` *spawned* processes
    that live for this call (:class:`SpawnPool`; ``fn`` must be a module-level function and
    the items picklable).

    The one pool of spawned processes: used where the work calls float linear algebra
    (eigen and Cholesky solves), which forked children inherit in a state that can hang,
    or runs a whole scenario (the members of a network, the points of a sweep or of a
    limit search; a search that sends several batches keeps one :class:`SpawnPool`)."""
    with SpawnPool(workers, say=say, what=what) as pool:
        yield from pool.map(fn, items)


def map_spawned(
    fn: Callable[[Any], Any],
    items: list[Any],
    *,
    workers: int | None = None,
    say: Callable[[str], None] | None = None,
    what: str = "items",
) -> list[Any]:
    """Every result of :func:`spawned`, as a list."""
    return list(spawned(fn, items, workers=workers, say=say, what=what))
