"""A state bound that the start already violates (docs/theory.md §5.6, §5.7, §6.6, §6.7).

Every state-bound claim is "for every k ≥ 0", so x(0) itself refutes it when it is outside
the bound: an exact FAIL at k = 0 naming the agent(s) and the row, whatever the scheme.
The producers and the checker call the same two functions.
"""

from __future__ import annotations

from fractions import Fraction

from certify.trusted.core.scenario import Scenario

__all__ = ["absolute_start_violation", "refuted_at_start", "relative_start_violation", "start_witness", "start_words"]


def start_witness(s: Scenario, kind: str) -> dict[str, object] | None:
    """The FAIL witness of a bound x(0) violates: ``{"step": 0, "agents": [...], "row": r}``
    (1-based), for ``kind`` "relative" or "absolute"; None when x(0) meets it."""
    if kind == "relative":
        got = relative_start_violation(s)
        return None if got is None else {"step": 0, "agents": [got[0] + 1, got[1] + 1], "row": got[2] + 1}
    got_a = absolute_start_violation(s)
    return None if got_a is None else {"step": 0, "agents": [got_a[0] + 1], "row": got_a[1] + 1}


def refuted_at_start(s: Scenario, c: dict[str, object], kind: str) -> bool:
    """Whether a FAIL's witness is the start's violation, recomputed (the checker's rule)."""
    w = c.get("witness")
    return isinstance(w, dict) and w.get("step") == 0 and "agents" in w and w == start_witness(s, kind)


def start_words(w: dict[str, object], kind: str) -> str:
    """The FAIL's reason in words."""
    agents = w["agents"]
    assert isinstance(agents, list)
    who = f"agents {agents[0]} and {agents[1]}" if kind == "relative" else f"agent {agents[0]}"
    return f"the start violates the {kind} state bound: row {w['row']} for {who} at k = 0"


def _dot(row: tuple[Fraction, ...], x: tuple[Fraction, ...]) -> Fraction:
    return sum((a * b for a, b in zip(row, x, strict=True)), Fraction(0))


def relative_start_violation(s: Scenario) -> tuple[int, int, int] | None:
    """(i, j, r), 0-based, i < j, of the first constrained pair and row with
    H_r(x_i(0) − x_j(0)) > h_r, or None when x(0) meets the relative bound.

    For every pair the largest H_r(x_i − x_j) over i < j is found in one pass a row: the
    largest H_rx_i before each j, less H_rx_j."""
    if s.relative is None:
        return None
    values = [[_dot(row, x) for x in s.x0] for row in s.relative.H]
    if s.relative.pairs == "all":
        for r, (vals, h) in enumerate(zip(values, s.relative.h, strict=True)):
            lead = 0
            for j in range(1, len(vals)):
                if vals[lead] - vals[j] > h:
                    return lead, j, r
                if vals[j] > vals[lead]:
                    lead = j
        return None
    for i, j in s.state_pairs:
        for r, (vals, h) in enumerate(zip(values, s.relative.h, strict=True)):
            if vals[i] - vals[j] > h:
                return i, j, r
    return None


def absolute_start_violation(s: Scenario) -> tuple[int, int] | None:
    """(i, r), 0-based, of the first agent and row with H_a x_i(0) > h_a, or None."""
    if s.absolute is None:
        return None
    for i, x in enumerate(s.x0):
        for r, (row, h) in enumerate(zip(s.absolute.H, s.absolute.h, strict=True)):
            if _dot(row, x) > h:
                return i, r
    return None
