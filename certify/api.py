"""The Python interface: build a scenario from arrays and a graph, certify it, look at
the result, check it, write its report.

Everything goes through the same path as ``certify run``: the arrays become a scenario
document, validated by the one definition of a valid scenario (docs/theory.md §2.6: a
float becomes the exact rational of its shortest decimal text), and the bundle is the
same JSON that ``certify check`` re-verifies.

Examples
--------
>>> import networkx as nx
>>> import numpy as np
>>> from certify import Scenario, certify
>>> s = Scenario.from_arrays(
...     A=np.array([[0.0, 1.0], [-1.0, 0.0]]), B=np.array([[0.5], [0.5]]),
...     graph=nx.path_graph(4), u_inf=0.1, w_inf=0.003,
...     Q=np.diag([2.0, 1.0]), R=[[1.0]], epsilon=0.001, horizon=10,
...     x0=[[-0.08, 0.11], [0.12, -0.08], [-0.09, -0.14], [-0.12, 0.04]], name="oscillators")
>>> s.agents, s.protocol
(4, 'tube')
"""

from __future__ import annotations

import html
import json
import numbers
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

from certify.input.scenario import Draft, loads_scenario, read_scenario, refuse_tool_fields
from certify.input.scenario import Scenario as _ScenarioData
from certify.trusted.checker import check_bundle
from certify.trusted.core.errors import ScenarioError
from certify.trusted.core.jsonio import read_json_file
from certify.trusted.core.scenario import SECTION_KEYS

__all__ = ["Scenario", "Bundle", "certify", "limits"]


def _num(v: Any) -> Any:
    """A number as the scenario reader takes it: ints stay ints, floats become their
    shortest decimal text (read exactly), strings ("1/3") pass through."""
    if isinstance(v, bool):
        raise TypeError("a boolean is not a number")
    if isinstance(v, int):
        return v
    if isinstance(v, str):
        return v
    try:
        import numpy as np

        if isinstance(v, np.integer):
            return int(v)
    except ImportError:  # pragma: no cover
        pass
    f = float(v)
    return int(f) if f.is_integer() and abs(f) < 2**53 else repr(f)


def _field_sections() -> dict[str, str]:
    """Each key of a scenario file's sections, with its section (the reader's own table)."""

    return {key: section for section, keys in SECTION_KEYS.items() for key in keys if section != "initial"}


def _plain(v: Any, where: str) -> Any:
    """A value as a scenario document holds it: numpy arrays and scalars become lists and
    Python numbers, floats their shortest decimal text; anything else a ScenarioError
    naming ``where``."""

    if isinstance(v, bool | str | Fraction):
        return v
    if hasattr(v, "tolist") and not isinstance(v, list | tuple):  # numpy array or scalar
        v = v.tolist()
        if isinstance(v, bool | str):
            return v
    if isinstance(v, numbers.Integral):
        return int(v)
    if isinstance(v, numbers.Complex) and not isinstance(v, numbers.Real):
        raise ScenarioError(where, f"expected a real number, got the complex {v!r}")
    if isinstance(v, numbers.Real):
        return _num(float(v))
    if isinstance(v, Mapping):
        return {str(k): _plain(x, f"{where}.{k}") for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_plain(x, f"{where}[{i}]") for i, x in enumerate(v)]
    raise ScenarioError(where, f"expected a number, a list or an array, got {type(v).__name__}")


def _section_value(section: str, key: str, value: Any) -> Any:
    """One field of a section; a ``topologies`` entry may be a graph in any form ``graph``
    takes."""
    if section == "network" and key == "topologies" and isinstance(value, list | tuple):
        return [
            dict(_plain(g, f"network.topologies[{i}]")) if isinstance(g, Mapping) else _graph_section(g)
            for i, g in enumerate(value)
        ]
    return _plain(value, f"{section}.{key}")


def _mat(m: Any) -> list[list[Any]]:
    rows = m.tolist() if hasattr(m, "tolist") else m
    return [[_num(v) for v in (r if isinstance(r, Iterable) and not isinstance(r, str) else [r])] for r in rows]


def _graph_error(message: str) -> ScenarioError:
    return ScenarioError("graph", message)


