"""``certify check``: re-verify a bundle with exact rational arithmetic only.

No floating point and no solver: the scenario is re-validated from its canonical exact
form, its sha256 and the certificates' digest are recomputed, the verdict is recomputed
from the statuses, and every PASS (and every FAIL that carries an exact refutation) is
re-proved from its witness by :mod:`certify.trusted.proofs`.  Any edit to the scenario, a
witness, a status or a hash is reported by name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from certify.bundle import certificates_sha256, validate_bundle
from certify.certificate import verdict_of
from certify.input.scenario import Scenario, scenario_from_dict, scenario_sha256
from certify.trusted.errors import BundleError, MascertError
from certify.trusted.exact import Matrix, charpoly, from_rows, is_schur, parse_rational
from certify.trusted.proofs import (
    disagreement_cost,
    disagreement_matrix,
    is_controllable,
    is_negative_definite,
    is_positive_definite,
    lambda2_exceeds,
    lambda_max_at_most,
    laplacian_is_undirected,
    riccati_lhs,
    semistability,
    separates,
)

__all__ = ["Finding", "check_bundle"]


@dataclass(frozen=True, slots=True)
class Finding:
    """One line of the check: what was checked and whether it held."""

    subject: str
    ok: bool
    detail: str

    def __str__(self) -> str:
        return f"{'ok    ' if self.ok else 'FAILED'} {self.subject}: {self.detail}"


class _Bad(Exception):  # noqa: N818 - a private signal, not an error users see
    pass


def _q(w: dict[str, Any], key: str) -> Fraction:
    try:
        return parse_rational(str(w[key]))
    except (KeyError, ValueError) as exc:
        raise _Bad(f"witness field {key!r} is missing or not a rational ({exc})") from None


def _mat(w: dict[str, Any], key: str) -> Matrix:
    try:
        return from_rows([parse_rational(str(v)) for v in row] for row in w[key])
    except (KeyError, ValueError, TypeError) as exc:
        raise _Bad(f"witness field {key!r} is missing or not a rational matrix ({exc})") from None


def _require(cond: bool, msg: str) -> None:
    if not cond:
        raise _Bad(msg)


def _find(certs: list[dict[str, Any]], ident: str) -> dict[str, Any] | None:
    return next((c for c in certs if c.get("id") == ident), None)


# ---------------------------------------------------------------- verifiers of PASS


def _v_undirected(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    _require(laplacian_is_undirected(s.laplacian), "L is not a symmetric Laplacian")
    return "L symmetric, zero row sums, non-positive off-diagonal"


def _v_connected(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    sigma = _q(w, "sigma")
    _require(lambda2_exceeds(s.laplacian, sigma), f"inertia of L − σI does not prove λ2 > σ = {sigma}")
    return f"λ2 > {sigma} > 0 by inertia"


def _v_spectrum(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    lo, hi = _q(w, "lambda_lo"), _q(w, "lambda_hi")
    _require(lambda2_exceeds(s.laplacian, lo), f"λ_lo = {lo} is not proved below λ2")
    _require(lambda_max_at_most(s.laplacian, hi), f"λ_hi = {hi} is not proved ≥ λM")
    return f"{lo} < λ2, λM ≤ {hi} by inertia"


def _v_controllable(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    _require(is_controllable(s.A, s.B), "rank [B, AB, …] < n")
    return "rank [B, AB, …, A^{n−1}B] = n"


def _v_semistable(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    ok, why = semistability(s.A)
    _require(ok, why)
    return why


def _v_consensusable(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    import flint  # rigorous ball arithmetic, no floats

    from certify.analysis.agents import unstable_product

    spec = _find(certs, "graph.spectrum")
    _require(spec is not None and spec.get("status") == "PASS", "graph.spectrum is not PASS")
    assert spec is not None
    lo, hi = _q(spec["witness"], "lambda_lo"), _q(spec["witness"], "lambda_hi")
    if w.get("bound") == "inf":
        _require(lo == hi, "bound 'inf' needs λ_lo = λ_hi")
        return "λ_lo = λ_hi: any Π|λ_u| satisfies the condition"
    bound = _q(w, "bound")
    _require(bound == (hi + lo) / (hi - lo), "the bound is not (λ_hi + λ_lo)/(λ_hi − λ_lo)")
    prod = unstable_product(s.A)
    _require(
        bool(prod < flint.arb(flint.fmpq(bound.numerator, bound.denominator))),
        "Π|λ_u(A)| is not below the bound",
    )
    return "Π|λ_u(A)| < (λ_hi + λ_lo)/(λ_hi − λ_lo) (rigorous Arb balls)"


def _gain_data(s: Scenario, w: dict[str, Any]) -> tuple[Matrix, Matrix]:
    K, P = _mat(w, "K"), _mat(w, "P")
    if s.K is not None:
        _require(K == s.K, "witness K differs from the scenario's K")
    if s.P is not None and w.get("P_source") == "given":
        _require(P == s.P, "witness P is marked 'given' but differs from the scenario's P")
    return K, P


def _v_riccati(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    K, P = _gain_data(s, w)
    _require(len(K) == s.m and len(K[0]) == s.n, "witness K has the wrong shape")
    _require(len(P) == s.n and len(P[0]) == s.n, "witness P has the wrong shape")
    lo, hi = _q(w, "lambda_lo"), _q(w, "lambda_hi")
    _require(lambda2_exceeds(s.laplacian, lo), f"λ_lo = {lo} is not proved below λ2")
    _require(lambda_max_at_most(s.laplacian, hi), f"λ_hi = {hi} is not proved ≥ λM")
    Q = s.Q if s.Q is not None else from_rows([[0] * s.n] * s.n)
    R = s.R if s.R is not None else from_rows([[0] * s.m] * s.m)
    _require(is_positive_definite(P), "P is not positive definite")
    _require(is_negative_definite(riccati_lhs(s.A, s.B, K, P, Q, R, lo)), "M(λ_lo) is not negative definite")
    _require(is_negative_definite(riccati_lhs(s.A, s.B, K, P, Q, R, hi)), "M(λ_hi) is not negative definite")
    return "P ≻ 0, M(λ_lo) ≺ 0, M(λ_hi) ≺ 0 by exact LDLᵀ"


def _v_cost(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    gain = _find(certs, "gain.riccati")
    _require(gain is not None and gain.get("status") == "PASS", "gain.riccati is not PASS")
    assert gain is not None
    P = _mat(gain["witness"], "P")
    rho = _q(w, "rho")
    _require(rho == disagreement_cost(s.x0, P), "ρ ≠ x0ᵀ((I − 11ᵀ/M)⊗P)x0")
    return f"ρ = {rho} recomputed exactly"


# ---------------------------------------------------------------- tube (SPEC §5)


def _tube_model(s: Scenario, certs: list[dict[str, Any]]) -> Any:
    from certify.trusted.tube_model import TubeModel

    gain = _find(certs, "gain.riccati")
    _require(gain is not None and gain.get("status") == "PASS", "gain.riccati is not PASS")
    assert gain is not None
    return TubeModel(s, _mat(gain["witness"], "K"))


def _terminal(certs: list[dict[str, Any]], w: dict[str, Any]) -> tuple[Matrix, list[Fraction]]:
    F, f = _mat(w, "F"), [parse_rational(str(v)) for v in w.get("f", [])]
    ref = _find(certs, "tube.terminal_constraints")
    _require(
        ref is not None and ref.get("witness", {}).get("F") == w.get("F") and ref["witness"].get("f") == w.get("f"),
        "the terminal set differs from the one of tube.terminal_constraints",
    )
    _require(len(F) == len(f), "F and f have different lengths")
    return F, f


def _dual(d: Any) -> Any:
    from sets import DualWitness

    try:
        return DualWitness({int(k): parse_rational(str(v)) for k, v in d["y"].items()}, parse_rational(str(d["bound"])))
    except (KeyError, TypeError, ValueError, AttributeError):
        raise _Bad("a dual witness is malformed") from None


def _v_tightened(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    tm = _tube_model(s, certs)
    bounds = [tm.tightened_bounds(t) for t in range(s.horizon + 1)]
    stored = w.get("bounds")
    _require(
        stored == [[_fmt(v) for v in row] for row in bounds],
        "the stored tightened bounds differ from the exact support sums",
    )
    _require(all(v > 0 for row in bounds for v in row), "some U_t does not contain 0 in its interior")
    return f"U_0..U_{s.horizon} recomputed exactly, all bounds > 0"


def _v_terminal_constraints(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    from certify.trusted.tube_model import mat_to_rows
    from sets import verify_dual

    tm = _tube_model(s, certs)
    F, f = _terminal(certs, w)
    rows = mat_to_rows(tm.G * tm.C_D)
    UN = tm.tightened_bounds(s.horizon)
    duals = w.get("duals", [])
    _require(len(duals) == len(rows), "one dual witness per input row is needed")
    for r, (row, beta, d) in enumerate(zip(rows, UN, duals, strict=True)):
        _require(verify_dual(F, f, row, _dual(d), beta), f"the dual witness of input row {r} does not verify")
    return f"{len(rows)} exact LP-duality witnesses verified"


def _v_terminal_invariance(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    from certify.trusted.tube_model import _mat as fmat
    from certify.trusted.tube_model import mat_to_rows
    from sets import verify_dual

    tm = _tube_model(s, certs)
    F, f = _terminal(certs, w)
    FPhi = mat_to_rows(fmat(F) * tm.Phi_D)
    FPN = mat_to_rows(fmat(F) * tm.phi_d_power(s.horizon) * tm.T)
    duals = w.get("duals", [])
    _require(len(duals) == len(F), "one dual witness per facet is needed")
    for i, d in enumerate(duals):
        beta = f[i] - tm.support_w(FPN[i])
        _require(verify_dual(F, f, FPhi[i], _dual(d), beta), f"the dual witness of facet {i} does not verify")
    return f"{len(F)} facets: max F_iΦ_D z ≤ f_i − h_W((F_iΦ_D^N T)ᵀ) by exact witnesses"


def _v_terminal_nonempty(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    F, f = _terminal(certs, w)
    margin = _tube_model(s, certs).interior_radius(F, f)
    _require(margin > 0 and _q(w, "margin") == margin, "the interior margin is not min_i f_i/‖F_i T‖₁ > 0")
    return f"0 ∈ int X_f with ∞-radius {float(margin):.6g}"


def _initial_system(s: Scenario, certs: list[dict[str, Any]]) -> tuple[Any, list[list[Fraction]], list[Fraction]]:
    from certify.tube.certificates import initial_lp

    tm = _tube_model(s, certs)
    ref = _find(certs, "tube.terminal_constraints")
    _require(ref is not None and ref.get("status") == "PASS", "tube.terminal_constraints is not PASS")
    assert ref is not None
    F, f = _mat(ref["witness"], "F"), [parse_rational(str(v)) for v in ref["witness"]["f"]]
    A, b = initial_lp(tm, [list(r) for r in F], f)
    return tm, A, b


def _v_initial(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    _, A, b = _initial_system(s, certs)
    try:
        c = [parse_rational(str(v)) for v in w["c"]]
    except (KeyError, ValueError):
        raise _Bad("witness 'c' is missing or malformed") from None
    _require(len(c) == len(A[0]), "the c-sequence has the wrong length")
    for r, (row, bb) in enumerate(zip(A, b, strict=True)):
        _require(
            sum((a * v for a, v in zip(row, c, strict=True)), Fraction(0)) <= bb, f"constraint {r} of Problem 2 fails at x0"
        )
    return f"a rational c-sequence satisfies all {len(A)} constraints exactly"


def _f_initial(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    from sets import verify_dual

    _, A, b = _initial_system(s, certs)
    far = _dual(w.get("farkas", {}))
    _require(verify_dual(A, b, [Fraction(0)] * len(A[0]), far) and far.bound < 0, "the Farkas certificate does not verify")
    return "y ≥ 0, Aᵀy = 0, bᵀy < 0: Problem 2 is infeasible at x0"


def _v_recursive(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    for ident in ("tube.tightened_inputs", "tube.terminal_constraints", "tube.terminal_invariance"):
        c = _find(certs, ident)
        _require(c is not None and c.get("status") == "PASS", f"{ident} is not PASS")
    return "conditions (i), (ii) and the tightening are PASS (each re-verified on its own line)"


def _v_disagreement(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    from certify.trusted.tube_model import _abs_row_sum

    for ident in ("tube.recursive_feasibility", "tube.initial_feasibility"):
        c = _find(certs, ident)
        _require(c is not None and c.get("status") == "PASS", f"{ident} is not PASS")
    tm = _tube_model(s, certs)
    try:
        k, terms = int(w["k"]), int(w["terms"])
    except (KeyError, ValueError, TypeError):
        raise _Bad("witness k/terms missing") from None
    gamma = _q(w, "gamma")
    _require(gamma < 1 and _abs_row_sum(tm.Pi * tm.phi_power(k)) == gamma, "γ is not ‖ΠΦ^k‖∞ < 1")
    per = [tm.infinite_support_bound(e, terms, k, gamma) for _, _, _, e in tm.disagreement_directions()]
    _require(_q(w, "beta") == max(per), "β differs from the exact bound")
    return f"β = {float(max(per)):.6g} recomputed exactly (tail with γ = ‖ΠΦ^{k}‖∞)"


def _v_consensus_mode(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    from certify.analysis.agents import spectral_class

    _require(w.get("class") == spectral_class(s.A)["class"], "the spectral class of A differs")
    return f"A is {w.get('class')}"


def _f_invariance(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    from certify.trusted.tube_model import _mat as fmat
    from certify.trusted.tube_model import mat_to_rows

    tm = _tube_model(s, certs)
    F, f = _mat(w, "F"), [parse_rational(str(v)) for v in w.get("f", [])]
    ce = w.get("counterexample") or {}
    try:
        i, z = int(ce["row"]), [parse_rational(str(v)) for v in ce["z"]]
    except (KeyError, ValueError, TypeError):
        raise _Bad("counterexample missing") from None
    _require(
        all(sum((a * v for a, v in zip(r, z, strict=True)), Fraction(0)) <= b for r, b in zip(F, f, strict=True)), "z ∉ X_f"
    )
    row = mat_to_rows(fmat([F[i]]) * tm.Phi_D)[0]
    beta = f[i] - tm.support_w(mat_to_rows(fmat([F[i]]) * tm.phi_d_power(s.horizon) * tm.T)[0])
    _require(sum((a * v for a, v in zip(row, z, strict=True)), Fraction(0)) > beta, "the counterexample does not leave X_f")
    return f"z ∈ X_f with F_{i}Φ_D z + h_W(…) > f_{i}: condition (ii) fails"


def _f_terminal_as_published(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    from certify.trusted.tube_model import _mat as fmat
    from certify.trusted.tube_model import mat_to_rows

    tm = _tube_model(s, certs)
    try:
        idx, i, z = int(w["nominal_index"]), int(w["row"]), [parse_rational(str(v)) for v in w["z"]]
    except (KeyError, ValueError, TypeError):
        raise _Bad("witness missing") from None
    # the thesis' rows: G C_D Φ_D^j for j = 0..index, bound g; then ⊖ R_N
    GCD = tm.G * tm.C_D
    F: list[list[Fraction]] = []
    f: list[Fraction] = []
    for j in range(idx + 1):
        F += mat_to_rows(GCD * tm.phi_d_power(j))
        f += list(tm.g)
    Fm = fmat(F)
    for s_ in range(s.horizon):
        f = [v - tm.support_w(r) for v, r in zip(f, mat_to_rows(Fm * tm.phi_d_power(s_) * tm.T), strict=True)]
    _require(
        all(sum((a * v for a, v in zip(r, z, strict=True)), Fraction(0)) <= b for r, b in zip(F, f, strict=True)),
        "z ∉ X^f_N",
    )
    row = mat_to_rows(fmat([F[i]]) * tm.Phi_D)[0]
    beta = f[i] - tm.support_w(mat_to_rows(fmat([F[i]]) * tm.phi_d_power(s.horizon) * tm.T)[0])
    _require(sum((a * v for a, v in zip(row, z, strict=True)), Fraction(0)) > beta, "z does not violate condition (ii)")
    return "z ∈ X^f ⊖ R_N leaves it under the worst disturbance: Lemma 6 fails (SPEC §9 item 4)"


# ---------------------------------------------------------------- dmpc (SPEC §6)


def _vec(w: dict[str, Any], key: str) -> tuple[Fraction, ...]:
    try:
        return tuple(parse_rational(str(v)) for v in w[key])
    except (KeyError, ValueError, TypeError) as exc:
        raise _Bad(f"witness field {key!r} is missing or not a rational vector ({exc})") from None


def _dmpc_data(s: Scenario) -> tuple[Matrix, Matrix, Fraction]:
    _require(s.S2 is not None and s.K is not None and s.beta_s is not None, "not a dmpc scenario")
    assert s.S2 is not None and s.K is not None and s.beta_s is not None
    return s.S2, s.K, s.beta_s


def _quad(S: Matrix, x: tuple[Fraction, ...]) -> Fraction:
    from certify.trusted.exact import quad_form

    return quad_form(S, x)


def _s2_not_pd(S2: Matrix, w: dict[str, Any]) -> str:
    x = _vec(w, "x")
    _require(any(x) and _quad(S2, x) <= 0, "xᵀS2x > 0")
    return "xᵀS2x ≤ 0: S2 is not positive definite"


def _v_s2_lyapunov(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    from certify.trusted.dmpc_model import lyapunov_defect
    from certify.trusted.exact import inertia

    S2, _K, _b = _dmpc_data(s)
    _require(is_positive_definite(S2), "S2 is not positive definite")
    _require(inertia(lyapunov_defect(s.A, S2))[1] == 0, "S2 − AᵀS2A has a negative eigenvalue")
    return "S2 ≻ 0 and S2 − AᵀS2A ⪰ 0 by exact inertia"


def _f_s2_lyapunov(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    from certify.trusted.dmpc_model import lyapunov_defect

    S2, _K, _b = _dmpc_data(s)
    x = _vec(w, "x")
    _require(len(x) == s.n and any(x), "the witness x is not a nonzero n-vector")
    if w.get("refutation") == "S2_not_pd":
        return _s2_not_pd(S2, w)
    _require(w.get("refutation") == "lyapunov_negative", "unknown refutation")
    _require(_quad(lyapunov_defect(s.A, S2), x) < 0, "xᵀ(S2 − AᵀS2A)x ≥ 0")
    return "xᵀ(S2 − AᵀS2A)x < 0"


def _v_mode_decrease(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    from certify.trusted.dmpc_model import mode_matrix

    S2, K, _b = _dmpc_data(s)
    lo, hi = _q(w, "lambda_lo"), _q(w, "lambda_hi")
    _require(lambda2_exceeds(s.laplacian, lo), f"λ_lo = {lo} is not proved below λ2")
    _require(lambda_max_at_most(s.laplacian, hi), f"λ_hi = {hi} is not proved ≥ λM")
    _require(is_positive_definite(S2), "S2 is not positive definite")
    for name, lam in (("λ_lo", lo), ("λ_hi", hi)):
        _require(is_negative_definite(mode_matrix(s.A, s.B, K, S2, lam)), f"F({name}) is not negative definite")
    return "S2 ≻ 0, F(λ_lo) ≺ 0, F(λ_hi) ≺ 0 by exact LDLᵀ"


def _f_mode_decrease(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    from certify.trusted.dmpc_model import decrease_matrix_on_d

    S2, K, _b = _dmpc_data(s)
    if w.get("refutation") == "S2_not_pd":
        return _s2_not_pd(S2, w)
    _require(w.get("refutation") == "increase_on_D", "unknown refutation")
    z = _vec(w, "z")
    _require(len(z) == (s.agents - 1) * s.n and any(z), "z is not a nonzero vector of D's coordinates")
    _require(_quad(decrease_matrix_on_d(s.A, s.B, K, S2, s.laplacian), z) >= 0, "V decreases along z")
    return "x = (V⊗I)z ∈ D with V(Φx) ≥ V(x): the modes do not decrease V"


def _v_terminal_admissible(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    from certify.trusted.dmpc_model import admissibility_quantities

    S2, K, beta = _dmpc_data(s)
    _require(is_positive_definite(S2), "S2 is not positive definite")
    q = admissibility_quantities(K, S2, s.u_H)
    dmax = max(s.laplacian[i][i] for i in range(s.agents))
    for r, (qr, g) in enumerate(zip(q, s.u_h, strict=True)):
        _require(beta * beta * dmax * qr <= g * g, f"β_s²·d·q_r > g_r² for row {r + 1}")
    return "β_s²·d_max·(G_rK)S2⁻¹(G_rK)ᵀ ≤ g_r² for every row, exactly"


def _f_terminal_admissible(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    from certify.trusted.exact import matvec, solve

    S2, K, beta = _dmpc_data(s)
    if w.get("refutation") == "S2_not_pd":
        return _s2_not_pd(S2, w)
    _require(w.get("refutation") == "point_in_omega", "unknown refutation")
    try:
        i, r = int(w["agent"]) - 1, int(w["row"]) - 1
    except (KeyError, TypeError, ValueError):
        raise _Bad("witness agent/row missing") from None
    _require(0 <= i < s.agents and 0 <= r < len(s.u_H), "agent or row out of range")
    alpha = _q(w, "alpha")
    row = s.u_H[r]
    k = tuple(sum((row[a] * K[a][b] for a in range(s.m)), Fraction(0)) for b in range(s.n))
    xi = tuple(alpha * v[0] for v in solve(S2, tuple((v,) for v in k)))
    d = s.laplacian[i][i]
    _require(d * _quad(S2, xi) <= beta * beta, "the point is not in Ω")  # x = e_i ⊗ x_i: xᵀ(L⊗S2)x = L_ii·x_iᵀS2x_i
    u = matvec(K, tuple(d * v for v in xi))  # u_i = K Σ_j L_ij x_j = L_ii K x_i
    _require(sum((a * b for a, b in zip(row, u, strict=True)), Fraction(0)) > s.u_h[r], "the input is within the bound")
    return f"a point of Ω (agent {i + 1} only) whose linear input breaks row {r + 1}"


def _v_inverse_optimality(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    from certify.trusted.exact import is_symmetric, matmul, scale, sub, transpose

    S2, K, _b = _dmpc_data(s)
    R = _mat(w, "R")
    hi = _q(w, "lambda_hi")
    _require(lambda_max_at_most(s.laplacian, hi), f"λ_hi = {hi} is not proved ≥ λM")
    _require(is_symmetric(R), "R is not symmetric")
    BtS2 = matmul(transpose(s.B), S2)
    _require(matmul(R, K) == tuple(tuple(-v for v in r) for r in matmul(BtS2, s.A)), "RK ≠ −BᵀS2A")
    _require(is_positive_definite(sub(R, scale(hi, matmul(BtS2, s.B)))), "R − λ_hi·BᵀS2B is not positive definite")
    return "RK = −BᵀS2A and R ≻ λ_hi·BᵀS2B ⪰ λM·BᵀS2B exactly"


def _f_inverse_optimality(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    from certify.trusted.exact import matmul, matvec, transpose

    S2, K, _b = _dmpc_data(s)
    _require(w.get("refutation") == "kernel_vector", "unknown refutation")
    y = _vec(w, "y")
    _require(len(y) == s.n and all(v == 0 for v in matvec(K, y)), "Ky ≠ 0")
    _require(any(v != 0 for v in matvec(matmul(matmul(transpose(s.B), S2), s.A), y)), "BᵀS2Ay = 0")
    return "Ky = 0 but BᵀS2Ay ≠ 0, so no R has RK = −BᵀS2A"


def _v_dmpc_tightened(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    from certify.trusted.dmpc_model import cases, tightening_margins

    _S2, K, _b = _dmpc_data(s)
    cs = cases(s)
    stored = w.get("cases")
    _require(isinstance(stored, list) and len(stored) == len(cs), "the witness cases do not match the graph")
    assert isinstance(stored, list)
    for c, st in zip(cs, stored, strict=True):
        _require(st.get("degree") == c.degree and _q(st, "omega") == c.omega, "a witness case differs from the graph")
        low = tightening_margins(s.A, s.B, K, s.u_H, s.u_h, c.degree, c.omega, s.horizon)
        m = min(v for row in low for v in row)
        _require(m > 0, f"degree {c.degree}: a tightened bound is not positive")
        _require(m == _q(st, "min_margin"), f"degree {c.degree}: the stored margin differs from the recomputed one")
    return f"{len(cs)} distinct (d_i, Ω_i) case(s), every tightened bound > 0 (rational upper bounds of the norms)"


def _dmpc_k0_plans(s: Scenario, w: dict[str, Any]) -> list[Any]:
    """Re-verify the k = 0 optima (exact KKT) and return the plans they give."""
    from certify.dmpc.certificates import _k0_data
    from certify.trusted.dmpc_model import k0_kkt_holds, plan

    _dmpc_data(s)
    k0 = w.get("k0")
    _require(isinstance(k0, list) and len(k0) == s.agents, "one k0 entry per agent is needed")
    assert isinstance(k0, list)
    plans = []
    for i, (ld, e) in enumerate(zip(_k0_data(s), k0, strict=True)):
        c = [_vec({"v": row}, "v") for row in e.get("c", [])]
        lam = _vec(e, "multipliers")
        try:
            active = [(int(t), int(r)) for t, r in e["active"]]
        except (KeyError, TypeError, ValueError):
            raise _Bad(f"agent {i + 1}: the active set is malformed") from None
        _require(len(c) == s.horizon, f"agent {i + 1}: c has the wrong length")
        _require(k0_kkt_holds(s, ld, c, lam, active), f"agent {i + 1}: the k = 0 plan is not the exact optimum (KKT)")
        plans.append(plan(s, ld, c)[0])
    return plans


def _v_dmpc_initial(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    from certify.dmpc.certificates import k1_data
    from certify.trusted.dmpc_model import local_violations

    plans = _dmpc_k0_plans(s, w)
    k1w = w.get("k1")
    _require(isinstance(k1w, list) and len(k1w) == s.agents, "one k1 entry per agent is needed")
    assert isinstance(k1w, list)
    for i, (ld, e) in enumerate(zip(k1_data(s, plans), k1w, strict=True)):
        c = [_vec({"v": row}, "v") for row in e]
        _require(len(c) == s.horizon, f"agent {i + 1}: c at k = 1 has the wrong length")
        bad = local_violations(s, ld, c)
        _require(not bad, f"agent {i + 1}: P_i at k = 1 is violated ({', '.join(bad[:3])})")
    return "k = 0 plans are the exact optima (KKT); every P_i at k = 1 holds exactly at the witness"


def _f_dmpc_initial(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    from certify.dmpc.certificates import k1_data
    from certify.trusted.dmpc_model import lagrangian_minimum

    _require(w.get("refutation") == "lagrangian", "unknown refutation")
    plans = _dmpc_k0_plans(s, w)
    try:
        i = int(w["agent"]) - 1
        lam = [_vec({"v": row}, "v") for row in w["lambda"]]
    except (KeyError, TypeError, ValueError):
        raise _Bad("witness agent/lambda malformed") from None
    _require(0 <= i < s.agents, "agent out of range")
    low = lagrangian_minimum(s, k1_data(s, plans)[i], lam, _vec(w, "mu"), _q(w, "nu"))
    _require(low is not None and low > 0, "the Lagrangian is not positive everywhere")
    assert low is not None
    return f"P_{i + 1} at k = 1 is infeasible: min ℓ = {float(low):.3g} > 0 with multipliers ≥ 0 (weak duality)"


def _f_dmpc_tightened(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    from certify.trusted.dmpc_model import cases, tightening_margins

    _S2, K, _b = _dmpc_data(s)
    for c in cases(s):
        up = tightening_margins(s.A, s.B, K, s.u_H, s.u_h, c.degree, c.omega, s.horizon, upper=True)
        if any(v <= 0 for row in up for v in row):
            return f"degree {c.degree}: a tightened bound is ≤ 0 (upper bound of the margin, exact)"
    raise _Bad("no tightened bound is proved ≤ 0")


def _f_terminal_set_as_published(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    from certify.trusted.exact import matvec

    _S2, K, _b = _dmpc_data(s)
    try:
        i, j, r = int(w["agent"]) - 1, int(w["neighbour"]) - 1, int(w["row"]) - 1
    except (KeyError, TypeError, ValueError):
        raise _Bad("witness agent/neighbour/row missing") from None
    _require(0 <= i < s.agents and 0 <= j < s.agents and i != j and s.laplacian[i][j] != 0, "j is not a neighbour of i")
    _require(0 <= r < len(s.u_H), "row out of range")
    xj = _vec(w, "x_hat_j")
    # x_i = 0 satisfies x_iᵀ Σ_j S2(x_i − x̂_j) = 0 ≤ β_s²/M; u_i = K Σ_j (0 − x̂_j) = −K x̂_j
    u = tuple(-v for v in matvec(K, xj))
    _require(sum((a * b for a, b in zip(s.u_H[r], u, strict=True)), Fraction(0)) > s.u_h[r], "the input is within U")
    return "x_i = 0 lies in X_i^f but its linear input leaves U (SPEC §9 item 10)"


def _fmt(q: Fraction) -> str:
    from certify.trusted.exact import format_rational

    return format_rational(q)


_PASS: dict[str, Callable[[Scenario, dict[str, Any], list[dict[str, Any]]], str]] = {
    "tube.tightened_inputs": _v_tightened,
    "tube.terminal_constraints": _v_terminal_constraints,
    "tube.terminal_invariance": _v_terminal_invariance,
    "tube.terminal_nonempty": _v_terminal_nonempty,
    "tube.initial_feasibility": _v_initial,
    "tube.recursive_feasibility": _v_recursive,
    "tube.disagreement_bound": _v_disagreement,
    "tube.consensus_mode": _v_consensus_mode,
    "graph.undirected": _v_undirected,
    "graph.connected": _v_connected,
    "graph.spectrum": _v_spectrum,
    "system.controllable": _v_controllable,
    "system.semistable": _v_semistable,
    "system.consensusable": _v_consensusable,
    "gain.riccati": _v_riccati,
    "gain.cost_bound": _v_cost,
    "dmpc.s2_lyapunov": _v_s2_lyapunov,
    "dmpc.mode_decrease": _v_mode_decrease,
    "dmpc.terminal_admissible": _v_terminal_admissible,
    "dmpc.inverse_optimality": _v_inverse_optimality,
    "dmpc.tightened_inputs": _v_dmpc_tightened,
    "dmpc.initial_feasibility": _v_dmpc_initial,
}

# ---------------------------------------------------------------- exact refutations (FAIL)


def _f_connected(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    try:
        part = [int(i) - 1 for i in w["component"]]
    except (KeyError, TypeError, ValueError):
        raise _Bad("witness 'component' is missing or malformed") from None
    _require(separates(s.laplacian, part), "the component is linked to the other agents")
    return "a component with no link to the rest: λ2 = 0"


def _f_riccati(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    if w.get("refutation") != "disagreement_not_schur":
        raise _Bad("no exact refutation recorded")
    K = _mat(w, "K")
    if s.K is not None:
        _require(K == s.K, "witness K differs from the scenario's K")
    _require(not is_schur(charpoly(disagreement_matrix(s.A, s.B, K, s.laplacian))), "Φ|_D is Schur")
    return "Φ|_D is not Schur (exact Schur–Cohn)"


def _f_as_published(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    _require(w.get("A_schur") is False and not is_schur(charpoly(s.A)), "A is Schur")
    return "A is not Schur, so the printed Lemma 5 inequality has no solution"


def _f_controllable(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    _require(not is_controllable(s.A, s.B), "(A, B) is controllable")
    return "rank [B, AB, …] < n"


def _f_semistable(s: Scenario, w: dict[str, Any], certs: list[dict[str, Any]]) -> str:
    ok, why = semistability(s.A)
    _require(not ok, "A is semi-stable")
    return why


_FAIL: dict[str, Callable[[Scenario, dict[str, Any], list[dict[str, Any]]], str]] = {
    "tube.initial_feasibility": _f_initial,
    "tube.terminal.as_published": _f_terminal_as_published,
    "tube.terminal_invariance": _f_invariance,
    "graph.connected": _f_connected,
    "gain.riccati": _f_riccati,
    "gain.as_published": _f_as_published,
    "system.controllable": _f_controllable,
    "system.semistable": _f_semistable,
    "dmpc.s2_lyapunov": _f_s2_lyapunov,
    "dmpc.mode_decrease": _f_mode_decrease,
    "dmpc.terminal_admissible": _f_terminal_admissible,
    "dmpc.inverse_optimality": _f_inverse_optimality,
    "dmpc.terminal_set.as_published": _f_terminal_set_as_published,
    "dmpc.initial_feasibility": _f_dmpc_initial,
    "dmpc.tightened_inputs": _f_dmpc_tightened,
}


def check_bundle(bundle: dict[str, Any]) -> list[Finding]:
    """All findings of an exact re-check; the bundle passes iff every finding is ok."""
    out: list[Finding] = []
    try:
        validate_bundle(bundle)
    except BundleError as exc:
        return [Finding("schema", False, str(exc))]
    out.append(Finding("schema", True, "the bundle matches bundle.schema.json"))
    try:
        s = scenario_from_dict(bundle["scenario"])
    except MascertError as exc:
        return out + [Finding("scenario", False, f"the stored scenario is invalid: {exc}")]
    if s.canonical != bundle["scenario"]:
        out.append(Finding("scenario", False, "the stored scenario is not in canonical exact form (edited?)"))
    digest = scenario_sha256(bundle["scenario"])
    out.append(
        Finding(
            "scenario_sha256",
            digest == bundle["scenario_sha256"],
            "matches the scenario"
            if digest == bundle["scenario_sha256"]
            else f"the scenario hashes to {digest}, the bundle says {bundle['scenario_sha256']} (scenario or hash edited)",
        )
    )
    certs: list[dict[str, Any]] = bundle["certificates"]
    cdig = certificates_sha256(certs)
    out.append(
        Finding(
            "certificates_sha256",
            cdig == bundle["certificates_sha256"],
            "matches the certificates"
            if cdig == bundle["certificates_sha256"]
            else "the certificates were edited after the run (digest mismatch)",
        )
    )
    verdict = verdict_of(certs).value
    out.append(
        Finding(
            "verdict",
            verdict == bundle["verdict"],
            verdict if verdict == bundle["verdict"] else f"the statuses give {verdict}, the bundle says {bundle['verdict']}",
        )
    )
    ids = [c["id"] for c in certs]
    for dup in sorted({i for i in ids if ids.count(i) > 1}):
        out.append(Finding(dup, False, "certificate id appears more than once"))
    for c in certs:
        status, ident, w = c["status"], c["id"], c["witness"]
        table = _PASS if status == "PASS" else _FAIL if status == "FAIL" else None
        if table is None:
            continue
        fn = table.get(ident)
        if fn is None:
            if status == "PASS":
                out.append(Finding(ident, False, "PASS with no exact checker for this id (fail closed)"))
            continue
        try:
            detail = fn(s, w, certs)
            out.append(Finding(ident, True, f"{status} re-verified: {detail}"))
        except _Bad as exc:
            out.append(Finding(ident, False, f"{status} does not re-verify: {exc}"))
    return out
