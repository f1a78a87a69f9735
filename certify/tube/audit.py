"""The published-design audit of the thesis' terminal set (Chapter 2, Lemma 6).

The thesis builds X^f as the nominal maximal admissible set (constant U, no tightening)
and takes X^f_N = X^f ⊖ R_N.  This rebuilds that set exactly — the Gilbert–Tan index is
proved by the implied rows of the next step — and looks for a point of X^f_N that the
worst disturbance pushes out, which refutes the invariance the thesis' argument needs.
"""

from __future__ import annotations

from typing import Any

from certify.certificate import Certificate, Status, maker
from certify.trusted.core import ids
from certify.trusted.core.exact import format_rational
from certify.trusted.tube.model import TubeModel, fmat, mat_to_rows
from sets import HPolytope, SetError, VerificationError, maximal_admissible_set

__all__ = ["certify_terminal_as_published", "AUDIT_DIM"]

AUDIT_DIM = 16
"""The audit's exact nominal set is built for (M − 1)·n up to this size."""


def _fmt(q: Any) -> str:
    return format_rational(q)


def certify_terminal_as_published(tm: TubeModel) -> Certificate:
    """tube.terminal.as_published: the thesis' construction — the nominal maximal admissible
    set X^f (constant U, no tightening), then X^f_N = X^f ⊖ R_N (Lemma 6) — tested against
    condition (ii).  Thesis errata 3 and 4."""
    N = tm.N
    done = maker(ids.TUBE_TERMINAL_AS_PUBLISHED)
    cylinder = (
        "in the full state space X^f is a cylinder along the consensus subspace and is not bounded "
        "(thesis error, docs/theory.md §9.3); it is computed here in disagreement coordinates"
    )
    if (tm.M - 1) * tm.n > AUDIT_DIM:
        return done(
            Status.INCONCLUSIVE,
            exact=False,
            reason=f"the audit rebuilds the thesis' nominal set exactly, for (M − 1)·n ≤ {AUDIT_DIM} only; {cylinder}",
        )
    try:
        Gr = mat_to_rows(tm.G)
        O = maximal_admissible_set(mat_to_rows(tm.Phi_D), mat_to_rows(tm.C_D), HPolytope(Gr, list(tm.g)), max_steps=300)
    except (ArithmeticError, SetError, VerificationError) as exc:
        return done(Status.INCONCLUSIVE, exact=False, reason=f"nominal X^f not found: {exc}; {cylinder}")
    F = [list(r) for r in O.polytope.H]
    f = list(O.polytope.h)
    Fm = fmat(F)
    # X^f ⊖ R_N: f_i − Σ_{s<N} h_W((F_i Φ_D^s T)ᵀ)
    fN = list(f)
    for s_ in range(N):
        rows = mat_to_rows(Fm * tm.phi_d_power(s_) * tm.T)
        fN = [v - tm.support_w(r) for v, r in zip(fN, rows, strict=True)]
    XN = HPolytope(F, fN)
    FPhi = mat_to_rows(Fm * tm.Phi_D)
    FPN = mat_to_rows(Fm * tm.phi_d_power(N) * tm.T)
    worst = None
    for i in range(len(F)):
        beta = fN[i] - tm.support_w(FPN[i])
        try:
            cert = XN.support_certificate(FPhi[i])
        except (ArithmeticError, VerificationError):
            continue
        if cert.value > beta and (worst is None or cert.value - beta > worst[0]):
            worst = (cert.value - beta, i, cert.x)
    info = {"errata": "3, 4", "nominal_index": O.index, "rows": len(F)}
    if worst is None:
        return done(
            Status.INCONCLUSIVE,
            exact=False,
            info=info,
            reason=f"no violation of condition (ii) was found for this example; {cylinder}",
        )
    gap, i, z = worst
    return done(
        Status.FAIL,
        method="nominal maximal admissible set (exact witnesses), Pontryagin difference by exact support sums, "
        "then one exact LP per facet of X^f_N",
        witness={
            "nominal_index": O.index,
            "implied": [r.witness.to_json() for r in O.implied],
            "row": i,
            "z": [_fmt(v) for v in z],
        },
        reason=(
            f"condition (ii) fails for the thesis' terminal set: a point z ∈ X^f_N and the worst disturbance "
            f"leave facet {i} "
            f"by {float(gap):.3g}, so Lemma 6's argument does not give recursive feasibility "
            f"(thesis error, docs/theory.md §9.4); {cylinder}"
        ),
        info=info,
    )
