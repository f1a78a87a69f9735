"""A process-pool engine for Algorithm 2's local problems, used by ``bench_dmpc.py`` as the
reference for what two processes can gain on this machine (not part of the tool: the
tool's distributed engine is :class:`protocols.dmpc.DaskEngine`).

The same packed batches as the Dask engine go to a ``fork`` pool, so the comparison
isolates Dask's own cost from the machine's parallel efficiency."""

from __future__ import annotations

import multiprocessing as mp
from typing import Any

import numpy as np

from protocols.dmpc import Agent, DmpcData, _solve_batch, pack_batch, unpack_results

_DATA: DmpcData | None = None


def _run(args: tuple[Any, ...]) -> Any:
    assert _DATA is not None
    return _solve_batch(_DATA, *args)


class PoolEngine:
    """An :data:`protocols.dmpc.Engine` on ``workers`` forked processes."""

    def __init__(self, data: DmpcData, workers: int) -> None:
        global _DATA
        _DATA = data
        self.workers = workers
        self.pool = mp.get_context("fork").Pool(workers)

    def __call__(self, k: int, agents: list[Agent]) -> list[Any]:
        chunks = [c for c in np.array_split(np.arange(len(agents)), self.workers) if c.size]
        return unpack_results(self.pool.map(_run, [(k, *pack_batch(agents, c)) for c in chunks]))

    def close(self) -> None:
        self.pool.close()
        self.pool.join()
