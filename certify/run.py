"""One orchestration: scenario → graph analysis → design → certificates → crosscheck → bundle.

The command line (``certify run``), the Python interface (:func:`certify.certify`), the
property campaigns and the sweep all run a scenario through :func:`execute`; only what
they do with the bundle afterwards (write it, render its report, compare it) differs.
"""

from __future__ import annotations

from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass, replace
from typing import Any

from certify.input.scenario import Draft
from certify.results import Crosscheck, RunResult
from certify.trusted.core.scenario import Scenario

__all__ = ["Run", "execute"]


@dataclass(frozen=True, slots=True)
class Run:
    """One run end to end: the certificates, the cross-check and the bundle."""

    result: RunResult
    crosscheck: Crosscheck
    bundle: dict[str, Any]


def execute(
    loaded: Scenario | Draft,
    *,
    command: str,
    simulate: bool = True,
    not_simulated: str = "",
    progress: Callable[[str], None] | None = None,
    stoppable: Callable[[], AbstractContextManager[Callable[[], bool]]] | None = None,
    dask: str | None = None,
    workers: int = 2,
) -> Run:
    """scenario → graph analysis → design → certificates → crosscheck → bundle: the one
    orchestration the command line, the Python interface, the campaigns and the sweep use.

    Parameters
    ----------
    loaded : Scenario or Draft
        What the reader returned.
    command : str
        The command the bundle records.
    simulate : bool
        Run the scheme's simulations; when False, ``not_simulated`` says why.
    progress : callable, optional
        Called with a line of text at each step that takes a while.
    stoppable : callable, optional
        A context manager entered around the simulations only, yielding the ``stop``
        test they ask before each step (the command line's first Ctrl-C).
    dask, workers
        Where the distributed scheme's local problems run (see :mod:`certify.crosscheck`).
    """
    from certify.bundle import make_bundle
    from certify.kinds import scheme_of
    from certify.pipeline import run_certificates

    result = run_certificates(loaded, progress=progress)
    if simulate:
        scheme = scheme_of(result.scenario)
        with stoppable() if stoppable is not None else nullcontext(None) as stop:
            crosscheck = scheme.crosscheck(result, progress=progress, stop=stop, dask=dask, workers=workers)
        if result.scenario.network is not None and crosscheck.ran:
            from certify.crosscheck import network_crosscheck

            say = progress or (lambda _m: None)
            say("simulating the linear protocol under failure schedules of the network")
            net, found = network_crosscheck(result, seed=result.scenario.seed)
            crosscheck = replace(crosscheck, network=net, contradictions=(*crosscheck.contradictions, *found))
    else:
        crosscheck = Crosscheck.skipped(not_simulated or "not simulated")
    return Run(result, crosscheck, make_bundle(result, crosscheck=crosscheck, command=command))
