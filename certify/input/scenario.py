"""Scenario files (SPEC §11): reading, validation at the boundary, canonical form.

Every number is read exactly: TOML integers, TOML floats (tomllib hands us the decimal
*text*), and strings holding a rational or decimal (``"1/3"``, ``"-2.5e-3"``).  Any
malformed input raises :class:`~certify.trusted.errors.ScenarioError` naming the field and what
was expected; the command line turns it into one line and exit code 2.  A scenario that
is well formed but fails a check (a disconnected graph, a gain that does not stabilise)
is *valid*: it becomes FAIL certificates, not an error.

Beyond SPEC §11 the format has one optional top-level key, ``audit = "thesis"``, which
adds the published-design audit (certificates ending in ``.as_published``, SPEC §9).
"""

from __future__ import annotations

import hashlib
import json
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

import networkx as nx

from certify.trusted.errors import ScenarioError
from certify.trusted.exact import (
    Matrix,
    format_rational,
    from_rows,
    identity,
    inertia,
    is_symmetric,
    parse_rational,
)

__all__ = [
    "Scenario",
    "load_scenario",
    "loads_scenario",
    "loads_document",
    "scenario_from_dict",
    "canonical_json",
    "scenario_sha256",
    "scenario_to_toml",
    "DISTURBANCE_FAMILIES",
    "GRAPH_FAMILIES",
]

DISTURBANCE_FAMILIES = ("random", "vertex", "adversarial")
GRAPH_FAMILIES = ("path", "cycle", "star", "complete", "grid")
_NAME = re.compile(r"^[A-Za-z0-9_.-]{1,100}$")


class _TomlFloat(str):
    """The decimal text of a TOML float, kept so that it can be read exactly."""


@dataclass(frozen=True, slots=True)
class Scenario:
    """A validated scenario; all numbers exact.

    ``canonical`` is the scenario as a plain dict with every number a ``"p/q"`` string
    (what a bundle stores and hashes); the other attributes are its parsed values.
    """

    name: str
    description: str
    protocol: str
    A: Matrix
    B: Matrix
    laplacian: Matrix
    graph_form: str
    u_H: Matrix
    u_h: tuple[Fraction, ...]
    u_is_box: bool
    w_H: Matrix | None
    w_h: tuple[Fraction, ...] | None
    Q: Matrix | None
    R: Matrix | None
    epsilon: Fraction | None
    K: Matrix | None
    P: Matrix | None
    horizon: int
    x0: Matrix
    S2: Matrix | None
    beta_s: Fraction | None
    delta: tuple[Fraction, ...] | None
    steps: int
    disturbances: tuple[str, ...]
    seed: int
    audit: bool
    canonical: dict[str, Any] = field(repr=False, compare=False)

    @property
    def n(self) -> int:
        """State dimension of one agent."""
        return len(self.A)

    @property
    def m(self) -> int:
        """Input dimension of one agent."""
        return len(self.B[0])

    @property
    def agents(self) -> int:
        """Number of agents M."""
        return len(self.laplacian)

    @property
    def sha256(self) -> str:
        """sha256 of the canonical JSON form."""
        return scenario_sha256(self.canonical)


# --------------------------------------------------------------------------- numbers


def _number(value: Any, where: str, *, integer: bool = False) -> Fraction:
    if isinstance(value, bool):
        raise ScenarioError(where, f"expected a number, got the boolean {value!r}")
    if isinstance(value, int):
        return Fraction(value)
    if isinstance(value, Fraction):
        if integer and value.denominator != 1:
            raise ScenarioError(where, f"expected an integer, got {format_rational(value)}")
        return value
    if isinstance(value, str):
        text = str(value)
        low = text.strip().lower().lstrip("+-")
        if low in {"nan", "inf", "infinity"}:
            raise ScenarioError(where, f"expected a finite number, got {text}")
        try:
            q = parse_rational(text)
        except ValueError:
            raise ScenarioError(where, f'expected a number (e.g. 3, -2.5e-3 or "1/3"), got {text!r}') from None
        if integer and (q.denominator != 1 or isinstance(value, _TomlFloat)):
            raise ScenarioError(where, f"expected an integer, got {text}")
        return q
    if isinstance(value, float):  # only from dicts built in Python, never from TOML
        if value != value or value in (float("inf"), float("-inf")):
            raise ScenarioError(where, f"expected a finite number, got {value!r}")
        return Fraction(repr(value))
    raise ScenarioError(where, f"expected a number, got {type(value).__name__} {value!r}")


