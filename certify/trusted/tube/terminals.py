"""Terminal-set kinds, checker side: each kind is one class behind one interface.

The tube scheme's terminal set X_f (in disagreement coordinates) is a polytope
{z : Fz ≤ f} or a modal ellipsoid {z : V(z) ≤ α}.  The checker's rules ask the kind's
class, found in :data:`TERMINALS` by the kind a witness names, to read the set, to
re-prove conditions (i) and (ii), to give the interior radius, to test the endpoint of
a plan, and to give the rows of a polytope containing the set for a Farkas refutation
of Problem 2.  Nothing else in the checker compares a terminal kind.  The producers'
registry of the same kinds is :mod:`certify.tube.terminals`.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from typing import Any

from certify.trusted.common.rules import enclosure
from certify.trusted.core.errors import ScenarioError
from certify.trusted.core.exact import Matrix, sqrt_lower
from certify.trusted.core.limits import (
    MAX_EXACT_TIGHTENING_STATES,
    MAX_TUBE_PROBLEM_ENTRIES,
    MAX_TUBE_STATES,
    MAX_TUBE_STATES_ELLIPSOID,
)
from certify.trusted.core.polytope import is_box
from certify.trusted.core.rules import Context, Refused, Verified, matrix, rational, rational_list, require
from certify.trusted.core.scenario import Scenario
from certify.trusted.tube.model import TubeModel, ellipsoid_outer_rows, integer_rows, rows_hold
from certify.trusted.tube.states import ellipsoid_state_margin, state_rows, terminal_state_margin
from certify.trusted.tube.terminal import (
    box_from_bases,
    ellipsoid_alpha_max,
    ellipsoid_alpha_min,
    modal_contraction_holds,
    round_up,
    row_gaps,
)
from certify.trusted.tube.tightening_float import not_applicable

__all__ = ["TerminalRules", "TERMINALS", "AUTO", "MAX_TERMINAL_ROWS", "POLYTOPE_BITS", "terminal_rules", "terminal_workload"]

AUTO = "auto"
"""``mpc.terminal = "auto"``: the producers try the kinds in order; any kind is accepted."""

MAX_TERMINAL_ROWS = 200_000
"""Most rows of a polytopic terminal set X_f = {Fz ≤ f} the checker reads."""

POLYTOPE_BITS = 32
"""The scale of a polytopic terminal set's integer rows (F, f are scaled by 2^32)."""


class TerminalRules:
    """What the checker needs of one terminal-set kind."""

    kind: str = ""
    enlarged: str = ""
    """How a Farkas refutation treats the set (said in the finding)."""

    def read(self, s: Scenario, w: dict[str, Any]) -> dict[str, Any]:
        """The set's exact data from tube.terminal_constraints' witness, validated."""
        raise NotImplementedError

    def constraints(self, s: Scenario, tm: TubeModel, term: dict[str, Any], c: dict[str, Any]) -> Verified:
        """Condition (i): (L⊗K)X_f ⊆ U_N."""
        raise NotImplementedError

    def invariance(self, s: Scenario, tm: TubeModel, term: dict[str, Any], w: dict[str, Any], ctx: Context) -> Verified:
        """Condition (ii): Φ X_f ⊕ Φ^N W ⊆ X_f."""
        raise NotImplementedError

    def interior_radius(self, s: Scenario, tm: TubeModel, term: dict[str, Any], w: dict[str, Any]) -> Fraction:
        """A lower bound of the radius of an ∞-ball around 0 inside X_f, as stored."""
        raise NotImplementedError

    def states(self, s: Scenario, tm: TubeModel, term: dict[str, Any], w: dict[str, Any]) -> Verified:
        """Condition (iii) of Theorem S: X_f ⊆ X_N for the relative state bound."""
        raise NotImplementedError

    def holds_at(self, s: Scenario, term: dict[str, Any], d: Sequence[Sequence[Fraction]]) -> bool:
        """Whether a disagreement state (one row per agent) lies in X_f."""
        raise NotImplementedError

    def outer_rows(
        self, s: Scenario, term: dict[str, Any], w: dict[str, Any]
    ) -> tuple[list[list[Fraction]], list[Fraction]]:
        """Rows {Fz ≤ f} of a polytope that contains X_f (X_f itself for a polytope)."""
        raise NotImplementedError

    def workload(self, s: Scenario) -> None:
        """Refuse a scenario too large for this kind's exact certificates.

        Raises
        ------
        ScenarioError
            naming the field whose size breaks a limit.
        """
        raise NotImplementedError

    def common_ellipsoid(self, s: Scenario, term: dict[str, Any], w: dict[str, Any]) -> tuple[Any, ...] | None:
        """(P, α, ρ, λ_lo, λ_hi) of a terminal ellipsoid {V(Πx) ≤ α} that contracts by ρ for
        every λ in [λ_lo, λ_hi] (from the verified invariance witness ``w``), which Theorem
        T′ (docs/theory.md §13.6) rests on; None for a kind without one."""
        return None