def _sparse_section(lap: Any) -> dict[str, Any]:
    """A scipy sparse Laplacian as an edge list with weights (never densified): the
    off-diagonal entries symmetric and non-positive, every row summing to 0, each entry
    read as the exact rational of its shortest decimal text (as a float in a file)."""

    from scipy import sparse

    if lap.ndim != 2 or lap.shape[0] != lap.shape[1]:
        raise _graph_error(f"a sparse Laplacian must be square, got shape {lap.shape}")
    coo = sparse.coo_matrix(lap)
    coo.sum_duplicates()
    entries: dict[tuple[int, int], Any] = {}
    rowsum: dict[int, Fraction] = {}
    for i, j, v in zip(coo.row.tolist(), coo.col.tolist(), coo.data.tolist(), strict=True):
        if v != v or v in (float("inf"), float("-inf")):
            raise _graph_error(f"entry [{i}][{j}] of the sparse Laplacian is not a finite number")
        if v != 0:
            entries[(i, j)] = _num(v)
            rowsum[i] = rowsum.get(i, Fraction(0)) + Fraction(str(entries[(i, j)]))
    edges, weights = [], []
    for (i, j), v in entries.items():
        if i == j:
            continue
        if entries.get((j, i)) != v:
            raise _graph_error(
                f"the sparse Laplacian is not symmetric: entry [{i}][{j}] = {v} but [{j}][{i}] = "
                f"{entries.get((j, i), 0)}; the schemes are proved for undirected graphs only"
            )
        if Fraction(str(v)) > 0:
            raise _graph_error(
                f"off-diagonal entry [{i}][{j}] = {v} is positive; a Laplacian has non-positive off-diagonal entries"
            )
        if i < j:
            edges.append([i + 1, j + 1])
            w = -Fraction(str(v))
            weights.append(int(w) if w.denominator == 1 else str(w))
    for i, total in sorted(rowsum.items()):
        if total != 0:
            raise _graph_error(f"row {i} of the sparse Laplacian sums to {total}; Laplacian rows sum to 0")
    sec: dict[str, Any] = {"agents": int(lap.shape[0]), "edges": edges}
    if any(w != 1 for w in weights):
        sec["weights"] = weights
    return sec


def _graph_section(graph: Any) -> dict[str, Any]:
    """A ``[graph]`` section from what :meth:`Scenario.from_arrays` accepts.

    A networkx graph: agent i is the i-th node in the graph's node order
    (``list(graph.nodes)``; messages count agents from 1), the edge attribute
    ``weight`` if any.  Directed graphs, parallel edges and self loops are refused: the
    schemes are proved for undirected simple graphs, and certifying the undirected
    version of a directed network would certify a network the user did not give.
    Also: a ``[graph]`` section as a mapping, a list of 1-based edges, a dense
    Laplacian (recognised by its negative entries) or a scipy sparse Laplacian.
    """
    if isinstance(graph, Mapping):
        return dict(graph)
    if hasattr(graph, "nodes") and hasattr(graph, "edges") and hasattr(graph, "is_directed"):
        if graph.is_directed():
            raise _graph_error(
                f"a directed graph ({type(graph).__name__}) was given; the schemes are proved for undirected graphs only. "
                "If every link works both ways, pass graph.to_undirected()"
            )
        nodes = list(graph.nodes)
        idx = {v: i + 1 for i, v in enumerate(nodes)}
        if graph.is_multigraph():
            for a, b in graph.edges():
                if graph.number_of_edges(a, b) > 1:
                    raise _graph_error(
                        f"parallel edges between nodes {a!r} and {b!r} (agents {idx[a]} and {idx[b]}); "
                        "give one edge with a weight instead"
                    )
        edges, weights = [], []
        for a, b, data in graph.edges(data=True):
            if a == b:
                raise _graph_error(f"self loop at node {a!r} (agent {idx[a]}); a Laplacian ignores self loops, remove it")
            i, j = sorted((idx[a], idx[b]))
            edges.append([i, j])
            weights.append(_num(data.get("weight", 1)))
        sec: dict[str, Any] = {"agents": len(nodes), "edges": edges}
        if any(w != 1 for w in weights):
            sec["weights"] = weights
        return sec
    try:
        from scipy import sparse

        if sparse.issparse(graph):
            return _sparse_section(graph)
    except ImportError:  # pragma: no cover
        pass
    rows = graph.tolist() if hasattr(graph, "tolist") else [list(r) for r in graph]
    if any(float(v) < 0 for r in rows for v in r):
        return {"laplacian": _mat(rows)}
    return {"edges": [[_num(v) for v in r] for r in rows]}


