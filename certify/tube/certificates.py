"""Certificates of the centralised tube-based robust MPC (thesis Chapter 2, Algorithm 1).

One function per certificate, all built through :func:`certify.certificate.issue`.
Floats search (the terminal set, the modal contraction, an initial plan); every PASS
rests on exact rational arithmetic in :mod:`certify.trusted`:

- the tightened input sets from exact sparse support sums;
- the terminal set, of one of two kinds behind one interface (:class:`Terminal`): a
  polytope found by a float Gilbert–Tan search and proved row by row with safe bounds
  (:mod:`certify.tube.polytope`), or a modal ellipsoid proved by two scalar inequalities
  (:mod:`certify.tube.ellipsoid`);
- an exactly simulated rational initial plan;
- the disagreement bound from an exact geometric tail (small networks) or from the
  modal contraction.

``[mpc] terminal = "auto"`` tries the polytope first when the disagreement dimension
(M − 1)·n is at most :data:`POLYTOPE_DIM`, else the ellipsoid first; the other kind is
tried when the first is not proved.  The bundle records which kind was proved.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from fractions import Fraction
from typing import Any

from certify.analysis.modal import ModalContraction, modal_contraction
from certify.certificate import Certificate, Status, issue
from certify.producers import Producer, Run
from certify.trusted.core import ids
from certify.trusted.core.claims import Entry
from certify.trusted.core.exact import format_rational, sqrt_upper
from certify.trusted.core.lp import DualWitness, verify_dual
from certify.trusted.core.roots import spectral_class
from certify.trusted.core.scenario import Scenario
from certify.trusted.tube.model import TAIL_TERMS, TubeModel, initial_lp
from certify.trusted.tube.states import state_rows
from certify.trusted.tube.terminal import disagreement_bound_sq
from certify.tube.initial import Plan, find_plan
from certify.tube.polytope import NegativeBound
from certify.tube.terminals import KINDS, POLYTOPE_DIM, Terminal, kinds_to_try

__all__ = ["TubeResult", "Terminal", "PRODUCERS", "artefacts", "with_model", "POLYTOPE_DIM", "TAIL_DIM"]

TAIL_DIM = 16
"""Up to this M·n the disagreement bound uses the exact geometric tail; above, the modal
contraction."""


def _fmt(q: Fraction) -> str:
    return format_rational(q)


def _undecided(ident: str, reason: str, **kw: Any) -> Certificate:
    return issue(ident, Status.INCONCLUSIVE, time.perf_counter(), reason=reason, **kw)


@dataclass(frozen=True, slots=True)
class TubeResult:
    """The exact artefacts of the tube certificates that the simulator and reports use."""

    model: TubeModel | None
    terminal: Terminal | None
    disagreement_bound: Fraction | None
    modal: ModalContraction | None = None


# ---------------------------------------------------------------- tube.tightened_inputs


def certify_tightened(tm: TubeModel, *, say: Callable[[str], None]) -> Certificate:
    """Every U_t, t = 0..N, keeps 0 in its interior (exact sparse support sums)."""
    t0 = time.perf_counter()
    N = tm.N
    how_s = "exact sparse sums" if tm.sigma_exact else "rigorous float bounds"
    say(f"tightened input sets ({tm.M} agents, {N} steps, {how_s})")
    try:
        bounds = [tm.tightened_bounds(t) for t in range(N + 1)]
    except (ValueError, OverflowError) as exc:  # the float bounds refused or overflowed
        return issue(ids.TUBE_TIGHTENED_INPUTS, Status.INCONCLUSIVE, t0, reason=str(exc)[:300])
    low = min((b, t, r) for t, row in enumerate(bounds) for r, b in enumerate(row))
    ok = low[0] > 0
    witness: dict[str, Any] = {"min_bounds": [_fmt(min(row)) for row in bounds]}
    if len(bounds[0]) * (N + 1) <= 4000:
        witness["bounds"] = [[_fmt(v) for v in row] for row in bounds]
    p = len(tm.s.u_H)
    how = (
        "exact support sums Σ_{s<t} h_W((G_r(L⊗K)Φ^s)ᵀ) from sparse per-agent block products"
        if tm.sigma_exact
        else "rigorous upper bounds of the support sums Σ_{s<t} h_W((G_r(L⊗K)Φ^s)ᵀ) in binary64 with error bounds"
    )
    if not ok and not tm.sigma_exact:
        return issue(
            ids.TUBE_TIGHTENED_INPUTS,
            Status.INCONCLUSIVE,
            t0,
            method=how,
            reason=(
                f"the upper bounds of the tightening leave input row {low[2] % p + 1} of agent {low[2] // p + 1} at "
                f"{float(low[0]):.4g} ≤ 0 in U_{low[1]}; upper bounds prove no FAIL, and the exact sums are not "
                "computed at this size"
            ),
        )
    return issue(
        ids.TUBE_TIGHTENED_INPUTS,
        Status.PASS if ok else Status.FAIL,
        t0,
        margin=float(low[0]),
        method=how,
        witness=witness,
        reason=""
        if ok
        else (
            f"U_{low[1]} loses 0 from its interior: input row {low[2] % p + 1} of agent {low[2] // p + 1} keeps "
            f"{float(low[0]):.4g} after tightening; the disturbance bound is too large for this gain and horizon"
        ),
        info={
            "min_bound_by_t": [float(min(row)) for row in bounds],
            "max_bound_by_t": [float(max(row)) for row in bounds],
        },
    )


# ---------------------------------------------------------------- the terminal set


def find_terminal(
    tm: TubeModel, mc: ModalContraction | None, *, say: Callable[[str], None]
) -> tuple[Terminal | None, NegativeBound | None, list[str]]:
    """The first kind that is proved; the attempts' reasons otherwise."""
    notes: list[str] = []
    negative: NegativeBound | None = None
    best: Terminal | None = None
    for k in kinds_to_try(tm.s):
        kind = k.kind
        got = k.find(tm, mc, say)
        if isinstance(got, NegativeBound):
            negative = got
            notes.append(
                f"polytope: the exact tightened bound ū_(N+{got.j}) of row {got.row + 1} is {float(got.exact or 0):.4g} < 0"
            )
            break
        if isinstance(got, str):
            notes.append(f"{kind}: {got}")
            continue
        if got.ok:
            return got, None, notes
        notes.append(f"{kind}: {got.reason or 'not proved'}")
        best = best or got
    if negative is None:
        notes.extend(_what_to_try(tm))
    return best, negative, notes