def _positive(value: Any, where: str) -> Fraction:
    q = _number(value, where)
    if q <= 0:
        raise ScenarioError(where, f"must be positive, got {format_rational(q)}")
    return q


def _integer(value: Any, where: str, *, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | str | Fraction):
        raise ScenarioError(where, f"expected an integer, got {value!r}")
    q = _number(value, where, integer=True)
    if q < minimum:
        raise ScenarioError(where, f"must be an integer ≥ {minimum}, got {format_rational(q)}")
    return int(q)


def _vector(value: Any, where: str, length: int | None = None) -> tuple[Fraction, ...]:
    if not isinstance(value, list) or not value:
        raise ScenarioError(where, f"expected a non-empty list of numbers, got {value!r}")
    vec = tuple(_number(v, f"{where}[{i}]") for i, v in enumerate(value))
    if length is not None and len(vec) != length:
        raise ScenarioError(where, f"expected {length} entries, got {len(vec)}")
    return vec


def _matrix(value: Any, where: str) -> Matrix:
    if not isinstance(value, list) or not value or not all(isinstance(r, list) for r in value):
        raise ScenarioError(where, "expected a matrix as a non-empty list of rows, e.g. [[1, 0], [0, 1]]")
    widths = {len(r) for r in value}
    if len(widths) != 1 or 0 in widths:
        raise ScenarioError(where, f"rows have different lengths {sorted(widths)}; every row needs the same")
    return from_rows([_number(v, f"{where}[{i}][{j}]") for j, v in enumerate(r)] for i, r in enumerate(value))


def _dims(m: Matrix) -> str:
    return f"{len(m)}×{len(m[0])}"


def _shape(m: Matrix, where: str, rows: int, cols: int, why: str) -> None:
    if (len(m), len(m[0])) != (rows, cols):
        raise ScenarioError(where, f"is {_dims(m)}; {why}, so it must be {rows}×{cols}")


def _symmetric(m: Matrix, where: str) -> None:
    if len(m) != len(m[0]):
        raise ScenarioError(where, f"must be square, got {_dims(m)}")
    if not is_symmetric(m):
        i, j = next((i, j) for i in range(len(m)) for j in range(i) if m[i][j] != m[j][i])
        raise ScenarioError(
            where,
            f"must be symmetric; entry [{i}][{j}] = {format_rational(m[i][j])} but [{j}][{i}] = {format_rational(m[j][i])}",
        )


# --------------------------------------------------------------------------- sections


def _section(doc: Mapping[str, Any], key: str, *, required: bool) -> dict[str, Any] | None:
    if key not in doc:
        if required:
            raise ScenarioError(f"[{key}]", "missing section")
        return None
    sec = doc[key]
    if not isinstance(sec, dict):
        raise ScenarioError(key, f"expected a table [{key}], got {type(sec).__name__}")
    return sec


def _no_unknown(sec: Mapping[str, Any], allowed: Sequence[str], where: str) -> None:
    unknown = sorted(set(sec) - set(allowed))
    if unknown:
        prefix = f"{where}." if where else ""
        raise ScenarioError(
            f"{prefix}{unknown[0]}",
            f"unknown key (allowed here: {', '.join(sorted(allowed))})",
        )


