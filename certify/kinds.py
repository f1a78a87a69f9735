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

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from certify.trusted.core.scenario import Scenario
from certify.trusted.kinds import scheme_key

if TYPE_CHECKING:
    from certify.analysis.gain import GainResult
    from certify.analysis.graph import SpectralEnclosure
    from certify.certificate import Certificate
    from certify.dmpc.certificates import DmpcResult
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
    certify : callable
        ``certify(s, gain, enclosure, say)``: the scheme's own certificates, in the
        catalogue's order, with the artefacts the simulations and the report use.
    crosscheck : callable
        ``crosscheck(result, progress=, stop=, dask=, workers=)``: the simulations.
    dask : bool
        Whether ``--dask`` applies: the thesis' local problems run on the cluster; the
        corrected variant accepts the option and records that it simulated serially.
    disagreement : str
        The report's label for the disagreement it plots.
    docs : str
        The page of the docs that explains it.
    switching : callable, optional
        ``switching(s, certificates)``: the certificates of the trusted registry's
        switching theorem (``SchemeRules.switching``), for ``[network]`` under switching.
    """

    key: str
    title: str
    certify: Callable[[Scenario, GainResult, SpectralEnclosure, Say], TubeResult | DmpcResult]
    crosscheck: Callable[..., Crosscheck]
    dask: bool
    disagreement: str
    docs: str
    switching: Callable[[Scenario, Sequence[Certificate]], list[Certificate]] | None = None


def _tube(s: Scenario, gain: GainResult, enc: SpectralEnclosure, say: Say) -> TubeResult:
    from certify.tube import certify_tube

    return certify_tube(s, gain, progress=say)


def _dmpc(s: Scenario, gain: GainResult, enc: SpectralEnclosure, say: Say) -> DmpcResult:
    from certify.dmpc import certify_dmpc

    return certify_dmpc(s, enc, progress=say)


def _corrected(s: Scenario, gain: GainResult, enc: SpectralEnclosure, say: Say) -> DmpcResult:
    from certify.dmpc import certify_dmpc_corrected

    return certify_dmpc_corrected(s, enc, progress=say)


def _tube_sim(result: RunResult, **kw: Any) -> Crosscheck:
    from certify.crosscheck import tube_crosscheck

    return tube_crosscheck(result, progress=kw.get("progress"), stop=kw.get("stop"))


def _thesis_sim(result: RunResult, **kw: Any) -> Crosscheck:
    from certify.crosscheck import dmpc_crosscheck

    return dmpc_crosscheck(result, **kw)


def _corrected_sim(result: RunResult, **kw: Any) -> Crosscheck:
    from certify.crosscheck import corrected_crosscheck

    return corrected_crosscheck(result, **kw)


def _tube_switching(s: Scenario, certs: Sequence[Certificate]) -> list[Certificate]:
    from certify.tube.switching import certify_switching_tube

    return [certify_switching_tube(s, certs)]


def _corrected_switching(s: Scenario, certs: Sequence[Certificate]) -> list[Certificate]:
    from certify.dmpc.switching import certify_switching_corrected

    return [certify_switching_corrected(s, certs)]


_STATE_GAP = "max_(a,b) ‖x_a − x_b‖∞ (state units)"
_PI_NORM = "‖Πx‖₂ (state units)"

SCHEMES: dict[str, Scheme] = {
    k.key: k
    for k in (
        Scheme(
            key="tube",
            title="the centralised tube MPC",
            certify=_tube,
            crosscheck=_tube_sim,
            dask=False,
            disagreement=_STATE_GAP,
            docs="docs/certificates.md",
            switching=_tube_switching,
        ),
        Scheme(
            key="dmpc-thesis",
            title="the distributed MPC (the thesis' Algorithm 2)",
            certify=_dmpc,
            crosscheck=_thesis_sim,
            dask=True,
            disagreement=_PI_NORM,
            docs="docs/dmpc.md",
        ),
        Scheme(
            key="dmpc-corrected",
            title="the distributed MPC (corrected: reference tracking)",
            certify=_corrected,
            crosscheck=_corrected_sim,
            dask=True,
            disagreement=_PI_NORM,
            docs="docs/dmpc.md",
            switching=_corrected_switching,
        ),
    )
}
"""Every scheme and variant, by key."""


def scheme_of(s: Scenario) -> Scheme:
    """The registered scheme of a validated scenario (or of a draft's placeholder)."""
    return SCHEMES[scheme_key(s)]