def _what_to_try(tm: TubeModel) -> list[str]:
    """Hints with numbers when no terminal set was proved: the kinds not tried, and how
    much of the input bound the disturbance already uses by step N (the tightening is
    linear in W, so scaling w_inf by s scales the used part by s)."""
    s = tm.s
    out = []
    tried = [k.kind for k in kinds_to_try(s)]
    for other in KINDS:
        if other not in tried:
            out.append(f'try: terminal = "{other}" (mpc.terminal = "{s.terminal}" tried only the {tried[0]})')
    g = [float(v) for v in tm.g]
    low = [float(v) for v in tm.tightened_bounds(s.horizon)]
    used = max((1 - b / a) for a, b in zip(g, low, strict=True) if a > 0)
    if used > 0:
        out.append(
            f"by step N the disturbance already uses {used:.0%} of the input bound (the tightening is linear in w_inf: "
            f"w_inf/2 uses {used / 2:.0%})"
            + (", and a relative state bound's tightening grows with every step" if s.relative is not None else "")
        )
    return out


def certify_terminal(
    tm: TubeModel, terminal: Terminal | None, negative: NegativeBound | None, notes: list[str], started: float
) -> list[Certificate]:
    """tube.terminal_constraints, tube.terminal_invariance, tube.terminal_nonempty."""
    reason = "; ".join(notes) or "no terminal set was found"
    if terminal is None:
        nonempty: Certificate
        if negative is not None and negative.exact is not None and negative.exact < 0:
            nonempty = issue(
                ids.TUBE_TERMINAL_NONEMPTY,
                Status.FAIL,
                started,
                method="exact tightened bound: every X_f with (i), (ii) keeps (L⊗K)Φ^j x ∈ U_{N+j}, "
                "so 0 ∈ X_f needs ū_{N+j} ≥ 0",
                witness={
                    "refutation": "negative_bound",
                    "j": negative.j,
                    "row": negative.row,
                    "bound": _fmt(negative.exact),
                },
                reason=(
                    f"no terminal set with 0 inside satisfies (i) and (ii): the tightened bound of input row "
                    f"{negative.row % len(tm.s.u_H) + 1} of agent {negative.row // len(tm.s.u_H) + 1} at step N + "
                    f"{negative.j} is exactly {float(negative.exact):.4g} < 0 — the disturbance accumulated over that many "
                    "steps exhausts the input bound"
                ),
            )
        else:
            nonempty = issue(ids.TUBE_TERMINAL_NONEMPTY, Status.INCONCLUSIVE, started, reason=reason)
        # the reason once, on the first line; the other two point to it
        see = "no terminal set was proved (why: tube.terminal_constraints)"
        if nonempty.status is Status.INCONCLUSIVE:
            nonempty = issue(ids.TUBE_TERMINAL_NONEMPTY, Status.INCONCLUSIVE, started, reason=see)
        return [
            issue(ids.TUBE_TERMINAL_CONSTRAINTS, Status.INCONCLUSIVE, started, reason=reason),
            issue(ids.TUBE_TERMINAL_INVARIANCE, Status.INCONCLUSIVE, started, reason=see),
            nonempty,
        ]
    info = {**terminal.info, "notes": notes}
    kind = terminal.kind
    how = KINDS[kind]
    how_i, how_ii = how.how_constraints, how.how_invariance
    margin = terminal.nonempty_margin
    ok_n = margin is not None and margin > 0
    later = time.perf_counter()  # the search and the proofs are charged to (i)
    return [
        issue(
            ids.TUBE_TERMINAL_CONSTRAINTS,
            Status.PASS if terminal.constraints_ok else Status.INCONCLUSIVE,
            started,
            method=f"{kind} terminal set; {how_i}",
            witness=terminal.witness_constraints,
            reason="" if terminal.constraints_ok else terminal.reason or "not proved",
            info=info,
        ),
        issue(
            ids.TUBE_TERMINAL_INVARIANCE,
            Status.PASS if terminal.invariance_ok else Status.INCONCLUSIVE,
            later,
            margin=None
            if terminal.invariance_margin is None or not terminal.invariance_ok
            else float(terminal.invariance_margin),
            method=f"{kind} terminal set; {how_ii}",
            witness=terminal.witness_invariance,
            reason="" if terminal.invariance_ok else terminal.reason or "not proved",
            info=info,
        ),
        issue(
            ids.TUBE_TERMINAL_NONEMPTY,
            Status.PASS if ok_n else (Status.FAIL if margin is not None else Status.INCONCLUSIVE),
            later,
            margin=float(margin) if margin is not None else None,
            method="exact: the radius of an ∞-ball around 0 inside X_f " + how.how_nonempty,
            witness=terminal.nonempty_witness,
            reason=""
            if ok_n
            else ("0 is not in the interior of X_f" if margin is not None else terminal.reason or "not proved"),
        ),
    ]


