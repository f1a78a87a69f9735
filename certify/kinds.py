"""The registry of kinds, producer side: each scheme and variant behind one interface.

A :class:`Scheme` says how its certificates are produced after the shared graph, agent
and gain certificates, how its simulations cross-check them, and what its report and
docs call it.  The pipeline, the command line, the Python interface, the campaigns and
the report ask :func:`scheme_of`; nothing else compares a protocol or variant name.  The
trusted base has its own registry with the same keys (:mod:`certify.trusted.kinds`: the
catalogue, the checker's rules and the workload limits of each scheme); a test keeps the
two key sets equal.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from certify.trusted.core.scenario import Scenario
from certify.trusted.kinds import scheme_key

if TYPE_CHECKING:
    from certify.dmpc.certificates import DmpcResult
    from certify.producers import Producer, Run
    from certify.results import Crosscheck, RunResult
    from certify.tube.certificates import TubeResult

__all__ = ["Scheme", "SCHEMES", "scheme_of"]

Say = Callable[[str], None]


@dataclass(frozen=True, slots=True)
class Scheme:
    """One scheme or variant, as the producers know it.

    Attributes
    ----------
    key : str
        The registry key, the trusted registry's too.
    title : str
        What the command line and the report call it.
    producers : callable
        ``producers()``: the scheme's producers by certificate id (:mod:`certify.producers`),
        its own lines' and those its extensions add; imported on first use.
    artefacts : callable
        ``artefacts(run)``: what its producers built (exact models, terminal set, plans),
        for the simulations and the report.
    crosscheck : callable
        ``crosscheck(result, progress=, stop=, dask=, workers=)``: the simulations.
    dask : bool
        Whether ``--dask`` applies: the thesis' local problems run on the cluster; the
        corrected variant accepts the option and records that it simulated serially.
    disagreement : str
        The report's label for the disagreement it plots.
    docs : str
        The page of the docs that explains it.
    """

    key: str
    title: str
    producers: Callable[[], Mapping[str, Producer]]
    artefacts: Callable[[Run], TubeResult | DmpcResult]
    crosscheck: Callable[..., Crosscheck]
    dask: bool
    disagreement: str
    docs: str


def _tube() -> Mapping[str, Producer]:
    from certify.tube.certificates import PRODUCERS

    return PRODUCERS


def _thesis() -> Mapping[str, Producer]:
    from certify.dmpc.certificates import THESIS_PRODUCERS

    return THESIS_PRODUCERS


def _corrected() -> Mapping[str, Producer]:
    from certify.dmpc.certificates import CORRECTED_PRODUCERS

    return CORRECTED_PRODUCERS


def _tube_artefacts(run: Run) -> TubeResult:
    from certify.tube.certificates import artefacts

    return artefacts(run)


def _thesis_artefacts(run: Run) -> DmpcResult:
    from certify.dmpc.certificates import thesis_artefacts

    return thesis_artefacts(run)


def _corrected_artefacts(run: Run) -> DmpcResult:
    from certify.dmpc.certificates import corrected_artefacts

    return corrected_artefacts(run)


def _tube_sim(result: RunResult, **kw: Any) -> Crosscheck:
    from certify.crosscheck import tube_crosscheck

    return tube_crosscheck(result, progress=kw.get("progress"), stop=kw.get("stop"))


def _thesis_sim(result: RunResult, **kw: Any) -> Crosscheck:
    from certify.crosscheck import dmpc_crosscheck

    return dmpc_crosscheck(result, **kw)


def _corrected_sim(result: RunResult, **kw: Any) -> Crosscheck:
    from certify.crosscheck import corrected_crosscheck

    return corrected_crosscheck(result, **kw)


_STATE_GAP = "max_(a,b) ‖x_a − x_b‖∞ (state units)"
_PI_NORM = "‖Πx‖₂ (state units)"

SCHEMES: dict[str, Scheme] = {
    k.key: k
    for k in (
        Scheme(
            key="tube",
            title="the centralised tube MPC",
            producers=_tube,
            artefacts=_tube_artefacts,
            crosscheck=_tube_sim,
            dask=False,
            disagreement=_STATE_GAP,
            docs="docs/certificates.md",
        ),
        Scheme(
            key="dmpc-thesis",
            title="the distributed MPC (the thesis' Algorithm 2)",
            producers=_thesis,
            artefacts=_thesis_artefacts,
            crosscheck=_thesis_sim,
            dask=True,
            disagreement=_PI_NORM,
            docs="docs/dmpc.md",
        ),
        Scheme(
            key="dmpc-corrected",
            title="the distributed MPC (corrected: reference tracking)",
            producers=_corrected,
            artefacts=_corrected_artefacts,
            crosscheck=_corrected_sim,
            dask=True,
            disagreement=_PI_NORM,
            docs="docs/dmpc.md",
        ),
    )
}
"""Every scheme and variant, by key."""


def scheme_of(s: Scenario) -> Scheme:
    """The registered scheme of a validated scenario (or of a draft's placeholder)."""
    return SCHEMES[scheme_key(s)]
