"""Exact model and checker rules of the corrected scheme with disturbed agents (Theorem R_w,
docs/theory.md §6.8).

Every agent keeps its state in a rigid tube around a nominal trajectory: an ancillary gain
K_e, Φ_e = A + BK_e, and the set

    Z = F(α, s) = (1 − α)⁻¹ ⊕_{i<s} Φ_eⁱ W,    proved robustly invariant by Φ_eˢW ⊆ αW, α < 1

(docs/theory.md §6.8, Lemma F).  Z is n-dimensional and the same for every agent, and it
is never enumerated: its support function is the finite sum
h_Z(d) = (1 − α)⁻¹ Σ_{i<s} h_W((Φ_eⁱ)ᵀd), exact for an exact W.  From it come the tightened
input bounds ḡ_r ≤ g_r − h_Z(K_eᵀG_rᵀ) (U ⊖ K_eZ ⊇ {Gv ≤ ḡ}), the widest axis of
Z ⊕ (−Z) (the ultimate disagreement ζ), and the Farkas term of a refuted initial
problem.  Theorem R_w's premises (b_w) and the initial plans are Theorem R's with ḡ in
place of g, so the corrected variant's rules serve them on the *nominal* scenario
(:func:`nominal`), the one whose input bounds are ḡ.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from fractions import Fraction
from functools import partial
from typing import Any, TypeVar

from certify.trusted.core import ids
from certify.trusted.core.exact import Matrix, charpoly, format_rational, is_schur, matmul, matvec, transpose
from certify.trusted.core.forms import form_named
from certify.trusted.core.polytope import is_box, support_by_vertices, vertices
from certify.trusted.core.rules import (
    Context,
    Refused,
    Rule,
    Verified,
    integer,
    matrix,
    rational,
    rational_list,
    require,
    shared_denominator,
    witness_chars_limit,
)
from certify.trusted.core.scenario import Scenario
from certify.trusted.dmpc.absolute import fail_absolute, pass_absolute
from certify.trusted.dmpc.corrected import cached_reference, farkas_gap, verified_j_max
from certify.trusted.dmpc.rules import (
    CORRECTED_RULES,
    CORRECTED_STATE_RULES,
    CORRECTED_SWITCHING_RULES,
    pass_initial_corrected,
    theorem_rule,
)

__all__ = [
    "MAX_TUBE_STEPS",
    "LocalTube",
    "disturbed",
    "w_support",
    "closed_loop",
    "alpha_needed",
    "tightened_bounds",
    "tube_width",
    "tube_reach",
    "tube_point",
    "tube_farkas_gap",
    "in_w",
    "VerifiedTube",
    "reach_lower_bound",
    "nominal",
    "DISTURBANCE_RULES",
]

MAX_TUBE_STEPS = 200
"""Largest number s of Minkowski terms in Z = F(α, s) a witness may ask for (the exact
powers Φ_eⁱ, i < s, are formed)."""

_LINE = ids.DMPC_LOCAL_TUBE


def disturbed(s: Scenario) -> bool:
    """The scenario bounds a disturbance for a scheme whose disturbance is optional (the
    corrected variant: Theorem R_w applies)."""
    return s.w_H is not None and form_named(s.protocol, s.variant).disturbance_optional


def w_support(s: Scenario, d: Sequence[Fraction]) -> Fraction:
    """h_W(d) for one agent's disturbance set, exact: a weighted 1-norm for a symmetric box,
    else the largest dᵀv over the vertices of W."""
    assert s.w_H is not None and s.w_h is not None
    box = is_box(s.w_H, s.w_h)
    if box is not None:
        return sum((abs(x) * b for x, b in zip(d, box, strict=True)), Fraction(0))
    return support_by_vertices(_w_vertices(s), d)


_VERTICES: dict[int, tuple[Scenario, list[tuple[Fraction, ...]]]] = {}


def _w_vertices(s: Scenario) -> list[tuple[Fraction, ...]]:
    hit = _VERTICES.get(id(s))
    if hit is not None and hit[0] is s:
        return hit[1]
    assert s.w_H is not None and s.w_h is not None
    V = vertices(s.w_H, s.w_h)
    _VERTICES.clear()
    _VERTICES[id(s)] = (s, V)
    return V


def closed_loop(s: Scenario, K: Matrix) -> Matrix:
    """Φ_e = A + BK_e."""
    BK = matmul(s.B, K)
    return tuple(tuple(a + b for a, b in zip(ra, rb, strict=True)) for ra, rb in zip(s.A, BK, strict=True))


@dataclass(frozen=True, slots=True)
class LocalTube:
    """Z = F(α, s) for the ancillary gain ``K`` (m × n): the exact powers Φ_eⁱ, i < s, and
    the support function of Z."""

    K: Matrix
    steps: int
    alpha: Fraction
    powers: tuple[Matrix, ...]

    @classmethod
    def of(cls, s: Scenario, K: Matrix, steps: int, alpha: Fraction) -> LocalTube:
        """The powers Φ_eⁱ, i ≤ steps (the last, Φ_eˢ, is kept for the proof of α)."""
        Phi = closed_loop(s, K)
        eye = tuple(tuple(Fraction(int(a == b)) for b in range(s.n)) for a in range(s.n))
        powers = [eye]
        for _ in range(steps):
            powers.append(matmul(Phi, powers[-1]))
        return cls(K, steps, alpha, tuple(powers))

    def partial_sums(self, s: Scenario, d: Sequence[Fraction]) -> list[Fraction]:
        """Σ_{i<k} h_W((Φ_eⁱ)ᵀd) for k = 1..s: the support of ⊕_{i<k} Φ_eⁱW along d, exact."""
        out, total = [], Fraction(0)
        for P in self.powers[: self.steps]:
            total += w_support(s, matvec(transpose(P), tuple(d)))
            out.append(total)
        return out

    def support(self, s: Scenario, d: Sequence[Fraction]) -> Fraction:
        """h_Z(d) = (1 − α)⁻¹ Σ_{i<s} h_W((Φ_eⁱ)ᵀd), exact."""
        return self.partial_sums(s, d)[-1] / (1 - self.alpha)

    def gain_support(self, s: Scenario, row: Sequence[Fraction]) -> Fraction:
        """h_Z(K_eᵀ G_rᵀ): how much of input row ``row`` the tube's feedback may use."""
        return self.support(s, matvec(transpose(self.K), tuple(row)))