# ---------------------------------------------------------------- initial feasibility


def certify_initial(tm: TubeModel, terminal: Terminal | None, ready: bool, *, say: Callable[[str], None]) -> Certificate:
    """Problem 2 is feasible at x0: an exactly admissible rational plan."""
    t0 = time.perf_counter()
    if terminal is None or not ready:
        return _undecided(ids.TUBE_INITIAL_FEASIBILITY, "needs the tightened sets and a proved terminal set")
    kind = KINDS[terminal.kind]
    got = find_plan(tm.s, tm.K, tm.tightened_bounds, terminal.data, kind, progress=say, state_tau=tm.state_tau)
    if isinstance(got, Plan):
        flat = [_fmt(v) for step in got.c for ci in step for v in ci]
        return issue(
            ids.TUBE_INITIAL_FEASIBILITY,
            Status.PASS,
            t0,
            margin=float(got.slack),
            method="sparse QP (Clarabel) with shrunk bounds; the rational plan simulated exactly from x0 satisfies every "
            "input bound"
            + (", every tightened relative state bound" if tm.state_tau is not None else "")
            + " and the terminal condition (margin: its smallest input slack)",
            witness={"c": flat},
        )
    rows = kind.refutation_rows(tm, terminal) if tm.N * tm.M * tm.m <= 400 else None
    if rows is not None:
        F, f, extra = rows
        far = _farkas(tm, F, f)
        if far is not None:
            return issue(
                ids.TUBE_INITIAL_FEASIBILITY,
                Status.FAIL,
                t0,
                method="Farkas certificate y ≥ 0, Aᵀy = 0, bᵀy < 0 for Problem 2 at x0, verified exactly" + kind.enlarged,
                witness={"farkas": far, **extra},
                reason="Problem 2 is infeasible at x0: x0 is too far from consensus for this horizon and these bounds"
                + _state_rows_named(tm, far, len(F)),
            )
    return issue(ids.TUBE_INITIAL_FEASIBILITY, Status.INCONCLUSIVE, t0, reason=got)