def _row_witnesses(raw: Any, count: int, rows: int, dim: int) -> list[dict[int, Fraction] | list[int]]:
    """Per-row witnesses: multipliers {"y": {row: rational}} or an LP basis {"basis": [rows]}."""
    require(isinstance(raw, list) and len(raw) == count, f"{count} row witnesses are needed")
    assert isinstance(raw, list)
    out: list[dict[int, Fraction] | list[int]] = []
    for d in raw:
        require(isinstance(d, dict) and len(d) == 1 and ("y" in d or "basis" in d), "a row witness is malformed")
        if "basis" in d:
            basis = d["basis"]
            require(
                isinstance(basis, list) and len(basis) == dim and all(type(k) is int and 0 <= k < rows for k in basis),
                "a basis is malformed",
            )
            out.append(list(basis))
            continue
        y = d["y"]
        require(isinstance(y, dict) and len(y) <= dim + 1, "a multiplier vector is malformed")
        parsed: dict[int, Fraction] = {}
        for k, v in y.items():
            require(isinstance(k, str) and k.isdigit() and int(k) < rows, "a multiplier names no row")
            parsed[int(k)] = rational({"v": v}, "v")
        out.append(parsed)
    return out


def _all_proved(gaps: list[Fraction | None], what: str) -> None:
    for i, g in enumerate(gaps):
        require(g is not None and g >= 0, f"{what} {i}: the witness does not prove the bound")


class PolytopeRules(TerminalRules):
    """X_f = {z : Fz ≤ f} (integer rows over 2^32), bounds by safe multipliers against a
    proved box, or by exact LP bases (theory.md §5.2)."""

    kind = "polytope"

    def read(self, s: Scenario, w: dict[str, Any]) -> dict[str, Any]:
        require(w.get("scale_bits") == POLYTOPE_BITS, f"a polytopic terminal set has scale_bits = {POLYTOPE_BITS}")
        dim = (s.agents - 1) * s.n
        F = w.get("F")
        f = w.get("f")
        require(isinstance(F, list) and 0 < len(F) <= MAX_TERMINAL_ROWS, "witness F is missing or too large")
        assert isinstance(F, list)
        require(
            all(isinstance(r, list) and len(r) == dim and all(type(v) is int for v in r) for r in F),
            f"witness F must be {dim} integer columns per row",
        )
        require(isinstance(f, list) and len(f) == len(F) and all(type(v) is int for v in f), "witness f must be integers")
        assert isinstance(f, list)
        bases = (w.get("box") or {}).get("bases") if isinstance(w.get("box"), dict) else None
        require(
            isinstance(bases, list)
            and len(bases) == 2 * dim
            and all(isinstance(b, list) and all(type(k) is int for k in b) for b in bases),
            "the box bases are malformed",
        )
        assert isinstance(bases, list)
        box = box_from_bases(F, f, bases)
        require(box is not None, "the box around X_f is not proved by its bases")
        assert box is not None
        return {"kind": self.kind, "F": F, "f": f, "box": [round_up(b) for b in box]}

    def constraints(self, s: Scenario, tm: TubeModel, term: dict[str, Any], c: dict[str, Any]) -> Verified:
        F, f = term["F"], term["f"]
        gcd, den = integer_rows(tm.G * tm.C_D)
        wits = _row_witnesses(c["witness"].get("rows"), len(gcd), len(F), len(F[0]))
        _all_proved(row_gaps(F, f, term["box"], gcd, den, tm.tightened_bounds(s.horizon), wits), "input row")
        return Verified(f"{len(gcd)} input rows bounded over X_f (safe bounds with a proved box, or exact bases)")

    def invariance(self, s: Scenario, tm: TubeModel, term: dict[str, Any], w: dict[str, Any], ctx: Context) -> Verified:
        F, f = term["F"], term["f"]
        wits = _row_witnesses(w.get("rows"), len(F), len(F), len(F[0]))
        images, den, sup = tm.invariance_rows(F)
        betas = [Fraction(f[i]) - sup[i] for i in range(len(F))]
        _all_proved(row_gaps(F, f, term["box"], images, den, betas, wits), "row")
        return Verified(f"{len(F)} rows: max F_iΦ_D z ≤ f_i − h_W((F_iΦ_D^N T)ᵀ) over X_f (safe bounds, proved box)")

    def states(self, s: Scenario, tm: TubeModel, term: dict[str, Any], w: dict[str, Any]) -> Verified:
        F, f = term["F"], term["f"]
        got = tm.state_rows_D
        require(got is not None and tm.state_tau is not None, "the scenario has no relative state bound")
        assert got is not None and tm.state_tau is not None and s.relative is not None
        rows, den = got
        wits = _row_witnesses(w.get("rows"), len(rows), len(F), len(F[0]))
        betas = [s.relative.h[r] - t for (_i, _j, r), t in zip(state_rows(s), tm.state_tau[s.horizon], strict=True)]
        gaps = row_gaps(F, f, term["box"], rows, den, betas, wits)
        _all_proved(gaps, "state row")
        room = min(
            g / b for g, b in zip(gaps, [s.relative.h[r] for _i, _j, r in state_rows(s)], strict=True) if g is not None
        )
        return Verified(f"{len(rows)} state rows bounded over X_f by h_r − τ_N (safe bounds, proved box)", room)

    def interior_radius(self, s: Scenario, tm: TubeModel, term: dict[str, Any], w: dict[str, Any]) -> Fraction:
        margin = tm.interior_radius(term["F"], term["f"])
        require(rational(w, "margin") == margin, "the interior radius differs from min_i f_i/‖F_i T‖₁")
        return margin

    def holds_at(self, s: Scenario, term: dict[str, Any], d: Sequence[Sequence[Fraction]]) -> bool:
        return rows_hold(term["F"], term["f"], [v for row in d[:-1] for v in row])

    def outer_rows(
        self, s: Scenario, term: dict[str, Any], w: dict[str, Any]
    ) -> tuple[list[list[Fraction]], list[Fraction]]:
        require(len(term["F"]) <= 4000, "the exact LP of this size is not rebuilt")
        return [[Fraction(v) for v in r] for r in term["F"]], [Fraction(v) for v in term["f"]]

    def workload(self, s: Scenario) -> None:
        if s.agents * s.n > MAX_TUBE_STATES:
            raise ScenarioError(
                "graph",
                f'protocol = "tube" with {s.agents} agents of state dimension {s.n} has {s.agents * s.n} states; '
                f"the exact tube certificates handle at most {MAX_TUBE_STATES} "
                f'(terminal = "ellipsoid" handles up to {MAX_TUBE_STATES_ELLIPSOID})',
            )
        entries = (s.horizon * s.agents * len(s.u_H)) * (s.horizon * s.agents * s.m)
        if entries > MAX_TUBE_PROBLEM_ENTRIES:
            raise ScenarioError(
                "mpc.horizon",
                f"N = {s.horizon} makes the exact initial problem {entries} entries "
                f"(N·M·rows × N·M·m); at most {MAX_TUBE_PROBLEM_ENTRIES} are handled",
            )