def alpha_needed(s: Scenario, tube: LocalTube) -> Fraction:
    """The smallest α with Φ_eˢW ⊆ αW: max_j h_W((Φ_eˢ)ᵀf_j)/g_j over the rows of W
    (every g_j > 0, as the reader requires)."""
    assert s.w_H is not None and s.w_h is not None
    Ps = transpose(tube.powers[tube.steps])
    return max(w_support(s, matvec(Ps, tuple(f))) / g for f, g in zip(s.w_H, s.w_h, strict=True))


def tightened_bounds(s: Scenario, tube: LocalTube) -> list[Fraction]:
    """g_r − h_Z(K_eᵀG_rᵀ) for every input row, exact: U ⊖ K_eZ = {Gv ≤ these}."""
    return [g - tube.gain_support(s, row) for row, g in zip(s.u_H, s.u_h, strict=True)]


def tube_width(s: Scenario, tube: LocalTube) -> Fraction:
    """ζ = max_c [h_Z(e_c) + h_Z(−e_c)]: the largest ∞-norm of Z ⊕ (−Z)."""
    n = s.n

    def e(c: int, sign: int) -> tuple[Fraction, ...]:
        return tuple(Fraction(sign * int(k == c)) for k in range(n))

    return max(tube.support(s, e(c, 1)) + tube.support(s, e(c, -1)) for c in range(n))