def _state_rows_named(tm: TubeModel, far: dict[str, Any], terminal_rows: int) -> str:
    """The relative state rows a Farkas certificate uses, in words ("" when none): the rows
    of Problem 2 come as N input blocks, the terminal rows, then N blocks of state rows."""
    if tm.state_tau is None:
        return ""

    start = tm.N * len(tm.g) + terminal_rows
    rows = state_rows(tm.s)
    used = sorted(int(k) - start for k in far.get("y", {}) if int(k) >= start)
    if not used:
        return ""
    t, k = divmod(used[0], len(rows))
    i, j, r = rows[k]
    return (
        f"; the refutation uses {len(used)} relative state row(s), first row {r + 1} of agents {i + 1} and {j + 1} "
        f"at t = {t}"
    )


def _farkas(tm: TubeModel, F: list[list[Fraction]], f: list[Fraction]) -> dict[str, Any] | None:
    """A Farkas certificate of Problem 2 from the exact LP (small problems only), with the
    polytope {Fz ≤ f} (the terminal set, or one that contains it) as terminal constraint."""
    import numpy as np

    from sets._lp import LPStatus, maximize
    from sets.witness import rebuild_dual

    A, b = initial_lp(tm, F, f)
    cols = len(A[0])
    obj = [Fraction(0)] * cols + [Fraction(1)]
    # the rows as they are first, then each scaled to unit ∞-norm (a polytopic X_f has
    # integer rows of very different sizes, and HiGHS called one such LP unbounded); a
    # Farkas vector ŷ of scaled rows is y_i = ŷ_i/s_i for the rows as they are
    for scale in ([Fraction(1)] * len(A), [max((abs(v) for v in r), default=Fraction(0)) or Fraction(1) for r in A]):
        Aug = [[v / s for v in r] + [Fraction(1)] for r, s in zip(A, scale, strict=True)]
        Aug.append([Fraction(0)] * cols + [Fraction(1)])
        bb = [v / s for v, s in zip(b, scale, strict=True)] + [Fraction(1)]
        lp = maximize(
            np.array([float(v) for v in obj]),
            np.array([[float(v) for v in r] for r in Aug]),
            np.array([float(v) for v in bb]),
        )
        if lp.status is not LPStatus.OPTIMAL:
            continue
        w = rebuild_dual(Aug, bb, obj, lp)
        if w is None or w.bound >= 0:
            continue
        y = {i: v / scale[i] for i, v in w.y.items() if i < len(A)}
        far = DualWitness(y, sum((v * b[i] for i, v in y.items()), Fraction(0)))
        if verify_dual(A, b, [Fraction(0)] * cols, far) and far.bound < 0:
            return far.to_json()
    return None


# ---------------------------------------------------------------- recursive feasibility