class EllipsoidRules(TerminalRules):
    """X_f = {z : Σ_a z_aᵀPz_a ≤ α} with the modal Lyapunov matrix P (theory.md §5.3)."""

    kind = "ellipsoid"
    enlarged = " (even with X_f enlarged to a polytope that contains it)"

    def read(self, s: Scenario, w: dict[str, Any]) -> dict[str, Any]:
        P = matrix(w.get("P"), "witness P", rows=s.n, cols=s.n)
        return {"kind": self.kind, "P": P, "alpha": rational(w, "alpha")}

    def states(self, s: Scenario, tm: TubeModel, term: dict[str, Any], w: dict[str, Any]) -> Verified:
        require(tm.state_tau is not None, "the scenario has no relative state bound")
        assert tm.state_tau is not None
        margin = terminal_state_margin(ellipsoid_state_margin(s, tm.state_tau[s.horizon], term["P"], term["alpha"]))
        require(margin is not None, "X_f reaches beyond X_N along a state row")
        assert margin is not None
        return Verified("2α·H_rP⁻¹H_rᵀ ≤ (h_r − τ_N)² for every row of H at its binding pair: X_f ⊆ X_N", margin)

    def constraints(self, s: Scenario, tm: TubeModel, term: dict[str, Any], c: dict[str, Any]) -> Verified:
        amax = ellipsoid_alpha_max(s, tm.K, term["P"], tm.tightened_bounds(s.horizon))
        require(
            term["alpha"] > 0 and amax is not None and term["alpha"] <= amax, "α‖L_j‖²k_rP⁻¹k_rᵀ > ū_{N,j,r}² for some row"
        )
        return Verified("α‖L_j‖²k_rP⁻¹k_rᵀ ≤ ū_{N,j,r}² for every agent and input row, exactly")

    def invariance(self, s: Scenario, tm: TubeModel, term: dict[str, Any], w: dict[str, Any], ctx: Context) -> Verified:
        P = matrix(w.get("P"), "witness P", rows=s.n, cols=s.n)
        require(term["P"] == P and rational(w, "alpha") == term["alpha"], "P or α differs from tube.terminal_constraints'")
        rho = rational(w, "rho")
        lo, hi = enclosure(s, w, ctx)
        require(modal_contraction_holds(s.A, s.B, tm.K, P, rho, lo, hi), "S(λ_lo) ⪰ 0, S(λ_hi) ⪰ 0, P ≻ 0, 0 < ρ < 1 fail")
        amin = ellipsoid_alpha_min(s, P, rho)
        require(amin <= term["alpha"], "ρ^{2N}σ_W² > (1 − ρ)²α")
        return Verified(
            "V(Φz) ≤ ρ²V(z) on D (exact inertia at λ_lo, λ_hi) and ρ^{2N}σ_W² ≤ (1 − ρ)²α", 1 - amin / term["alpha"]
        )

    def common_ellipsoid(self, s: Scenario, term: dict[str, Any], w: dict[str, Any]) -> tuple[Any, ...] | None:
        return term["P"], term["alpha"], rational(w, "rho"), rational(w, "lambda_lo"), rational(w, "lambda_hi")

    def interior_radius(self, s: Scenario, tm: TubeModel, term: dict[str, Any], w: dict[str, Any]) -> Fraction:
        r2 = term["alpha"] / (s.agents * sum((abs(v) for row in term["P"] for v in row), Fraction(0)))
        require(rational(w, "margin_sq") == r2, "the stored radius² differs from α/(M·Σ|P_cd|)")
        return sqrt_lower(r2) if r2 > 0 else r2

    def holds_at(self, s: Scenario, term: dict[str, Any], d: Sequence[Sequence[Fraction]]) -> bool:
        P: Matrix = term["P"]
        V = sum((row[a] * P[a][b] * row[b] for row in d for a in range(s.n) for b in range(s.n)), Fraction(0))
        return bool(term["alpha"] >= V)

    def outer_rows(
        self, s: Scenario, term: dict[str, Any], w: dict[str, Any]
    ) -> tuple[list[list[Fraction]], list[Fraction]]:
        # Problem 2 with a polytope that contains the ellipsoid in its place is infeasible
        outer = w.get("outer")
        require(isinstance(outer, dict), "an ellipsoidal terminal set needs the outer polytope (witness outer)")
        assert isinstance(outer, dict)
        dirs = outer.get("directions")
        require(isinstance(dirs, list) and 0 < len(dirs) <= 64, "witness outer.directions must be 1 to 64 directions")
        assert isinstance(dirs, list)
        W = [rational_list(v, "witness outer.directions", length=s.agents * s.n) for v in dirs]
        H = rational_list(outer.get("bounds"), "witness outer.bounds", length=len(W))
        rows = ellipsoid_outer_rows(s.agents, term["P"], term["alpha"], W, H)
        require(not isinstance(rows, str), f"the outer polytope does not contain X_f: {rows}")
        assert not isinstance(rows, str)
        return rows

    def workload(self, s: Scenario) -> None:
        if s.agents * s.n > MAX_TUBE_STATES_ELLIPSOID:
            raise ScenarioError(
                "graph",
                f'protocol = "tube" with {s.agents} agents of state dimension {s.n} has {s.agents * s.n} states; '
                f'with terminal = "ellipsoid" the certificates handle at most {MAX_TUBE_STATES_ELLIPSOID}',
            )
        if s.agents * s.n > MAX_EXACT_TIGHTENING_STATES:
            assert s.w_H is not None and s.w_h is not None
            why = not_applicable(s, len(s.u_H), s.horizon, box=is_box(s.w_H, s.w_h) is not None)
            if why is not None:
                raise ScenarioError(
                    "graph",
                    f"{s.agents * s.n} states are beyond the exact tightening ({MAX_EXACT_TIGHTENING_STATES}), and its "
                    f"rigorous float bounds do not apply: {why}",
                )


TERMINALS: dict[str, TerminalRules] = {r.kind: r for r in (PolytopeRules(), EllipsoidRules())}
"""Every terminal-set kind the checker knows, by the name a witness gives."""


def terminal_workload(s: Scenario) -> None:
    """The workload limits of the kind ``mpc.terminal`` names; with ``"auto"`` those of
    the polytope, which is tried first in small dimensions and has the lower limits."""
    (TERMINALS["polytope"] if s.terminal == AUTO else TERMINALS[s.terminal]).workload(s)


def terminal_rules(s: Scenario, kind: Any) -> TerminalRules:
    """The rules of the kind a witness names, refused unless it is a known kind that the
    scenario allows (``mpc.terminal`` names it, or is ``"auto"``)."""
    rules = TERMINALS.get(kind) if isinstance(kind, str) else None
    if rules is None:
        raise Refused(f"the terminal set's kind must be one of {', '.join(repr(k) for k in TERMINALS)}")
    require(
        s.terminal in (AUTO, kind),
        f'the scenario asks for terminal = "{s.terminal}", the witness is a {str(kind)[:20]} (its kind must agree)',
    )
    return rules