def tube_reach(s: Scenario, tube: LocalTube) -> list[Fraction]:
    """ẑ_c = max(h_Z(e_c), h_Z(−e_c)): how far Z reaches along each state axis."""
    n = s.n
    out = []
    for c in range(n):
        e = tuple(Fraction(int(k == c)) for k in range(n))
        out.append(max(tube.support(s, e), tube.support(s, tuple(-v for v in e))))
    return out


def reach_lower_bound(s: Scenario, tube: LocalTube, row: Sequence[Fraction], count: int) -> Fraction:
    """Σ_{i<count} h_W((Φ_eⁱ)ᵀK_eᵀG_rᵀ): every robustly invariant set of Φ_e contains
    ⊕_{i<count} Φ_eⁱW, so its tightening of row r is at least this much."""
    return tube.partial_sums(s, matvec(transpose(tube.K), tuple(row)))[count - 1]


def in_w(s: Scenario, w: Sequence[Fraction]) -> bool:
    """w ∈ W, exactly."""
    assert s.w_H is not None and s.w_h is not None
    return all(
        sum((a * b for a, b in zip(row, w, strict=True)), Fraction(0)) <= h for row, h in zip(s.w_H, s.w_h, strict=True)
    )


def tube_point(tube: LocalTube, omega: Sequence[Sequence[Fraction]]) -> tuple[Fraction, ...]:
    """e = (1 − α)⁻¹ Σ_(t<s) Φ_eᵗω_t: a point of Z when every ω_t ∈ W (Lemma F)."""
    n = len(tube.powers[0])
    e = [Fraction(0)] * n
    for P, w in zip(tube.powers[: tube.steps], omega, strict=True):
        for a, v in enumerate(matvec(P, tuple(w))):
            e[a] += v
    return tuple(v / (1 - tube.alpha) for v in e)


def tube_farkas_gap(s: Scenario, tube: LocalTube, nom: Scenario, ref: Any, i: int, y: Sequence[Fraction]) -> Fraction | None:
    """The Farkas gap of agent i's initial problem over every nominal start in
    x_i(0) ⊕ (−Z): the undisturbed gap for the nominal scenario ``nom`` less
    h_Z(−(Aᵀ)ᴺy), how far the start may move along y (None without a box U)."""
    gap = farkas_gap(nom, ref, i, tuple(y))
    if gap is None:
        return None
    z = tuple(-v for v in y)
    At = transpose(s.A)
    for _ in range(s.horizon):
        z = matvec(At, z)
    return gap - tube.support(s, z)


def nominal(s: Scenario, g_bar: Sequence[Fraction], reach: Sequence[Fraction] | None = None) -> Scenario:
    """The scenario whose input bounds are ḡ and, with a relative state bound, whose local
    tube radius is ρ − ẑ (``reach`` = ẑ): Theorem R_w's premises (b_w) and its initial
    plans are Theorem R's (Rₛ's) for it (docs/theory.md §6.8)."""
    if s.rho is not None and reach is not None:
        return replace(s, u_h=tuple(g_bar), rho=tuple(r - z for r, z in zip(s.rho, reach, strict=True)))
    return replace(s, u_h=tuple(g_bar))


# ---------------------------------------------------------------- the checker's rules

T = TypeVar("T")


def _given(f: T | None) -> T:
    assert f is not None
    return f


def _tube(s: Scenario, w: dict[str, Any]) -> LocalTube:
    assert s.w_h is not None
    require(all(g > 0 for g in s.w_h), "W has no interior (a row with h = 0): the tube's test needs one")
    K = matrix(w.get("K_e"), "witness K_e", rows=s.m, cols=s.n)
    if s.K_local is not None:
        require(s.K_local == K, "K_e differs from the scenario's dmpc.K_local")
    steps = integer(w, "s", minimum=1, maximum=MAX_TUBE_STEPS)
    alpha = rational(w, "alpha")
    require(0 <= alpha < 1, "α must lie in [0, 1)")
    return LocalTube.of(s, K, steps, alpha)