def certify_recursive(certs: dict[str, Certificate], states: tuple[str, ...] = ()) -> Certificate:
    """The conjunction of the tightening, (i) and (ii) (shift the plan, append 0), and with a
    state bound its tightening and (iii) (Theorem S)."""
    needed = (ids.TUBE_TIGHTENED_INPUTS, ids.TUBE_TERMINAL_CONSTRAINTS, ids.TUBE_TERMINAL_INVARIANCE, *states)
    st = [certs[i].status for i in needed]
    ok = all(v is Status.PASS for v in st)
    failed = any(v is Status.FAIL for v in st)
    bad = [i for i, v in zip(needed, st, strict=True) if v is not Status.PASS]
    return issue(
        ids.TUBE_RECURSIVE_FEASIBILITY,
        Status.PASS if ok else (Status.FAIL if failed else Status.INCONCLUSIVE),
        time.perf_counter(),
        exact=ok or failed,
        method="the shifted sequence with a 0 appended is admissible at k+1 (thesis Lemma 6 with the corrected terminal "
        "conditions (i), (ii)" + (", and Theorem S for the state bounds: their tightening and (iii))" if states else ")"),
        reason="" if ok else f"{', '.join(bad)} not PASS",
    )


# ---------------------------------------------------------------- disagreement bound


def certify_disagreement(
    tm: TubeModel, certs: dict[str, Certificate], mc: ModalContraction | None, *, say: Callable[[str], None]
) -> tuple[Certificate, Fraction | None]:
    """limsup max_{a,b} ‖x_a − x_b‖∞ ≤ β, given c(k) → 0."""
    t0 = time.perf_counter()
    pre = (ids.TUBE_RECURSIVE_FEASIBILITY, ids.TUBE_INITIAL_FEASIBILITY)
    if not all(certs[i].status is Status.PASS for i in pre):
        return _undecided(ids.TUBE_DISAGREEMENT_BOUND, "needs recursive and initial feasibility (c(k) → 0)"), None
    say("disagreement bound")
    why_c = "c(k) → 0 (the cost Σ‖c‖² decreases by ‖c(0|k)‖² along the shifted plan), "
    if tm.M * tm.n <= TAIL_DIM:
        try:
            k, gamma = tm.contraction()
        except ArithmeticError as exc:
            return _undecided(ids.TUBE_DISAGREEMENT_BOUND, str(exc)), None
        per = [(tm.infinite_support_bound(e, TAIL_TERMS, k, gamma), a, b, i) for a, b, i, e in tm.disagreement_directions()]
        beta, *worst = max(per)
        return issue(
            ids.TUBE_DISAGREEMENT_BOUND,
            Status.PASS,
            t0,
            method=why_c + f"so the disagreement tends to R∞ = ⊕ Φ_D^s T W; β = max over pairs of Σ_{{s<{TAIL_TERMS}}} h_W "
            f"exactly + a geometric tail with ‖ΠΦ^{k}‖∞ = γ < 1",
            witness={
                "method": "tail",
                "beta": _fmt(beta),
                "terms": TAIL_TERMS,
                "k": k,
                "gamma": _fmt(gamma),
                "per_pair": [[a + 1, b + 1, i + 1, _fmt(v)] for v, a, b, i in per],
            },
            info={"beta": float(beta), "worst_pair": [w + 1 for w in worst]},
        ), beta
    if mc is None:
        return _undecided(ids.TUBE_DISAGREEMENT_BOUND, "no common contraction of the modes was proved"), None
    beta_sq = disagreement_bound_sq(tm.s, mc.P, mc.rho)
    beta = sqrt_upper(beta_sq, bits=32)
    return issue(
        ids.TUBE_DISAGREEMENT_BOUND,
        Status.PASS,
        t0,
        method=why_c + "and V(Πx⁺) ≤ (ρ√V(Πx) + σ_W)², so limsup √V(Πx) ≤ σ_W/(1 − ρ); then |x_a − x_b|_i ≤ "
        "√(2(P⁻¹)_ii)·√V(Πx) — β² = 2·max_i(P⁻¹)_ii·σ_W²/(1 − ρ)², β rounded up",
        witness={
            "method": "modal",
            "P": [[_fmt(v) for v in r] for r in mc.P],
            "rho": _fmt(mc.rho),
            **mc.enclosure_witness(),
            "beta": _fmt(beta),
        },
        info={"beta": float(beta), "rho": float(mc.rho)},
    ), beta


