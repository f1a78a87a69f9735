"""Exact proofs of the tube scheme's terminal conditions, for both kinds of terminal set.

The terminal set X_f lives on the disagreement subspace D, in the coordinates z = Tx
(x = (V⊗I)z).  Recursive feasibility needs

    (i)  (L⊗K) X_f ⊆ U_N                 (the linear input is admissible at the end),
    (ii) Φ X_f ⊕ Φ^N W ⊆ X_f             (robust invariance of the appended step).

**Polytope** X_f = {z : F z ≤ f} with integer F and f.  Every row of (i) and (ii) is a
bound max aᵀz ≤ β over X_f, proved by :func:`certify.trusted.core.lp.safe_bound` from
multipliers y ≥ 0 found by the float search, the residual a − Fᵀy charged against a box
|z_c| ≤ b_c around X_f; the box is proved once, each side of each coordinate by the
exact multipliers of an LP basis (:func:`certify.trusted.core.lp.basis_dual`).  For (ii) row
i, a = F_iΦ_D and β = f_i − h_W((F_iΦ_D^N T)ᵀ), all exact.

**Ellipsoid** X_f = {x : V(Πx) ≤ α}, V(x) = xᵀ(I_M⊗P)x.  If P ≻ 0 and, at the two
endpoints λ ∈ {λ_lo, λ_hi} of a proved enclosure of the nonzero Laplacian spectrum,

    S(λ) = [[ρ²P, (A+λBK)ᵀP], [P(A+λBK), P]] ⪰ 0      (0 < ρ < 1),

then (A+λBK)ᵀP(A+λBK) ⪯ ρ²P on the whole interval (S is affine in λ and the PSD cone is
convex), so V(Φz) ≤ ρ²V(z) on D (Φ acts on the Laplacian eigenvectors u_i as A+λ_iBK and
I⊗P is the same in those coordinates).  Then, with c_{j,r} the row of G(L⊗K) for agent j
and input row r (it lies in D because L1 = 0),

    (i)  max over X_f of c_{j,r}x = √(α‖L_j‖² k_rP⁻¹k_rᵀ), k_r = G_rK, so (i) ⇔
         α‖L_j‖² k_rP⁻¹k_rᵀ ≤ ū_{N,j,r}² with ū_{N,j,r} > 0;
    (ii) ‖Π(Φx + Φ^N w)‖_V ≤ ρ√α + ρ^N σ_W with σ_W² = M·max_{w∈W_1} wᵀPw
         (‖Πw‖_V ≤ ‖w‖_V since Π is an orthogonal projector for I⊗P), so (ii) holds if
         ρ^{2N} σ_W² ≤ (1 − ρ)² α.

Both are inequalities between rationals.  For a box W_1 the largest wᵀPw is taken over
its vertices when there are at most :data:`MAX_BOX_VERTICES`, else bounded by
Σ_cd |P_cd| w̄_c w̄_d.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction
from itertools import product

from certify.trusted.core.exact import Matrix, identity, inertia, matmul, scale, solve, transpose
from certify.trusted.core.lp import basis_dual
from certify.trusted.core.polytope import is_box, vertices
from certify.trusted.core.proofs import closed_loop, is_positive_definite
from certify.trusted.core.scenario import Scenario

__all__ = [
    "MAX_BOX_VERTICES",
    "modal_contraction_holds",
    "w_energy",
    "ellipsoid_alpha_max",
    "ellipsoid_alpha_min",
    "disagreement_bound_sq",
    "box_from_bases",
    "BOX_BITS",
    "round_up",
    "row_gaps",
]

MAX_BOX_VERTICES = 4096
"""Above this many vertices the largest wᵀPw over a box is bounded instead of enumerated."""


def _block(S11: Matrix, S12: Matrix, S21: Matrix, S22: Matrix) -> Matrix:
    return tuple(tuple(a) + tuple(b) for a, b in zip(S11, S12, strict=True)) + tuple(
        tuple(a) + tuple(b) for a, b in zip(S21, S22, strict=True)
    )


def modal_contraction_holds(A: Matrix, B: Matrix, K: Matrix, P: Matrix, rho: Fraction, lo: Fraction, hi: Fraction) -> bool:
    """P ≻ 0, 0 < ρ < 1 and S(λ_lo) ⪰ 0, S(λ_hi) ⪰ 0 by exact inertia."""
    if not (0 < rho < 1) or not is_positive_definite(P):
        return False
    for lam in (lo, hi):
        F = closed_loop(A, B, K, lam)
        PF = matmul(P, F)
        S = _block(scale(rho * rho, P), transpose(PF), PF, P)
        if inertia(S)[1] != 0:
            return False
    return True


def w_energy(s: Scenario, P: Matrix) -> Fraction:
    """An exact upper bound of max_{w ∈ W_1} wᵀPw: the maximum over the vertices (a convex
    function on a polytope), or for a box with many vertices Σ_cd |P_cd| w̄_c w̄_d."""
    assert s.w_H is not None and s.w_h is not None
    n = len(P)
    box = is_box(s.w_H, s.w_h)
    if box is not None:
        if 2**n > MAX_BOX_VERTICES:
            return sum((abs(P[c][d]) * box[c] * box[d] for c in range(n) for d in range(n)), Fraction(0))
        pts: Sequence[Sequence[Fraction]] = [
            tuple(sg * b for sg, b in zip(signs, box, strict=True)) for signs in product((1, -1), repeat=n)
        ]
    else:
        pts = vertices(s.w_H, s.w_h)
    return max(sum((v[c] * P[c][d] * v[d] for c in range(n) for d in range(n)), Fraction(0)) for v in pts)


def ellipsoid_alpha_max(s: Scenario, K: Matrix, P: Matrix, uN: Sequence[Fraction]) -> Fraction | None:
    """α_max = min over agents j and input rows r of ū_{N,j,r}² / (‖L_j‖² k_rP⁻¹k_rᵀ):
    condition (i) holds iff α ≤ α_max (rows with k_r = 0 or an isolated agent give no
    bound).  ``None`` when some ū_{N,j,r} ≤ 0: then U_N loses 0 from its interior and (i)
    fails for every nonempty X_f around 0.  One n×n solve, then O(M)."""
    p = len(s.u_H)
    Pinv = solve(P, identity(len(P)))
    q = []
    for r in range(p):
        k = [sum((s.u_H[r][a] * K[a][c] for a in range(s.m)), Fraction(0)) for c in range(s.n)]
        q.append(sum((k[c] * Pinv[c][d] * k[d] for c in range(s.n) for d in range(s.n)), Fraction(0)))
    best: Fraction | None = None
    for j in range(s.agents):
        norm2 = s.graph.row_norm_sq(j)
        for r in range(p):
            u = uN[j * p + r]
            if u <= 0:
                return None
            if q[r] and norm2:
                v = u * u / (norm2 * q[r])
                best = v if best is None else min(best, v)
    return best


def ellipsoid_alpha_min(s: Scenario, P: Matrix, rho: Fraction) -> Fraction:
    """α_min = ρ^{2N}σ_W²/(1 − ρ)²: condition (ii) holds if α ≥ α_min."""
    return rho ** (2 * s.horizon) * s.agents * w_energy(s, P) / ((1 - rho) ** 2)


def disagreement_bound_sq(s: Scenario, P: Matrix, rho: Fraction) -> Fraction:
    """β² = 2·max_i (P⁻¹)_ii · σ_W²/(1 − ρ)²: with c(k) → 0 and V(Φz) ≤ ρ²V(z) on D,
    limsup √V(Πx) ≤ σ_W/(1 − ρ), and |x_a − x_b|_i = |((e_a − e_b)⊗e_i)ᵀΠx| ≤
    √(2(P⁻¹)_ii)·√V(Πx) (Cauchy–Schwarz in the I⊗P inner product)."""
    Pinv = solve(P, identity(len(P)))
    sigma2 = s.agents * w_energy(s, P)
    return 2 * max(Pinv[i][i] for i in range(len(P))) * sigma2 / ((1 - rho) ** 2)


# ----------------------------------------------------------------- polytope


def box_from_bases(F: Sequence[Sequence[int]], f: Sequence[int], bases: Sequence[Sequence[int]]) -> list[Fraction] | None:
    """The box |z_c| ≤ b_c around {Fz ≤ f} proved from 2·dim LP bases (for +z_c and −z_c,
    in that order): each basis' exact multipliers must be ≥ 0, and b_c is the larger of the
    two bounds.  ``None`` if a basis does not prove its bound."""
    dim = len(F[0])
    if len(bases) != 2 * dim:
        return None
    out: list[Fraction] = []
    for c in range(dim):
        sides = []
        for sign, basis in ((1, bases[2 * c]), (-1, bases[2 * c + 1])):
            a = [Fraction(sign if k == c else 0) for k in range(dim)]
            y = basis_dual(F, a, basis)
            if y is None or any(v < 0 for v in y.values()):
                return None
            sides.append(sum((v * f[k] for k, v in y.items()), Fraction(0)))
        out.append(max(sides[0], sides[1], Fraction(0)))
    return out


BOX_BITS = 64
"""The proved box is rounded up to the grid 2^-BOX_BITS before the safe bounds use it."""


def round_up(q: Fraction, bits: int = BOX_BITS) -> Fraction:
    """The smallest multiple of 2^-bits that is ≥ q."""
    return Fraction(-((-q.numerator << bits) // q.denominator), 1 << bits)


def _lcm(values: Sequence[int]) -> int:
    out = 1
    for v in values:
        out = out * v // math.gcd(out, v)
    return out


def row_gaps(
    F: Sequence[Sequence[int]],
    f: Sequence[int],
    box: Sequence[Fraction],
    objectives: Sequence[Sequence[int]],
    den: int,
    betas: Sequence[Fraction],
    witnesses: Sequence[dict[int, Fraction] | list[int]],
) -> list[Fraction | None]:
    """β_i − (a proved upper bound of max a_iᵀz over {Fz ≤ f}) for each row, where
    a_i = objectives[i]/den; ``None`` where the witness does not prove a bound.

    A witness is either multipliers y ≥ 0 (a safe bound, residual charged to the box) or
    a basis (exact multipliers solved from it).  Everything is integer arithmetic over
    common denominators: the box on the grid 2^-BOX_BITS, the multipliers dyadic."""
    dim = len(F[0])
    boxn = [int(b * (1 << BOX_BITS)) for b in box]
    out: list[Fraction | None] = []
    for a_num, beta, wit in zip(objectives, betas, witnesses, strict=True):
        if isinstance(wit, list):
            a = [Fraction(v, den) for v in a_num]
            y = basis_dual(F, a, wit)
            if y is None or any(v < 0 for v in y.values()):
                out.append(None)
                continue
            out.append(beta - sum((v * f[k] for k, v in y.items()), Fraction(0)))
            continue
        if any(v < 0 for v in wit.values()) or any(not 0 <= k < len(F) for k in wit):
            out.append(None)
            continue
        yden = _lcm([v.denominator for v in wit.values()])
        ynum = {k: v.numerator * (yden // v.denominator) for k, v in wit.items()}
        # residual·den·yden = a_num·yden − den·Σ ynum_k F_k
        resid = [v * yden for v in a_num]
        for k, p in ynum.items():
            if p:
                row = F[k]
                dp = den * p
                for c in range(dim):
                    if row[c]:
                        resid[c] -= dp * row[c]
        charge = sum((abs(r) * b for r, b in zip(resid, boxn, strict=True)), 0)
        bound = Fraction(sum((p * f[k] for k, p in ynum.items()), 0), yden) + Fraction(charge, den * yden << BOX_BITS)
        out.append(beta - bound)
    return out