def _pass_local_tube(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    w = c["witness"]
    tube = _tube(s, w)
    require(alpha_needed(s, tube) <= tube.alpha, "Φ_eˢW ⊆ αW fails for a row of W: Z is not proved invariant")
    g_bar = rational_list(w.get("g_bar"), "g_bar", length=len(s.u_h))
    exact = tightened_bounds(s, tube)
    for r, (gb, ge) in enumerate(zip(g_bar, exact, strict=True)):
        require(gb <= ge, f"ḡ_{r + 1} exceeds g_{r + 1} − h_Z(K_eᵀG_{r + 1}ᵀ)")
        require(gb > 0, f"ḡ_{r + 1} is not positive: 0 is not inside the tightened input set")
    zeta = rational(w, "zeta")
    require(zeta >= tube_width(s, tube), "ζ is below the widest axis of Z ⊕ (−Z)")
    reach = rational_list(w.get("z_hat"), "z_hat", length=s.n)
    require(all(a >= b for a, b in zip(reach, tube_reach(s, tube), strict=True)), "ẑ is below the reach of Z along an axis")
    ctx.cache["local_tube"] = VerifiedTube(tube, g_bar, zeta, reach)
    margin = min(gb / g for gb, g in zip(g_bar, s.u_h, strict=True))
    return Verified(
        f"Φ_eˢW ⊆ αW (s = {tube.steps}, α = {float(tube.alpha):.3g}) and ḡ > 0 with ḡ ≤ g − h_Z(K_eᵀGᵀ), exactly",
        margin,
    )


def _fail_local_tube(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    w = c["witness"]
    require(w.get("refutation") == "input_row", "unknown refutation")
    K = matrix(w.get("K_e"), "witness K_e", rows=s.m, cols=s.n)
    if s.K_local is not None:
        require(s.K_local == K, "K_e differs from the scenario's dmpc.K_local")
    count = integer(w, "terms", minimum=1, maximum=MAX_TUBE_STEPS)
    r = integer(w, "row", minimum=1, maximum=len(s.u_H)) - 1
    # Φ_e Schur: every closed invariant set then contains F∞ ⊇ ⊕_(i<count) Φ_eⁱW (Lemma F)
    require(is_schur(charpoly(closed_loop(s, K))), "Φ_e = A + BK_e is not proved Schur, so Lemma F's bound is not used")
    tube = LocalTube.of(s, K, count, Fraction(0))
    used = reach_lower_bound(s, tube, s.u_H[r], count)
    require(used >= s.u_h[r], f"Σ_(i<{count}) h_W((Φ_eⁱ)ᵀK_eᵀG_rᵀ) is below g_r: row {r + 1} keeps room")
    return Verified(
        f"every invariant set of Φ_e contains ⊕_(i<{count}) Φ_eⁱW, whose feedback uses all of input row {r + 1}",
        s.u_h[r] - used,
    )


@dataclass(frozen=True, slots=True)
class VerifiedTube:
    """What a re-verified dmpc.local_tube proves: Z, ḡ, ζ and ẑ."""

    tube: LocalTube
    g_bar: list[Fraction]
    zeta: Fraction
    reach: list[Fraction]

    def nominal(self, s: Scenario) -> Scenario:
        return nominal(s, self.g_bar, self.reach)


def _verified_tube(ctx: Context) -> VerifiedTube:
    got = ctx.cache.get("local_tube")
    if got is None:
        raise Refused("dmpc.local_tube is not re-verified PASS: the tightened input bounds ḡ are not proved")
    tube: VerifiedTube = got
    return tube


Verifier = Callable[[Scenario, dict[str, Any], Context], Verified]


def _on_nominal(rule: Verifier | None) -> Verifier | None:
    """A corrected-variant rule applied to the nominal scenario (input bounds ḡ)."""
    if rule is None:
        return None
    inner = rule

    def wrapped(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
        return inner(_verified_tube(ctx).nominal(s), c, ctx)

    return wrapped


def _decide_admissible(s: Scenario, ctx: Context) -> str | None:
    decide = CORRECTED_RULES[ids.DMPC_TERMINAL_ADMISSIBLE].decide
    assert decide is not None
    got: VerifiedTube | None = ctx.cache.get("local_tube")
    return "INCONCLUSIVE" if got is None else decide(got.nominal(s), ctx)


def _fail_initial(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    """A refutation of Pʷ_i(0) itself: the nominal start ranges over x_i(0) ⊕ (−Z), so the
    gap of the undisturbed Farkas vector must exceed h_Z(−(Aᵀ)ᴺy) as well."""
    vt = _verified_tube(ctx)
    w = c["witness"]
    require(w.get("refutation") == "farkas", "unknown refutation")
    i = integer(w, "agent", minimum=1, maximum=s.agents) - 1
    y = tuple(rational_list(w.get("y"), "y", length=s.n))
    gap = tube_farkas_gap(s, vt.tube, vt.nominal(s), cached_reference(s, ctx), i, y)
    require(gap is not None, "a Farkas refutation needs a box input set")
    assert gap is not None
    require(gap > 0, "the Farkas gap does not exceed the nominal start's freedom h_Z(−(Aᵀ)ᴺy)")
    return Verified(f"agent {i + 1}: no nominal start in x_i(0) ⊕ (−Z) reaches r_i(N) (gap {float(gap):.4g})", -gap)


_THEOREM_RW = (ids.DMPC_MODE_DECREASE, ids.DMPC_TERMINAL_ADMISSIBLE, ids.DMPC_REFERENCE, ids.DMPC_LOCAL_TUBE)


def _pass_convergence(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    ctx.passed(ids.DMPC_RECURSIVE_FEASIBILITY)
    ctx.passed(ids.DMPC_INITIAL_FEASIBILITY)
    zeta = _verified_tube(ctx).zeta
    w = c["witness"]
    J = rational_list(w.get("J"), "J", length=s.agents)
    require(ctx.cache.get("J") == J, "J differs from the exact costs of the initial plans")
    require(rational(w, "zeta") == zeta, "ζ differs from dmpc.local_tube's")
    return Verified(
        f"x_i(k) − r_i(k) ∈ Z ⊕ B(√J_i) with J_i ≤ {float(verified_j_max(ctx)):.4g}; limsup disagreement ≤ ζ = "
        f"{format_rational(zeta)}"
    )


def _pass_switching(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    """Theorem R′_w: Theorem R′'s conditions for the nominal scenario, (b′) with ḡ."""
    ctx.passed(ids.DMPC_LOCAL_TUBE)
    return _SWITCHING(_verified_tube(ctx).nominal(s), c, ctx)


def _pass_state_bounds(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    """Theorem R_w,s: Theorem Rₛ's condition with the radius ρ (the measured state keeps
    |x_i − r_i| ≤ ẑ + (ρ − ẑ)), and ρ ≥ ẑ so that the nominal tube ρ − ẑ exists."""
    assert s.rho is not None
    reach = _verified_tube(ctx).reach
    bad = next((k for k, (r, z) in enumerate(zip(s.rho, reach, strict=True)) if r < z), None)
    require(bad is None, f"ρ_{(bad or 0) + 1} is below Z's reach ẑ: there is no nominal tube ρ − ẑ")
    return _STATES(s, c, ctx)


def _decide_state_bounds(s: Scenario, ctx: Context) -> str | None:
    got = _DECIDE_STATES(s, ctx)
    vt: VerifiedTube | None = ctx.cache.get("local_tube")
    if got != "PASS":
        return got
    assert s.rho is not None
    ok = vt is not None and all(r >= z for r, z in zip(s.rho, vt.reach, strict=True))
    return "PASS" if ok else "INCONCLUSIVE"


_STATES = _given(CORRECTED_STATE_RULES[ids.DMPC_STATE_BOUNDS].on_pass)
_DECIDE_STATES = _given(CORRECTED_STATE_RULES[ids.DMPC_STATE_BOUNDS].decide)


_SWITCHING = _given(CORRECTED_SWITCHING_RULES[ids.DMPC_SWITCHING].on_pass)


def _starts(s: Scenario, vt: VerifiedTube, w: dict[str, Any]) -> dict[int, tuple[Fraction, ...]]:
    """The nominal starts z_i(0) = x_i(0) − e_i of the agents the witness moves (``starts``:
    [agent, ω] with every ω_t ∈ W, so e_i ∈ Z), exactly."""
    raw = w.get("starts", [])
    require(isinstance(raw, list) and len(raw) <= s.agents, "starts is not a list of [agent, ω]")
    out: dict[int, tuple[Fraction, ...]] = {}
    limit = witness_chars_limit(s)
    for k, entry in enumerate(raw):
        require(isinstance(entry, list) and len(entry) == 2, f"starts[{k}] is not [agent, ω]")
        i = integer({"agent": entry[0]}, "agent", minimum=1, maximum=s.agents) - 1
        require(i not in out, f"agent {i + 1} has two starts")
        rows = entry[1]
        require(isinstance(rows, list) and len(rows) == vt.tube.steps, f"agent {i + 1}: ω needs {vt.tube.steps} rows")
        omega = [tuple(rational_list(r, "ω", length=s.n)) for r in rows]
        shared_denominator((v for r in omega for v in r), f"agent {i + 1}: ω", limit)
        require(all(in_w(s, r) for r in omega), f"agent {i + 1}: a row of ω is outside W")
        e = tube_point(vt.tube, omega)
        out[i] = tuple(x - v for x, v in zip(s.x0[i], e, strict=True))
    return out


def _pass_initial(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    """The plans of Pʷ_i(0) on the nominal scenario, from x_i(0) or from a start the
    witness moves into x_i(0) ⊕ (−Z)."""
    vt = _verified_tube(ctx)
    starts = _starts(s, vt, c["witness"])
    return pass_initial_corrected(vt.nominal(s), c, ctx, starts.get if starts else None)


_ADMISSIBLE = CORRECTED_RULES[ids.DMPC_TERMINAL_ADMISSIBLE]

DISTURBANCE_RULES: dict[str, Rule] = {
    _LINE: Rule(_pass_local_tube, _fail_local_tube),
    ids.DMPC_TERMINAL_ADMISSIBLE: Rule(
        _on_nominal(_ADMISSIBLE.on_pass), _on_nominal(_ADMISSIBLE.on_fail), _decide_admissible
    ),
    ids.DMPC_INITIAL_FEASIBILITY: Rule(_pass_initial, _fail_initial),
    ids.DMPC_RECURSIVE_FEASIBILITY: theorem_rule("R_w", _THEOREM_RW),
    ids.DMPC_CONVERGENCE: Rule(_pass_convergence, None, CORRECTED_RULES[ids.DMPC_CONVERGENCE].decide),
    ids.DMPC_SWITCHING: Rule(_pass_switching),
    ids.DMPC_ABSOLUTE_STATES: Rule(
        lambda s, c, ctx: pass_absolute(s, c, ctx, partial(_verified_tube(ctx).tube.support, s)),
        lambda s, c, ctx: fail_absolute(s, c, ctx, partial(_verified_tube(ctx).tube.support, s)),
    ),
    ids.DMPC_STATE_BOUNDS: Rule(
        _pass_state_bounds,
        CORRECTED_STATE_RULES[ids.DMPC_STATE_BOUNDS].on_fail,
        _decide_state_bounds,
    ),
}
"""The disturbance extension's rules: its own line, and the corrected variant's lines that
Theorem R_w restates (they take the scheme's place when the extension applies)."""
