"""The tube scheme's certificates of a relative state bound (docs/theory.md §5.6, Theorem S).

tube.tightened_states: every tightened set X_t = X_rel ⊖ R_t keeps 0 in its interior
(exact support sums, :func:`certify.trusted.tube.states.state_tightening`).
tube.terminal_states: condition (iii), X_f ⊆ X_N, exact for the ellipsoidal terminal set.
"""

from __future__ import annotations

import time
from fractions import Fraction
from typing import Any

from certify.certificate import Certificate, Status, issue
from certify.trusted.core.exact import format_rational
from certify.trusted.tube.model import TubeModel
from certify.trusted.tube.states import (
    binding,
    ellipsoid_state_margin,
    first_empty_step,
    state_rows,
    terminal_state_margin,
)

__all__ = ["certify_tightened_states", "certify_terminal_states"]


def _fmt(q: Fraction) -> str:
    return format_rational(q)


def _pair(tm: TubeModel, k: int) -> dict[str, Any]:
    i, j, r = state_rows(tm.s)[k]
    return {"pair": [i + 1, j + 1], "row": r + 1}


def certify_tightened_states(tm: TubeModel) -> Certificate:
    """Every X_t, t = 0..N, holds 0 in its interior; margin: the least relative room at N."""
    t0 = time.perf_counter()
    tau = tm.state_tau
    assert tau is not None and tm.s.rel_h is not None
    k, room = binding(tm.s, tau[tm.N])
    where = _pair(tm, k)
    r = where["row"] - 1
    witness = {**where, "tau_N": _fmt(tau[tm.N][k])}
    method = (
        "exact support sums τ_t = Σ_{s<t} h_W(((e_i − e_j)ᵀ⊗H_r)Φ^s)ᵀ) over every constrained pair "
        f"({len(tm.s.state_pairs)} {tm.s.relative_pairs}), one exact product with Φ per step"
    )
    info = {"binding_pair": where["pair"], "row": where["row"], "room": float(room), "pairs": len(tm.s.state_pairs)}
    if room > 0:
        return issue("tube.tightened_states", Status.PASS, t0, margin=float(room), method=method, witness=witness, info=info)
    step = first_empty_step(tm.s, tau, k)
    return issue(
        "tube.tightened_states",
        Status.FAIL,
        t0,
        margin=float(room),
        method=method,
        witness={**witness, "step": step},
        info=info,
        reason=(
            f"the disturbance's reach moves agents {where['pair'][0]} and {where['pair'][1]} apart by up to "
            f"{float(tau[tm.N][k]):.4g} in row {where['row']} of the relative bound by step {step}, reaching the bound "
            f"{float(tm.s.rel_h[r]):.4g}: X_{step} loses 0 from its interior, so the scheme's tightened problem cannot "
            "keep this bound near agreement (a looser bound, a smaller disturbance or a shorter horizon)"
        ),
    )


def certify_terminal_states(tm: TubeModel, terminal: Any, tight_ok: bool) -> Certificate:
    """Condition (iii), X_f ⊆ X_N, for the proved terminal set."""
    t0 = time.perf_counter()
    if not tight_ok:
        return issue("tube.terminal_states", Status.INCONCLUSIVE, t0, reason="needs tube.tightened_states PASS")
    if terminal is None:
        return issue("tube.terminal_states", Status.INCONCLUSIVE, t0, reason="no terminal set was proved")
    data = terminal.data
    if "alpha" not in data or "P" not in data:
        return issue(
            "tube.terminal_states",
            Status.INCONCLUSIVE,
            t0,
            reason="condition (iii) is proved for the ellipsoidal terminal set only in this release",
        )
    tau = tm.state_tau
    assert tau is not None
    rows = ellipsoid_state_margin(tm.s, tau[tm.N], data["P"], data["alpha"])
    worst = min(rows, key=lambda v: (v[1] * v[1] - v[2]) if v[1] >= 0 else Fraction(-1))
    got = terminal_state_margin(rows)
    where = _pair(tm, worst[0])
    if got is None:
        return issue(
            "tube.terminal_states",
            Status.INCONCLUSIVE,
            t0,
            reason=f"this X_f reaches beyond X_N at pair {where['pair']} row {where['row']}: condition (iii) is not met "
            "by the set found (a smaller level would be needed)",
        )
    return issue(
        "tube.terminal_states",
        Status.PASS,
        t0,
        margin=float(got),
        method="exact: the support of X_f along (e_i − e_j)⊗H_rᵀ is √(2α·H_rP⁻¹H_rᵀ) (a row in D), compared with "
        "h_r − τ_N at the pair with the largest τ_N, squared (margin: 1 − support²/room², least over the rows)",
        witness={"kind": data.get("kind", "ellipsoid")},
        info={"binding_pair": where["pair"], "row": where["row"]},
    )