def _laplacian_from_graph(g: dict[str, Any]) -> tuple[Matrix, str, dict[str, Any]]:
    forms = [k for k in ("laplacian", "edges", "family") if k in g]
    if len(forms) != 1:
        raise ScenarioError(
            "graph",
            "give exactly one of laplacian, edges or family" + (f" (got {', '.join(forms)})" if forms else ""),
        )
    form = forms[0]
    if form == "laplacian":
        _no_unknown(g, ["laplacian"], "graph")
        lap = _matrix(g["laplacian"], "graph.laplacian")
        _symmetric(lap, "graph.laplacian")
        size = len(lap)
        if size < 2:
            raise ScenarioError("graph.laplacian", "needs at least 2 agents")
        for i in range(size):
            for j in range(size):
                if i != j and lap[i][j] > 0:
                    raise ScenarioError(
                        "graph.laplacian",
                        f"off-diagonal entry [{i}][{j}] = {format_rational(lap[i][j])} is "
                        "positive; a Laplacian has non-positive off-diagonal entries",
                    )
            if sum(lap[i]) != 0:
                raise ScenarioError(
                    "graph.laplacian",
                    f"row {i} sums to {format_rational(sum(lap[i]))}; Laplacian rows sum to 0",
                )
        return lap, form, {"laplacian": [[format_rational(v) for v in r] for r in lap]}
    if form == "edges":
        _no_unknown(g, ["edges", "agents"], "graph")
        edges = g["edges"]
        if not isinstance(edges, list) or not edges:
            raise ScenarioError("graph.edges", "expected a non-empty list of [i, j] pairs")
        pairs: list[tuple[int, int]] = []
        for k, e in enumerate(edges):
            if not isinstance(e, list) or len(e) != 2 or not all(isinstance(v, int) and not isinstance(v, bool) for v in e):
                raise ScenarioError(f"graph.edges[{k}]", f"expected a pair of integers, got {e!r}")
            i, j = e
            if i < 1 or j < 1:
                raise ScenarioError(f"graph.edges[{k}]", f"agent indices are 1-based, got {e!r}")
            if i == j:
                raise ScenarioError(f"graph.edges[{k}]", f"self loop at agent {i}")
            pairs.append((min(i, j), max(i, j)))
        top = max(j for _, j in pairs)
        size = top
        if "agents" in g:
            size = _integer(g["agents"], "graph.agents", minimum=2)
            if top > size:
                raise ScenarioError("graph.edges", f"names agent {top} but graph.agents = {size}")
        if size < 2:
            raise ScenarioError("graph.edges", "needs at least 2 agents")
        seen: set[tuple[int, int]] = set()
        for k, p in enumerate(pairs):
            if p in seen:
                raise ScenarioError(f"graph.edges[{k}]", f"edge {list(p)} is listed twice")
            seen.add(p)
        rows = [[0] * size for _ in range(size)]
        for i, j in pairs:
            rows[i - 1][j - 1] = rows[j - 1][i - 1] = -1
            rows[i - 1][i - 1] += 1
            rows[j - 1][j - 1] += 1
        canon: dict[str, Any] = {"edges": [list(p) for p in pairs]}
        if "agents" in g:
            canon["agents"] = size
        return from_rows(rows), form, canon
    _no_unknown(g, ["family", "agents"], "graph")
    fam = g["family"]
    if fam not in GRAPH_FAMILIES:
        raise ScenarioError("graph.family", f"unknown family {fam!r} (expected one of {', '.join(GRAPH_FAMILIES)})")
    if "agents" not in g:
        raise ScenarioError("graph.agents", f"required with family = {fam!r}")
    if fam == "grid":
        dims = g["agents"]
        if not isinstance(dims, list) or len(dims) != 2:
            raise ScenarioError("graph.agents", "a grid needs agents = [rows, cols]")
        r = _integer(dims[0], "graph.agents[0]", minimum=1)
        c = _integer(dims[1], "graph.agents[1]", minimum=1)
        if r * c < 2:
            raise ScenarioError("graph.agents", "a grid needs at least 2 agents")
        graph = nx.convert_node_labels_to_integers(nx.grid_2d_graph(r, c), ordering="sorted")
        canon = {"family": fam, "agents": [r, c]}
    else:
        size = _integer(g["agents"], "graph.agents", minimum=2 if fam != "cycle" else 3)
        builders = {
            "path": nx.path_graph,
            "cycle": nx.cycle_graph,
            "star": lambda k: nx.star_graph(k - 1),
            "complete": nx.complete_graph,
        }
        graph = builders[fam](size)
        canon = {"family": fam, "agents": size}
    lap_np = nx.laplacian_matrix(graph, nodelist=sorted(graph.nodes)).toarray()
    return from_rows([[int(v) for v in row] for row in lap_np]), form, canon