def _agents_section(A: Any, B: Any, system: Any, dt: Any) -> dict[str, Any]:
    """The ``[agents]`` section from A and B, or from a python-control model."""
    if system is None:
        if A is None or B is None:
            raise ScenarioError("agents.A", "give A and B, or system = a control.StateSpace")
        out = {"A": _plain(A, "agents.A"), "B": _plain(B, "agents.B")}
        if dt is not None:
            out["dt"] = _plain(dt, "agents.dt")
        return out
    if A is not None or B is not None:
        raise ScenarioError("agents.A", "give either A and B or system, not both")
    if not (hasattr(system, "A") and hasattr(system, "B") and hasattr(system, "dt")):
        raise ScenarioError("agents", f"system must be a control.StateSpace, got {type(system).__name__}")
    period = system.dt
    if period is None or period == 0:  # continuous time (python-control writes dt = 0)
        if dt is None:
            raise ScenarioError("agents.dt", "a continuous-time system needs dt, the zero-order hold's sampling period")
        return {"Ac": _mat(system.A), "Bc": _mat(system.B), "dt": _num(dt)}
    if dt is not None and period is not True and float(period) != float(dt):
        raise ScenarioError("agents.dt", f"the system is sampled at dt = {period}; dt = {dt} contradicts it")
    out = {"A": _mat(system.A), "B": _mat(system.B)}
    if period is not True:  # python-control's "discrete, period unspecified"
        out["dt"] = _num(period)
    return out


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (the same object ``certify run`` reads from TOML).

    Build one with :meth:`from_arrays`, :meth:`from_toml` or :meth:`load`.
    """

    data: _ScenarioData | Draft

    @classmethod
    def from_arrays(
        cls,
        *,
        graph: Any,
        x0: Any,
        system: Any = None,
        protocol: str = "tube",
        horizon: Any = 10,
        name: str = "scenario",
        description: str = "",
        audit: bool = False,
        dmpc: Mapping[str, Any] | None = None,
        simulation: Mapping[str, Any] | None = None,
        network: Mapping[str, Any] | None = None,
        **fields: Any,
    ) -> Scenario:
        """A scenario from numpy arrays (or nested lists) and a graph: every field of the
        scenario file, by its key.

        Parameters
        ----------
        graph : networkx.Graph, sequence of pairs, array_like or scipy sparse matrix
            An undirected networkx graph (agent i is the i-th node of ``graph.nodes``,
            counted from 1; directed graphs, parallel edges and self loops are refused),
            a list of 1-based edges, or a symmetric Laplacian (dense or scipy sparse).
        x0 : array_like
            One initial state per agent (M×n).
        system : control.StateSpace, optional
            Instead of A and B, a python-control state-space model (``pip install
            '.[control]'``): a discrete-time one gives A, B and its sampling period; a
            continuous-time one (dt = 0) is discretised by a rigorous zero-order hold with
            the period ``dt`` (docs/theory.md §2.7). Only A and B are used (C and D are
            outputs, not constrained).
        protocol : {"tube", "dmpc"}
            The centralised tube MPC (docs/theory.md §5) or the distributed MPC (§6).
        horizon : int
            The MPC horizon N (``[mpc] horizon``).
        name, description, audit
            As in a scenario file.
        dmpc, simulation, network : mapping, optional
            Whole ``[dmpc]``, ``[simulation]`` and ``[network]`` sections (their keys may
            also be given one by one; a ``topologies`` entry may be a networkx graph).
        **fields
            Any other key of a scenario file's sections, by its name (the one table the
            file reader uses, :data:`certify.trusted.core.scenario.SECTION_KEYS`):
            ``A, B, Ac, Bc, dt``; ``u_inf, u_H, u_h, w_inf, w_H, w_h, x_inf, x_H, x_h,
            relative_inf, relative_H, relative_h, relative_pairs``; ``Q, R, epsilon, K,
            P``; ``terminal``; ``variant, S2, beta_s, delta, theta, reference_start,
            rho``; ``steps, disturbances, seed``; ``failures, switching, topologies``.
            Numbers may be Python or numpy scalars, arrays or nested lists, ``"p/q"``
            strings or Fractions; a float is read as its shortest decimal text.

        Raises
        ------
        certify.trusted.core.errors.ScenarioError
            With the field (or the argument) named, exactly as for a scenario file: an
            unknown argument, a complex or non-numeric value, a wrong shape.
        """
        where = _field_sections()
        doc: dict[str, Any] = {"name": name, "protocol": protocol}
        if description:
            doc["description"] = description
        if audit:
            doc["audit"] = True
        agents = {k: fields.pop(k) for k in ("A", "B", "dt") if k in fields}
        if system is not None or "Ac" not in fields:
            doc["agents"] = _agents_section(agents.get("A"), agents.get("B"), system, agents.get("dt"))
        else:
            doc["agents"] = {k: _plain(v, f"agents.{k}") for k, v in agents.items()}
        doc["graph"] = _graph_section(graph)
        refuse_tool_fields(doc)
        doc.update(bounds={}, design={}, mpc={"horizon": _plain(horizon, "mpc.horizon")}, initial={"x0": _plain(x0, "x0")})
        for section, given in (("dmpc", dmpc), ("simulation", simulation), ("network", network)):
            if given is not None:
                if not isinstance(given, Mapping):
                    raise ScenarioError(
                        section, f"expected a mapping of the [{section}] section, got {type(given).__name__}"
                    )
                doc[section] = {str(k): _section_value(section, str(k), v) for k, v in given.items()}
        for key, value in fields.items():
            if key not in where:
                raise ScenarioError(
                    key, f"unknown argument (from_arrays takes the scenario file's keys: {', '.join(sorted(where))})"
                )
            section = where[key]
            if value is None:
                continue
            doc.setdefault(section, {})[key] = _section_value(section, key, value)
        return cls(read_scenario(doc))

    @classmethod
    def from_toml(cls, text: str) -> Scenario:
        """A scenario from the text of a scenario file (for a file, :meth:`load`)."""
        if isinstance(text, Path) or (
            isinstance(text, str) and "\n" not in text and "=" not in text and text.strip().endswith(".toml")
        ):
            raise ScenarioError(
                "TOML", f"{str(text)[:80]!r} looks like a path, not TOML text: did you mean Scenario.load(path)?"
            )
        return cls(loads_scenario(text))

    @classmethod
    def load(cls, path: str | Path) -> Scenario:
        """A scenario from a file."""
        from certify.input.scenario import load_scenario

        return cls(load_scenario(path))

    @property
    def agents(self) -> int:
        """M."""
        return int(self.data.graph.agents)

    @property
    def protocol(self) -> str:
        """ "tube" or "dmpc"."""
        return str(self.data.protocol)

    @property
    def name(self) -> str:
        """The scenario's name."""
        return str(self.data.name)


