"""The checker's rule of model.uncertainty (Theorem H, docs/theory.md §15).

The lumped disturbance box W̃ is the reader's: ``certify check`` reads the scenario again, so
it recomputes W̃ from the bounds itself, and the witness must name the same half-widths.
The line is PASS exactly when the lines Theorem H rests on are (its catalogue premises:
the scheme's initial and recursive feasibility, and its absolute state bound when the
error in A enters).
"""

from __future__ import annotations

from typing import Any

from certify.trusted.core import ids
from certify.trusted.core.exact import format_rational
from certify.trusted.core.rules import Context, Rule, Verified, require
from certify.trusted.core.scenario import Scenario

__all__ = ["UNCERTAINTY_RULES", "lumped_witness"]


def lumped_witness(s: Scenario) -> dict[str, Any]:
    """The witness of model.uncertainty: W̃'s half-widths and the bounds, exact."""
    u = s.uncertainty
    assert u is not None
    return {
        "w_tilde": [format_rational(v) for v in u.lumped],
        "A_abs": [[format_rational(v) for v in r] for r in u.A_abs],
        "B_abs": [[format_rational(v) for v in r] for r in u.B_abs],
    }


def _decide(s: Scenario, ctx: Context) -> str:
    return "PASS"  # the catalogue's premises decide: a PASS without them is refused, else INCONCLUSIVE


def _pass(s: Scenario, c: dict[str, Any], ctx: Context) -> Verified:
    require(c["witness"] == lumped_witness(s), "W̃ or the bounds differ from those recomputed from the scenario")
    return Verified("Theorem H: W̃ recomputed from the bounds, and every line it rests on re-verified PASS")


UNCERTAINTY_RULES: dict[str, Rule] = {ids.MODEL_UNCERTAINTY: Rule(_pass, None, _decide)}
"""The rule of model.uncertainty (the uncertainty extension's)."""