def _polytope(
    sec: Mapping[str, Any], prefix: str, dim: int, what: str
) -> tuple[Matrix, tuple[Fraction, ...], bool, dict[str, Any]] | None:
    key_inf, key_H, key_h = f"{prefix}_inf", f"{prefix}_H", f"{prefix}_h"
    has_inf = key_inf in sec
    has_poly = key_H in sec or key_h in sec
    if has_inf and has_poly:
        raise ScenarioError(f"bounds.{key_inf}", f"give either {key_inf} or {key_H}/{key_h}, not both")
    if has_inf:
        raw = sec[key_inf]
        if isinstance(raw, list):
            bound = _vector(raw, f"bounds.{key_inf}", dim)
            for i, b in enumerate(bound):
                if b <= 0:
                    raise ScenarioError(f"bounds.{key_inf}[{i}]", f"must be positive, got {format_rational(b)}")
        else:
            bound = (_positive(raw, f"bounds.{key_inf}"),) * dim
        eye = identity(dim)
        H = tuple(eye) + tuple(tuple(-v for v in r) for r in eye)
        h = bound + bound
        canon: dict[str, Any] = {key_inf: [format_rational(b) for b in bound]}
        return H, h, True, canon
    if has_poly:
        if key_H not in sec or key_h not in sec:
            raise ScenarioError(f"bounds.{key_H}", f"{key_H} and {key_h} go together")
        H = _matrix(sec[key_H], f"bounds.{key_H}")
        if len(H[0]) != dim:
            raise ScenarioError(f"bounds.{key_H}", f"has {len(H[0])} columns; {what} has dimension {dim}")
        h = _vector(sec[key_h], f"bounds.{key_h}", len(H))
        for i, b in enumerate(h):
            if b <= 0:
                raise ScenarioError(
                    f"bounds.{key_h}[{i}]",
                    f"must be positive so that 0 is in the interior, got {format_rational(b)}",
                )
        canon = {
            key_H: [[format_rational(v) for v in r] for r in H],
            key_h: [format_rational(v) for v in h],
        }
        return H, h, False, canon
    return None


def _fmt_matrix(m: Matrix) -> list[list[str]]:
    return [[format_rational(v) for v in r] for r in m]


# --------------------------------------------------------------------------- entry points