# ---------------------------------------------------------------- the rest


def certify_consensus_mode(s: Scenario) -> Certificate:
    """The agreed trajectory follows A (information)."""
    t0 = time.perf_counter()
    cls = spectral_class(s.A)
    kind = cls["class"]
    text = {
        "stable": "the agreed trajectory x⁺ = Ax decays to 0",
        "marginal": "the agreed trajectory x⁺ = Ax stays on a bounded orbit when the unit-circle eigenvalues are semisimple",
        "unstable": (
            "the agents agree but diverge together: x⁺ = Ax is unstable, so the state is not confined "
            "to a bounded set (thesis error, docs/theory.md §9.5); only the disagreement is"
        ),
    }.get(kind, "the class of A could not be decided")
    return issue(
        ids.TUBE_CONSENSUS_MODE,
        Status.PASS,
        t0,
        method=f"spectral class of A ({cls['method']})",
        witness={"class": kind},
        info={"class": kind, "spectral_radius": cls["spectral_radius"], "meaning": text},
    )


# ---------------------------------------------------------------- the producers

_NO_GAIN = "gain.riccati is not PASS: the tube construction needs a certified gain with Schur disagreement modes"


def _model(run: Run) -> TubeModel | None:
    """The exact tube model, None without a certified gain (the run's shared artefact)."""
    gain = run.gain
    ok = gain.certificate.status is Status.PASS and gain.K is not None
    return run.memo("tube.model", lambda: TubeModel(run.scenario, gain.K) if ok and gain.K is not None else None)


def _modal(run: Run) -> ModalContraction | None:
    """The common contraction of the disagreement modes (LMI, bisection on ρ), when the
    gain's enclosure is proved."""

    def make() -> ModalContraction | None:
        tm, enc = _model(run), run.gain.enclosure
        if tm is None or enc.lower is None or enc.upper is None:
            return None
        run.say("common contraction of the disagreement modes (LMI, bisection on ρ)")
        mc = modal_contraction(tm.s.A, tm.s.B, tm.K, enc.lower, enc.upper)
        return replace(mc, enclosure=enc.witness()) if mc is not None else None

    return run.memo("tube.modal", make)


def _state_error(run: Run, tm: TubeModel) -> str | None:
    """Why the tightened relative state bounds could not be computed (Theorem S,
    docs/theory.md §5.6), None when they were (or the scenario has none)."""

    def make() -> str | None:
        if tm.s.relative is None:
            return None
        run.say("tightened relative state bounds")
        try:
            tm.state_tau  # noqa: B018 (computed and cached here)
        except (ValueError, OverflowError) as exc:  # the float bounds refused or overflowed
            return str(exc)
        return None

    return run.memo("tube.state_error", make)


def _terminal_lines(run: Run, tm: TubeModel) -> dict[str, Certificate]:
    """tube.terminal_constraints, tube.terminal_invariance and tube.terminal_nonempty,
    decided together by one terminal-set search."""

    def make() -> dict[str, Certificate]:
        _modal(run)
        started = time.perf_counter()
        error = _state_error(run, tm)  # τ first: the terminal search needs it
        terminal: Terminal | None = None
        negative = None
        if not run.passed(ids.TUBE_TIGHTENED_INPUTS):
            notes = ["needs the tightened sets (tube.tightened_inputs is not PASS)"]
        elif error is not None:
            notes = [f"needs the tightened state bounds ({error[:200]})"]
        else:
            terminal, negative, notes = find_terminal(tm, _modal(run), say=run.say)
        run.memo("tube.terminal", lambda: terminal if terminal is not None and terminal.ok else None)
        return {c.id: c for c in certify_terminal(tm, terminal, negative, notes, started)}

    return run.memo("tube.terminal_lines", make)


def _proved_terminal(run: Run, tm: TubeModel) -> Terminal | None:
    _terminal_lines(run, tm)
    got: Terminal | None = run.memo("tube.terminal", lambda: None)
    return got


