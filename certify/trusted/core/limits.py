"""Documented maxima, checked before any work is done.

Every limit here guards a resource that a hostile or mistaken input could exhaust: a
number whose exact value has a billion digits, a nesting deep enough to overflow the
interpreter's stack, a graph whose dense Laplacian would not fit in memory, a horizon
that makes the exact programs astronomically large.  Each is refused with one message
naming the field and the limit (exit code 2), never a traceback or a hang.  The values
admit what the scale work needs (10⁵ agents, scenario files of tens of MB).  The README's
"Limits" table lists them; ``tests/test_hostile.py`` exercises each.
"""

from __future__ import annotations

import sys
from typing import Any

__all__ = [
    "MAX_SCENARIO_BYTES",
    "MAX_BUNDLE_BYTES",
    "MAX_DEPTH",
    "MAX_NUMBER_CHARS",
    "MAX_EXPONENT",
    "MAX_MAGNITUDE_EXP10",
    "MAX_WITNESS_DIGITS",
    "MAX_AGENTS",
    "MAX_EDGES",
    "MAX_DENSE_LAPLACIAN",
    "MAX_STATE_DIM",
    "MAX_INPUT_DIM",
    "MAX_POLYTOPE_ROWS",
    "MAX_VERTEX_SUBSETS",
    "MAX_HORIZON",
    "MAX_STEPS",
    "MAX_TUBE_STATES",
    "MAX_EXACT_TIGHTENING_STATES",
    "MAX_TUBE_STATES_ELLIPSOID",
    "MAX_REFERENCE_DIGITS",
    "MAX_TUBE_PROBLEM_ENTRIES",
    "MAX_LOCAL_VARIABLES",
    "MAX_SIM_WORK",
    "MAX_TAIL_TERMS",
    "MAX_CONTRACTION_K",
    "MAX_EXACT_SPECTRUM_AGENTS",
    "nesting_depth",
]

MAX_SCENARIO_BYTES = 64 * 2**20
"""Largest scenario (or grid) file: 64 MiB (a 10⁵-agent edge list is about 1.5 MB)."""

MAX_BUNDLE_BYTES = 1024 * 2**20
"""Largest bundle file ``certify check`` reads: 1 GiB."""

MAX_DEPTH = 32
"""Deepest nesting of arrays and tables in a scenario, or of JSON values in a bundle."""

MAX_NUMBER_CHARS = 200
"""Longest text of one scenario number (``"-2.5e-3"``, ``"1/3"``)."""

MAX_EXPONENT = 100
"""Largest |e| in a decimal exponent ``1e-e``, checked on the text before the exact value
is built (``1e999999999`` would otherwise take forever)."""

MAX_MAGNITUDE_EXP10 = 30
"""Scenario numbers satisfy 10⁻³⁰ ≤ |x| ≤ 10³⁰ (or x = 0): the float search must be able
to represent them and their products without overflow."""

MAX_WITNESS_DIGITS = 50_000
"""Longest numerator or denominator in a bundle witness.  Exact products over a long
horizon carry denominators that grow like qᵗ, so this is above Python's default limit on
converting integer text (4300 digits); importing this module raises the interpreter's
limit to it (parsing 50,000 digits takes about 10 ms), and the readers check it first."""

MAX_AGENTS = 100_000
"""Most agents a scenario may have."""

MAX_EDGES = 2_000_000
"""Most edges a graph may have (checked before a family is generated)."""

MAX_DENSE_LAPLACIAN = 1000
"""Most agents for a graph given as a dense ``laplacian`` matrix (use ``edges`` above)."""

MAX_STATE_DIM = 30
"""Largest state dimension n of one agent."""

MAX_INPUT_DIM = 30
"""Largest input dimension m of one agent."""

MAX_POLYTOPE_ROWS = 64
"""Most rows of a per-agent polytope ``u_H`` or ``w_H``."""

MAX_VERTEX_SUBSETS = 200_000
"""Largest C(rows, dim) for the exact vertex enumeration of a per-agent polytope."""

MAX_HORIZON = 1000
"""Longest MPC horizon N."""

MAX_STEPS = 100_000
"""Most simulation steps."""

MAX_EXACT_TIGHTENING_STATES = 400
"""Above this many agent states (M·n) the tube's tightened bounds are rigorous binary64
upper bounds (certify/trusted/tube/tightening_float.py) instead of exact sums."""

MAX_TUBE_STATES = 400
"""Largest M·n for the centralised tube scheme's exact polytope certificates (dense
rational Mn × Mn matrices)."""

MAX_TUBE_STATES_ELLIPSOID = 4000
"""Largest M·n for the tube scheme with a modal ellipsoid terminal set (its conditions are
O(M) scalar inequalities; the tightening runs in binary64 with error bounds above
MAX_EXACT_TIGHTENING_STATES, in O(M²·n) memory)."""

MAX_REFERENCE_DIGITS = 2_000_000_000
"""Most decimal digits of the corrected distributed scheme's exact reference trajectory
(M·(N+1)·n integers; about 1 GB)."""

MAX_TUBE_PROBLEM_ENTRIES = 4_000_000
"""Largest (N·M·p) × (N·M·m) of the centralised scheme's exact initial problem (its
dense constraint matrix over the stacked corrections c)."""

MAX_LOCAL_VARIABLES = 200
"""Largest N·m of one agent's local problem in the distributed scheme (its exact KKT
system is dense in N·m)."""

MAX_SIM_WORK = 50_000_000
"""Largest steps · M · N of a simulation (one local problem per agent and step)."""

MAX_TAIL_TERMS = 5000
"""Most exact terms before a geometric tail bound (a bundle witness ``terms``)."""

MAX_CONTRACTION_K = 2000
"""Largest power k in a contraction witness ‖ΠΦ^k‖∞ < 1 (a bundle witness ``k``)."""


if 0 < sys.get_int_max_str_digits() < MAX_WITNESS_DIGITS:
    sys.set_int_max_str_digits(MAX_WITNESS_DIGITS)


def nesting_depth(value: Any, *, limit: int = MAX_DEPTH) -> int:
    """The nesting depth of lists and dicts in ``value``, computed without recursion;
    stops counting once ``limit + 1`` is reached (so the cost is bounded by the size)."""
    best = 0
    stack: list[tuple[Any, int]] = [(value, 0)]
    while stack:
        v, d = stack.pop()
        if isinstance(v, dict | list | tuple):
            d += 1
            if d > best:
                best = d
                if best > limit:
                    return best
            stack.extend((x, d) for x in (v.values() if isinstance(v, dict) else v))
    return best


MAX_EXACT_SPECTRUM_AGENTS = 200
"""Most agents for which the checker re-runs an exact-inertia spectral enclosure (exact
LDLᵀ fills in on expanders: a 3-regular graph of 500 agents takes 41 s, of 1000 more
than 120 s); above, the enclosure must be proved by Rump's criterion, so no witness can
steer the check into an elimination that does not finish."""