def scenario_from_dict(doc: Mapping[str, Any]) -> Scenario:
    """Validate a scenario given as a (TOML-shaped) mapping.

    Raises
    ------
    ScenarioError
        naming the first offending field.
    """
    if not isinstance(doc, Mapping):
        raise ScenarioError("", "a scenario is a TOML table")
    top = [
        "name",
        "description",
        "protocol",
        "audit",
        "agents",
        "graph",
        "bounds",
        "design",
        "mpc",
        "initial",
        "dmpc",
        "simulation",
    ]
    _no_unknown(doc, top, "")
    if "name" not in doc:
        raise ScenarioError("name", "missing (a name made of [A-Za-z0-9_.-])")
    name = doc["name"]
    if not isinstance(name, str) or not _NAME.match(name) or name in {".", ".."}:
        raise ScenarioError("name", f"{name!r} is not a safe name (use 1–100 characters of A-Z a-z 0-9 _ . -)")
    description = doc.get("description", "")
    if not isinstance(description, str):
        raise ScenarioError("description", "expected a string")
    protocol = doc.get("protocol", "tube")
    if protocol not in ("tube", "dmpc"):
        raise ScenarioError("protocol", f'expected "tube" or "dmpc", got {protocol!r}')
    audit_raw = doc.get("audit", "none")
    if audit_raw not in ("none", "thesis"):
        raise ScenarioError("audit", f'expected "thesis" or "none", got {audit_raw!r}')

    agents = _section(doc, "agents", required=True)
    assert agents is not None
    _no_unknown(agents, ["A", "B"], "agents")
    for k in ("A", "B"):
        if k not in agents:
            raise ScenarioError(f"agents.{k}", "missing")
    A = _matrix(agents["A"], "agents.A")
    if len(A) != len(A[0]):
        raise ScenarioError("agents.A", f"must be square, got {_dims(A)}")
    n = len(A)
    B = _matrix(agents["B"], "agents.B")
    if len(B) != n:
        raise ScenarioError("agents.B", f"has {len(B)} rows; A is {n}×{n}, so B needs {n}")
    m = len(B[0])

    graph = _section(doc, "graph", required=True)
    assert graph is not None
    lap, graph_form, graph_canon = _laplacian_from_graph(graph)
    size = len(lap)

    bounds = _section(doc, "bounds", required=True)
    assert bounds is not None
    _no_unknown(bounds, ["u_inf", "u_H", "u_h", "w_inf", "w_H", "w_h"], "bounds")
    u = _polytope(bounds, "u", m, "the input")
    if u is None:
        raise ScenarioError("bounds.u_inf", "missing (or give u_H and u_h)")
    u_H, u_h, u_box, u_canon = u
    w = _polytope(bounds, "w", n, "the state")
    if protocol == "tube" and w is None:
        raise ScenarioError("bounds.w_inf", "missing: the tube scheme needs a disturbance bound")
    if protocol == "dmpc" and w is not None:
        raise ScenarioError("bounds.w_inf", 'not used by protocol = "dmpc" (undisturbed, SPEC §6); remove it')
    w_H, w_h, w_canon = (w[0], w[1], w[3]) if w is not None else (None, None, {})

    design = _section(doc, "design", required=True)
    assert design is not None
    _no_unknown(design, ["Q", "R", "epsilon", "K", "P"], "design")
    Q = R = K = P = None
    epsilon = None
    if protocol == "tube" or "Q" in design or "R" in design:
        for k in ("Q", "R"):
            if k not in design:
                raise ScenarioError(f"design.{k}", "missing (Q and R are always given)")
        Q = _matrix(design["Q"], "design.Q")
        _shape(Q, "design.Q", n, n, f"A is {n}×{n}")
        _symmetric(Q, "design.Q")
        if inertia(Q)[1] > 0:
            raise ScenarioError("design.Q", "must be positive semidefinite (it has a negative eigenvalue)")
        R = _matrix(design["R"], "design.R")
        _shape(R, "design.R", m, m, f"B has {m} column(s)")
        _symmetric(R, "design.R")
        if inertia(R)[0] != m:
            raise ScenarioError("design.R", "must be positive definite")
    if "epsilon" in design and "K" in design:
        raise ScenarioError("design", "give epsilon (design a gain) or K (certify a gain), not both")
    if "epsilon" in design:
        epsilon = _positive(design["epsilon"], "design.epsilon")
        if "P" in design:
            raise ScenarioError("design.P", "P goes with a given K, not with epsilon")
    elif "K" in design:
        K = _matrix(design["K"], "design.K")
        _shape(K, "design.K", m, n, f"u_i = K Σ(x_i − x_j) maps R^{n} to R^{m}")
        if "P" in design:
            P = _matrix(design["P"], "design.P")
            _shape(P, "design.P", n, n, f"A is {n}×{n}")
            _symmetric(P, "design.P")
    else:
        raise ScenarioError("design.epsilon", "missing: give epsilon (design K) or K (certify it)")
    if protocol == "dmpc" and K is None:
        raise ScenarioError("design.K", 'protocol = "dmpc" certifies a given gain K')

    mpc = _section(doc, "mpc", required=True)
    assert mpc is not None
    _no_unknown(mpc, ["horizon"], "mpc")
    if "horizon" not in mpc:
        raise ScenarioError("mpc.horizon", "missing")
    horizon = _integer(mpc["horizon"], "mpc.horizon", minimum=1)

    initial = _section(doc, "initial", required=True)
    assert initial is not None
    _no_unknown(initial, ["x0"], "initial")
    if "x0" not in initial:
        raise ScenarioError("initial.x0", "missing")
    x0 = _matrix(initial["x0"], "initial.x0")
    if len(x0) != size:
        raise ScenarioError("initial.x0", f"has {len(x0)} rows; the graph has {size} agents, so it needs {size}")
    if len(x0[0]) != n:
        raise ScenarioError("initial.x0", f"rows have {len(x0[0])} entries; the state dimension is {n}")

    dmpc = _section(doc, "dmpc", required=False)
    S2 = beta = None
    delta = None
    dmpc_canon: dict[str, Any] = {}
    if protocol == "dmpc":
        if dmpc is None:
            raise ScenarioError("[dmpc]", 'missing section: protocol = "dmpc" needs S2, beta_s, delta')
        _no_unknown(dmpc, ["S2", "beta_s", "delta"], "dmpc")
        for k in ("S2", "beta_s", "delta"):
            if k not in dmpc:
                raise ScenarioError(f"dmpc.{k}", "missing")
        S2 = _matrix(dmpc["S2"], "dmpc.S2")
        _shape(S2, "dmpc.S2", n, n, f"A is {n}×{n}")
        _symmetric(S2, "dmpc.S2")
        beta = _positive(dmpc["beta_s"], "dmpc.beta_s")
        if isinstance(dmpc["delta"], list):
            delta = _vector(dmpc["delta"], "dmpc.delta", size)
            for i, d in enumerate(delta):
                if d <= 0:
                    raise ScenarioError(f"dmpc.delta[{i}]", f"must be positive, got {format_rational(d)}")
        else:
            delta = (_positive(dmpc["delta"], "dmpc.delta"),) * size
        dmpc_canon = {
            "S2": _fmt_matrix(S2),
            "beta_s": format_rational(beta),
            "delta": [format_rational(d) for d in delta],
        }
    elif dmpc is not None:
        raise ScenarioError("[dmpc]", 'only allowed with protocol = "dmpc"')

    sim = _section(doc, "simulation", required=False) or {}
    _no_unknown(sim, ["steps", "disturbances", "seed"], "simulation")
    steps = _integer(sim.get("steps", 60), "simulation.steps", minimum=1)
    if protocol == "dmpc" and sim.get("disturbances"):
        raise ScenarioError("simulation.disturbances", 'not used by protocol = "dmpc" (undisturbed, SPEC §6); remove it')
    dist = sim.get("disturbances", list(DISTURBANCE_FAMILIES) if protocol == "tube" else [])
    if not isinstance(dist, list) or not all(isinstance(d, str) for d in dist):
        raise ScenarioError("simulation.disturbances", "expected a list of family names")
    for i, d in enumerate(dist):
        if d not in DISTURBANCE_FAMILIES:
            raise ScenarioError(
                f"simulation.disturbances[{i}]",
                f"unknown family {d!r} (expected {', '.join(DISTURBANCE_FAMILIES)})",
            )
    if len(set(dist)) != len(dist):
        raise ScenarioError("simulation.disturbances", "lists a family twice")
    seed = _integer(sim.get("seed", 0), "simulation.seed", minimum=0)

    design_canon: dict[str, Any] = {}
    if Q is not None and R is not None:
        design_canon.update(Q=_fmt_matrix(Q), R=_fmt_matrix(R))
    if epsilon is not None:
        design_canon["epsilon"] = format_rational(epsilon)
    if K is not None:
        design_canon["K"] = _fmt_matrix(K)
    if P is not None:
        design_canon["P"] = _fmt_matrix(P)
    canonical: dict[str, Any] = {
        "name": name,
        "description": description,
        "protocol": protocol,
        "audit": audit_raw,
        "agents": {"A": _fmt_matrix(A), "B": _fmt_matrix(B)},
        "graph": graph_canon,
        "bounds": {**u_canon, **w_canon},
        "design": design_canon,
        "mpc": {"horizon": horizon},
        "initial": {"x0": _fmt_matrix(x0)},
        "simulation": {"steps": steps, "disturbances": list(dist), "seed": seed},
    }
    if dmpc_canon:
        canonical["dmpc"] = dmpc_canon
    return Scenario(
        name=name,
        description=description,
        protocol=protocol,
        A=A,
        B=B,
        laplacian=lap,
        graph_form=graph_form,
        u_H=u_H,
        u_h=u_h,
        u_is_box=u_box,
        w_H=w_H,
        w_h=w_h,
        Q=Q,
        R=R,
        epsilon=epsilon,
        K=K,
        P=P,
        horizon=horizon,
        x0=x0,
        S2=S2,
        beta_s=beta,
        delta=delta,
        steps=steps,
        disturbances=tuple(dist),
        seed=seed,
        audit=audit_raw == "thesis",
        canonical=canonical,
    )