class Bundle:
    """The result of :func:`certify`: the same JSON as ``certificate.json``.

    Attributes
    ----------
    data : dict
        The bundle as a JSON-ready dict.
    """

    def __init__(self, data: dict[str, Any]) -> None:
        self.data = data

    @classmethod
    def load(cls, path: str | Path) -> Bundle:
        """A bundle from a ``certificate.json`` (strict JSON reading, as ``certify check``)."""

        return cls(read_json_file(path))

    @property
    def verdict(self) -> str:
        """ "CERTIFIED", "NOT CERTIFIED" or "INCONCLUSIVE"."""
        return str(self.data["verdict"])

    @property
    def certificates(self) -> list[dict[str, Any]]:
        """The certificates in catalogue order (id, status, margin, reason, witness, …)."""
        return list(self.data["certificates"])

    def __getitem__(self, ident: str) -> dict[str, Any]:
        for c in self.data["certificates"]:
            if c["id"] == ident:
                return dict(c)
        raise KeyError(ident)

    def check(self) -> bool:
        """Re-verify the bundle exactly (what ``certify check`` runs); True iff it passes."""

        return all(f.ok for f in check_bundle(self.data))

    def report(self, path: str | Path) -> Path:
        """Write the standalone HTML audit report."""
        from reports import write_report

        return Path(write_report(self.data, Path(path)))

    def to_json(self) -> str:
        """The bundle's JSON text."""
        return json.dumps(self.data, indent=1, ensure_ascii=False)

    def save(self, path: str | Path) -> Path:
        """Write ``certificate.json`` (atomically)."""
        from certify.bundle import write_json_atomic

        p = Path(path)
        write_json_atomic(p, self.data)
        return p

    def __repr__(self) -> str:
        bad = [c["id"] for c in self.data["certificates"] if c["status"] != "PASS"]
        return f"<Bundle {self.data['scenario'].get('name')!s}: {self.verdict}; not PASS: {', '.join(bad) or 'none'}>"

    def _repr_html_(self) -> str:
        rows = []
        for c in self.data["certificates"]:
            margin = "" if c.get("margin") is None else f"{c['margin']:.3g}"
            reason = html.escape(c.get("reason") or "")
            rows.append(
                f"<tr><td><code>{html.escape(c['id'])}</code></td><td>{c['status']}</td>"
                f"<td>{margin}</td><td>{reason}</td></tr>"
            )
        return (
            f"<p><b>{html.escape(self.verdict)}</b> — {html.escape(str(self.data['scenario'].get('name')))}</p>"
            "<table><tr><th>certificate</th><th>status</th><th>margin</th><th>reason</th></tr>" + "".join(rows) + "</table>"
        )