Tubed = Callable[[Run, Entry, TubeModel], Certificate]


def with_model(produce: Tubed, reason: str = _NO_GAIN) -> Producer:
    """A producer that needs the tube model: INCONCLUSIVE without a certified gain."""

    def run_it(run: Run, e: Entry) -> Certificate:
        tm = _model(run)
        return _undecided(e.id, reason) if tm is None else produce(run, e, tm)

    return run_it


def _tightened(run: Run, e: Entry, tm: TubeModel) -> Certificate:
    return certify_tightened(tm, say=run.say)


def _terminal(run: Run, e: Entry, tm: TubeModel) -> Certificate:
    return _terminal_lines(run, tm)[e.id]


def _tightened_states(run: Run, e: Entry, tm: TubeModel) -> Certificate:
    from certify.tube.states import certify_tightened_states

    return certify_tightened_states(tm, _state_error(run, tm))


def _terminal_states(run: Run, e: Entry, tm: TubeModel) -> Certificate:
    from certify.tube.states import certify_terminal_states

    return certify_terminal_states(tm, _proved_terminal(run, tm), run.passed(ids.TUBE_TIGHTENED_STATES))


def _initial(run: Run, e: Entry, tm: TubeModel) -> Certificate:
    ready = all(run.passed(i) for i in e.depends_on)  # the tightened sets and (i), and (iii) with state bounds
    return certify_initial(tm, _proved_terminal(run, tm), ready, say=run.say)


def _recursive(run: Run, e: Entry, tm: TubeModel) -> Certificate:
    states = tuple(i for i in e.depends_on if i in (ids.TUBE_TIGHTENED_STATES, ids.TUBE_TERMINAL_STATES))
    return certify_recursive(run.certificates, states)


def _disagreement(run: Run, e: Entry, tm: TubeModel) -> Certificate:
    cert, beta = certify_disagreement(tm, run.certificates, _modal(run), say=run.say)
    run.memo("tube.beta", lambda: beta)
    return cert


def _as_published(run: Run, e: Entry, tm: TubeModel) -> Certificate:
    from certify.tube.audit import certify_terminal_as_published

    return certify_terminal_as_published(tm)


def _switching(run: Run, e: Entry) -> Certificate:
    from certify.tube.switching import certify_switching_tube

    return certify_switching_tube(run.scenario, list(run.certificates.values()))


PRODUCERS: dict[str, Producer] = {
    ids.TUBE_TIGHTENED_INPUTS: with_model(_tightened),
    ids.TUBE_TERMINAL_CONSTRAINTS: with_model(_terminal),
    ids.TUBE_TERMINAL_INVARIANCE: with_model(_terminal),
    ids.TUBE_TERMINAL_NONEMPTY: with_model(_terminal),
    ids.TUBE_TIGHTENED_STATES: with_model(_tightened_states),
    ids.TUBE_TERMINAL_STATES: with_model(_terminal_states),
    ids.TUBE_INITIAL_FEASIBILITY: with_model(_initial),
    ids.TUBE_RECURSIVE_FEASIBILITY: with_model(_recursive),
    ids.TUBE_DISAGREEMENT_BOUND: with_model(_disagreement),
    ids.TUBE_CONSENSUS_MODE: lambda run, e: certify_consensus_mode(run.scenario),
    ids.TUBE_TERMINAL_AS_PUBLISHED: with_model(_as_published, "needs a certified gain (gain.riccati is not PASS)"),
    ids.TUBE_SWITCHING: _switching,
}
"""The tube scheme's producers, by id: its own lines and those of the extensions that keep
their producers here (the relative state bound, Theorem T′ under switching; an extension
with a producer table of its own, as the absolute bound, registers it in
:mod:`certify.extensions`)."""


def artefacts(run: Run) -> TubeResult:
    """What the tube's producers built, for the simulations and the report."""
    beta: Fraction | None = run.memo("tube.beta", lambda: None)
    tm = _model(run)
    return TubeResult(
        tm, _proved_terminal(run, tm) if tm is not None else None, beta, _modal(run) if tm is not None else None
    )