def loads_document(text: str, *, where: str = "TOML") -> dict[str, Any]:
    """Parse TOML text without validating it, keeping every float's decimal text exact."""
    try:
        return tomllib.loads(text, parse_float=_TomlFloat)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(where, f"syntax error: {exc}") from None


def loads_scenario(text: str) -> Scenario:
    """Parse and validate scenario TOML text (numbers exact)."""
    return scenario_from_dict(loads_document(text))


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(str(p), "no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(str(p), f"cannot be read: {exc}") from None
    return loads_scenario(text)


def canonical_json(canonical: Mapping[str, Any]) -> str:
    """The canonical JSON text of a scenario (sorted keys, no spaces)."""
    return json.dumps(canonical, sort_keys=True, separators=(",", ":"), ensure_ascii=False)


def scenario_sha256(canonical: Mapping[str, Any]) -> str:
    """sha256 hex digest of :func:`canonical_json`."""
    return hashlib.sha256(canonical_json(canonical).encode("utf-8")).hexdigest()


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, Fraction):
        return json.dumps(format_rational(v))
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def scenario_to_toml(doc: Mapping[str, Any], *, header: str = "") -> str:
    """A scenario document (e.g. a canonical form) as TOML text that :func:`loads_scenario`
    reads back to the same scenario.  ``header`` lines become comments."""
    lines = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []
    for k, v in doc.items():
        if not isinstance(v, Mapping):
            lines.append(f"{k} = {_toml_value(v)}")
    for k, v in doc.items():
        if isinstance(v, Mapping):
            lines.append("")
            lines.append(f"[{k}]")
            for kk, vv in v.items():
                lines.append(f"{kk} = {_toml_value(vv)}")
    return "\n".join(lines) + "\n"