def certify(
    scenario: Scenario | str | Path,
    *,
    simulate: bool = True,
    progress: Callable[[str], None] | None = None,
) -> Bundle:
    """Certify a scenario: every certificate, the simulation cross-checks (unless
    ``simulate=False``), and the bundle that ``certify check`` re-verifies.

    Parameters
    ----------
    scenario : Scenario, str or Path
        A :class:`Scenario`, or the path of a scenario file.
    simulate : bool
        Run the simulations that cross-check the certificates (docs/theory.md §8).
    progress : callable, optional
        Called with a line of text at each step that takes a while.

    Returns
    -------
    Bundle
    """
    from certify.run import execute

    s = scenario if isinstance(scenario, Scenario) else Scenario.load(scenario)
    run = execute(
        s.data,
        command="certify.certify(scenario) (Python API)",
        simulate=simulate,
        not_simulated="simulate=False",
        progress=progress,
    )
    return Bundle(run.bundle)


def limits(
    scenario: Scenario,
    vary: str,
    *,
    over: str | None = None,
    value_range: tuple[Any, Any] | None = None,
    rel_tol: float = 0.01,
    out: str | Path = "limits-out",
    workers: int = 1,
    dask: str | None = None,
    progress: Callable[[str], None] | None = None,
) -> Any:
    """The certified limit of ``vary`` (``certify limits``; docs/usage.md): a
    :class:`certify.campaigns.limits.Limit` with the certified and the first failing probe
    (each with its bundle under ``out``), or with ``over`` a
    :class:`certify.campaigns.limits.Region` (the limit for each value of ``over``).

    Parameters
    ----------
    scenario : Scenario
        The base scenario.
    vary, over : str
        bounds.w_inf, bounds.u_inf, bounds.relative_inf, mpc.horizon, initial.scale or
        network.failures.
    value_range : pair, optional
        The values searched (default: from the scenario).
    rel_tol : float
        The relative width of the answer's bracket.
    out : path
        Where the probes' bundles, limits.json and limits.html go.
    workers, dask
        Probes at a time in a process pool, or on Dask ("local" or a scheduler address).
    """
    from certify.campaigns.limits import limits as find
    from certify.campaigns.limits import region

    data = scenario.data
    doc = data.document if isinstance(data, Draft) else data.canonical
    say = progress or (lambda _m: None)
    mode = "pool" if dask is None else dask
    kw: dict[str, Any] = {"value_range": value_range, "rel_tol": rel_tol, "out": out, "workers": workers, "mode": mode}
    if over is not None:
        return region(doc, vary, over, progress=say, **kw)
    return find(doc, vary, progress=say, **kw)
