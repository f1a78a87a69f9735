"""The tube scheme's certificates of a relative state bound (docs/theory.md §5.6, Theorem S).

tube.tightened_states: every tightened set X_t = X_rel ⊖ R_t keeps 0 in its interior
(exact support sums, or rigorous upper bounds at scale:
:func:`certify.trusted.tube.states.state_tightening`).
tube.terminal_states: condition (iii), X_f ⊆ X_N, exact for the ellipsoidal terminal set.
"""

from __future__ import annotations

import time
from fractions import Fraction
from typing import Any

from certify.certificate import Certificate, Status, issue
from certify.trusted.core import ids
from certify.trusted.core.exact import format_rational
from certify.trusted.core.limits import MAX_EXACT_TIGHTENING_STATES
from certify.trusted.tube.model import TubeModel
from certify.trusted.tube.states import binding, exact_states, first_empty_step, least_bounds, state_rows
from certify.tube.terminals import KINDS

__all__ = ["certify_tightened_states", "certify_terminal_states"]


def _fmt(q: Fraction) -> str:
    return format_rational(q)


def _pair(tm: TubeModel, k: int) -> dict[str, Any]:
    i, j, r = state_rows(tm.s)[k]
    return {"pair": [i + 1, j + 1], "row": r + 1}


def certify_tightened_states(tm: TubeModel, error: str | None = None) -> Certificate:
    """Every X_t, t = 0..N, holds 0 in its interior; margin: the least relative room at N
    (``error``: why the float bounds of the tightening could not be computed)."""
    t0 = time.perf_counter()
    if error is not None:
        return issue(ids.TUBE_TIGHTENED_STATES, Status.INCONCLUSIVE, t0, reason=error[:300])
    tau = tm.state_tau
    assert tau is not None and tm.s.relative is not None
    exact = exact_states(tm.s)
    k, room = binding(tm.s, tau[tm.N])
    where = _pair(tm, k)
    r = where["row"] - 1
    witness = {
        **where,
        "tau_N": _fmt(tau[tm.N][k]),
        "least_bounds": [[_fmt(v) for v in row] for row in least_bounds(tm.s, tau)],
    }
    method = (
        "exact support sums τ_t = Σ_{s<t} h_W(((e_i − e_j)ᵀ⊗H_r)Φ^s)ᵀ)"
        if exact
        else "rigorous binary64 upper bounds of the support sums τ_t = Σ_{s<t} h_W(((e_i − e_j)ᵀ⊗H_r)Φ^s)ᵀ)"
    ) + (
        f" over every constrained pair ({tm.s.pair_count}: {tm.s.pairs_label}), as differences of the sparse "
        "column blocks of (I⊗H)Φ^s"
    )
    info = {"binding_pair": where["pair"], "row": where["row"], "room": float(room), "pairs": tm.s.pair_count}
    if room > 0:
        return issue(
            ids.TUBE_TIGHTENED_STATES, Status.PASS, t0, margin=float(room), method=method, witness=witness, info=info
        )
    step = first_empty_step(tm.s, tau, k)
    if not exact:
        return issue(
            ids.TUBE_TIGHTENED_STATES,
            Status.INCONCLUSIVE,
            t0,
            method=method,
            info=info,
            reason=(
                f"the upper bounds of the tightening leave row {where['row']} of pair {where['pair']} at "
                f"{float(room):.4g} ≤ 0 from step {step}; upper bounds prove no FAIL, and the exact sums are not "
                f"computed above {MAX_EXACT_TIGHTENING_STATES} agent states"
            ),
        )
    return issue(
        ids.TUBE_TIGHTENED_STATES,
        Status.FAIL,
        t0,
        margin=float(room),
        method=method,
        witness={**witness, "step": step},
        info=info,
        reason=(
            f"the disturbance's reach moves agents {where['pair'][0]} and {where['pair'][1]} apart by up to "
            f"{float(tau[tm.N][k]):.4g} in row {where['row']} of the relative bound by step {step}, reaching the bound "
            f"{float(tm.s.relative.h[r]):.4g}: X_{step} loses 0 from its interior, so the scheme's tightened problem cannot "
            "keep this bound near agreement (a looser bound, a smaller disturbance or a shorter horizon)"
        ),
    )


def certify_terminal_states(tm: TubeModel, terminal: Any, tight_ok: bool) -> Certificate:
    """Condition (iii), X_f ⊆ X_N, for the proved terminal set (its kind proved it while
    finding the set: the ellipsoid's level is capped by it, the polytope's search carries
    the state rows and each is bounded over X_f like an input row)."""
    t0 = time.perf_counter()
    if not tight_ok:
        return issue(ids.TUBE_TERMINAL_STATES, Status.INCONCLUSIVE, t0, reason="needs tube.tightened_states PASS")
    if terminal is None:
        return issue(ids.TUBE_TERMINAL_STATES, Status.INCONCLUSIVE, t0, reason="no terminal set was proved")
    if not terminal.states_ok or terminal.states_margin is None:
        return issue(
            ids.TUBE_TERMINAL_STATES,
            Status.INCONCLUSIVE,
            t0,
            reason=f"condition (iii) was not proved for the {terminal.kind} terminal set found",
        )
    tau = tm.state_tau
    assert tau is not None
    k, _room = binding(tm.s, tau[tm.N])
    return issue(
        ids.TUBE_TERMINAL_STATES,
        Status.PASS,
        t0,
        margin=float(terminal.states_margin),
        method=KINDS[terminal.kind].how_states,
        witness=terminal.witness_states,
        info={"binding_pair": _pair(tm, k)["pair"], "row": _pair(tm, k)["row"]},
    )
