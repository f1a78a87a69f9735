"""Figures for the audit report, drawn from a bundle's numbers only (matplotlib → SVG).

Every function takes plain bundle data and returns an inline ``<svg>`` string (or ``""``
when the bundle lacks the data).  Output is deterministic: a fixed SVG hash salt, no
date metadata, seeded layouts — so ``certify report`` reproduces ``certify run``'s report.
"""

from __future__ import annotations

import io
import re
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import networkx as nx  # noqa: E402
import numpy as np  # noqa: E402

from certify.extensions import FEATURES

__all__ = [
    "network",
    "spectrum",
    "mode_radii",
    "tightened_bounds",
    "terminal_projection",
    "omega_projection",
    "laplacian",
    "simulation",
    "timings",
]

plt.rcParams.update(
    {
        "svg.hashsalt": "mascert",
        "svg.fonttype": "none",
        "font.size": 9,
        "axes.titlesize": 10,
        "figure.dpi": 96,
    }
)


def _svg(fig: Any) -> str:
    buf = io.StringIO()
    fig.savefig(buf, format="svg", bbox_inches="tight", metadata={"Date": None, "Creator": "mascert"})
    plt.close(fig)
    text = buf.getvalue()
    text = re.sub(r"<metadata>.*?</metadata>", "", text, flags=re.S)
    return text[text.index("<svg") :]


def _q(v: Any) -> float:
    return float(Fraction(str(v)))


def network(graph: dict[str, Any], analysis: dict[str, Any]) -> str:
    """The communication graph (canonical edges); bridges (links whose loss disconnects
    it, from the analysis) in red."""
    M = graph.get("agents", 0)
    if not M or M > 400:
        return ""
    g = nx.Graph()
    g.add_nodes_from(range(1, M + 1))
    g.add_edges_from(tuple(e) for e in graph["edges"])
    bridges = {tuple(sorted(b)) for b in analysis.get("bridges") or []}
    if g.number_of_edges() == M and all(d == 2 for _, d in g.degree()):
        pos = nx.circular_layout(g)
    elif g.number_of_edges() == M - 1 and max((d for _, d in g.degree()), default=0) <= 2:
        order = list(nx.dfs_preorder_nodes(g, next(v for v, d in g.degree() if d <= 1)))
        pos = {v: (i, 0.0) for i, v in enumerate(order)}
    else:
        pos = nx.spring_layout(g, seed=0)
    flat = all(abs(p[1]) < 1e-12 for p in pos.values())
    fig, ax = plt.subplots(figsize=(5.0, 1.2 if flat else 3.2))
    normal = [e for e in g.edges() if tuple(sorted(e)) not in bridges]
    nx.draw_networkx_edges(g, pos, edgelist=normal, ax=ax, edge_color="#555", width=1.2)
    nx.draw_networkx_edges(
        g, pos, edgelist=[e for e in g.edges() if tuple(sorted(e)) in bridges], ax=ax, edge_color="#c0392b", width=2.6
    )
    nx.draw_networkx_nodes(g, pos, ax=ax, node_color="#dfe8f5", edgecolors="#2c5aa0", node_size=260 if M <= 40 else 40)
    if M <= 40:
        nx.draw_networkx_labels(g, pos, ax=ax, font_size=8)
    ax.set_title(f"Communication graph: {M} agents, {g.number_of_edges()} links ({len(bridges)} bridges in red)")
    ax.set_axis_off()
    return _svg(fig)


def degree_histogram(hist: dict[str, int], M: int) -> str:
    """Agents per degree (instead of a drawing, for big graphs)."""
    if not hist:
        return ""
    keys = sorted(hist, key=float)
    fig, ax = plt.subplots(figsize=(5.0, 2.0))
    ax.bar([str(k) for k in keys], [hist[k] for k in keys], color="#2c5aa0")
    ax.set_xlabel("degree")
    ax.set_ylabel("agents")
    ax.set_title(f"Degrees of the {M} agents")
    return _svg(fig)


def spectrum_histogram(density: dict[str, Any], lam_lo: Any, lam_hi: Any, lam2: float, lam_max: float) -> str:
    """The float spectral density (labelled as an estimate) with the certified enclosure."""
    edges, counts = np.asarray(density["edges"]), np.asarray(density["counts"])
    fig, ax = plt.subplots(figsize=(6.2, 2.2))
    ax.bar(edges[:-1], counts, width=np.diff(edges), align="edge", color="#9db4d8", label="float estimate of the spectrum")
    if lam_lo is not None:
        ax.axvline(_q(lam_lo), color="#2e8b57", lw=1.5, label=f"certified λ_lo = {_q(lam_lo):.4g} (λ2 ≈ {lam2:.4g})")
    if lam_hi is not None:
        ax.axvline(_q(lam_hi), color="#d35400", lw=1.5, label=f"certified λ_hi = {_q(lam_hi):.4g} (λM ≈ {lam_max:.4g})")
    ax.set_xlabel("Laplacian eigenvalue λ")
    ax.set_ylabel("agents per bin")
    ax.set_title("Laplacian spectrum (float estimate) and the certified enclosure")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.4), ncol=2, fontsize=7, frameon=False)
    return _svg(fig)


def member_lambda2(values: Sequence[float], lam_lo: Any) -> str:
    """λ2 of the network's members (float estimates) against the family's certified λ_lo."""
    fig, ax = plt.subplots(figsize=(6.2, 2.2))
    ax.hist(values, bins=min(40, max(5, len(values) // 3)), color="#9db4d8", label="λ2 of a member (float estimate)")
    if lam_lo is not None:
        ax.axvline(_q(lam_lo), color="#2e8b57", lw=1.5, label=f"certified λ_lo = {_q(lam_lo):.4g} for every member")
    ax.set_xlabel("λ2 of a member")
    ax.set_ylabel("members per bin")
    ax.set_title(f"The network's {len(values)} members: algebraic connectivity")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.4), ncol=2, fontsize=7, frameon=False)
    return _svg(fig)


def spectrum(eigs: Sequence[float], lam_lo: Any, lam_hi: Any, lam2: float, lam_max: float) -> str:
    """Laplacian eigenvalues with the certified enclosures [λ_lo, λ2] and [λM, λ_hi]."""
    if not eigs:
        return ""
    fig, ax = plt.subplots(figsize=(6.2, 1.9))
    ax.scatter(eigs, np.zeros(len(eigs)), marker="|", s=300, color="#2c5aa0", label="eigenvalues of L")
    if lam_lo is not None:
        lo = _q(lam_lo)
        ax.axvspan(lo, lam2, color="#2e8b57", alpha=0.3, label=f"[λ_lo, λ2] = [{lo:.5g}, {lam2:.5g}]")
    if lam_hi is not None:
        hi = _q(lam_hi)
        ax.axvspan(lam_max, hi, color="#d35400", alpha=0.3, label=f"[λM, λ_hi] = [{lam_max:.5g}, {hi:.5g}]")
    ax.set_yticks([])
    ax.set_xlabel("Laplacian eigenvalue λ (dimensionless)")
    ax.set_title("Laplacian spectrum and the certified enclosures")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.45), ncol=3, fontsize=7, frameon=False)
    return _svg(fig)


def mode_radii(radii: Sequence[float], eigs: Sequence[float]) -> str:
    """ρ(A + λ_iBK) for the disagreement modes, against the unit circle."""
    if not radii:
        return ""
    fig, ax = plt.subplots(figsize=(5.0, 2.4))
    lam = list(eigs[: len(radii)]) if len(eigs) >= len(radii) else list(range(2, 2 + len(radii)))
    ax.plot(lam, radii, "o", color="#2c5aa0")
    ax.axhline(1.0, color="#c0392b", ls="--", lw=1, label="|z| = 1")
    ax.set_xlabel("Laplacian eigenvalue λ_i (dimensionless)")
    ax.set_ylabel("spectral radius ρ(A + λ_iBK)")
    ax.set_title("Disagreement modes (Schur iff every point is below the line)")
    ax.legend(fontsize=7)
    return _svg(fig)


def tightened_bounds(
    bounds: Sequence[Sequence[float]],
    original: Sequence[float],
    labels: Sequence[str],
    title: str,
    *,
    ylabel: str = "remaining input bound (input units)",
) -> str:
    """Tightened bounds against the prediction step t, one line per bound row."""
    if not bounds:
        return ""
    arr = np.array(bounds, dtype=float)
    fig, ax = plt.subplots(figsize=(6.2, 2.8))
    t = np.arange(arr.shape[0])
    shown = min(arr.shape[1], 12)
    for r in range(shown):
        ax.plot(t, arr[:, r], marker=".", lw=1, label=labels[r] if r < len(labels) else None)
    for g in sorted(set(original)):
        ax.axhline(g, color="#555", ls="--", lw=0.8)
    ax.axhline(0, color="#c0392b", lw=0.8)
    ax.set_xlabel("prediction step t")
    ax.set_ylabel(ylabel)
    ax.set_title(title + (f" (first {shown} of {arr.shape[1]} rows)" if arr.shape[1] > shown else ""))
    if shown <= 12:
        ax.legend(fontsize=6, ncol=2, loc="best")
    return _svg(fig)


def terminal_projection(witness: dict[str, Any], M: int, n: int, title: str) -> str:
    """The terminal set projected on agent 1's deviation from the average, (x_1 − x̄)[1:2]:
    a polytope {z : Fz ≤ f} (z_1, z_2 are those coordinates) outlined from 96 support
    directions, or the ellipsoid {x : V(Πx) ≤ α}, whose projection is the ellipse with
    support √(α(1 − 1/M)·dᵀ[P⁻¹]d)."""
    if n < 2:
        return ""
    from certify.tube.terminals import KINDS

    kind = KINDS.get(str(witness.get("kind")))
    P = kind.outline(witness, M) if kind is not None else None
    if P is None or len(P) < 3:
        return ""
    ang = np.arctan2(P[:, 1] - P[:, 1].mean(), P[:, 0] - P[:, 0].mean())
    P = P[np.argsort(ang)]
    fig, ax = plt.subplots(figsize=(3.6, 3.4))
    ax.fill(P[:, 0], P[:, 1], color="#2c5aa0", alpha=0.25)
    ax.plot(np.r_[P[:, 0], P[0, 0]], np.r_[P[:, 1], P[0, 1]], color="#2c5aa0", lw=1)
    ax.set_xlabel("agent 1: (x_1 − x̄)[1] (state units)")
    ax.set_ylabel("agent 1: (x_1 − x̄)[2] (state units)")
    ax.set_title(title)
    ax.set_aspect("equal", adjustable="datalim")
    return _svg(fig)


def laplacian(graph: dict[str, Any]) -> np.ndarray:
    """The dense float Laplacian of a bundle's canonical graph (small graphs only)."""
    M = int(graph["agents"])
    L = np.zeros((M, M))
    weights = graph.get("weights") or [1] * len(graph["edges"])
    for (i, j), w in zip(graph["edges"], weights, strict=True):
        a, b, v = i - 1, j - 1, _q(w)
        L[a, b] -= v
        L[b, a] -= v
        L[a, a] += v
        L[b, b] += v
    return L


def omega_projection(graph: dict[str, Any], S2: Sequence[Sequence[Any]], beta: Any, beta_max: float | None) -> str:
    """Ω = {x : xᵀ(L⊗S2)x ≤ β_s²} on the disagreement subspace, projected on agent 1's
    first two coordinates of x_1 − x̄ (an ellipse), with the admissible Ω (β_max) inside."""
    Sf = np.array([[_q(v) for v in r] for r in S2])
    M, n = int(graph["agents"]), Sf.shape[0]
    if M < 2 or n < 2 or M * n > 600:
        return ""
    Lf = laplacian(graph)
    V = np.kron(np.vstack([np.eye(M - 1), -np.ones((1, M - 1))]), np.eye(n))  # x = V z on D
    Pi = np.kron(np.eye(M) - np.ones((M, M)) / M, np.eye(n))
    P = V.T @ np.kron(Lf, Sf) @ V
    E = (Pi @ V)[:2]  # z ↦ (x_1 − x̄)[1:2]
    ev = np.linalg.eigvalsh((P + P.T) / 2)
    if not np.all(np.isfinite(ev)) or ev[0] <= 1e-12 * max(abs(ev[-1]), 1e-300):
        return ""  # S2 singular (or not positive definite): Ω is unbounded, there is no ellipse to draw
    C = E @ np.linalg.inv(P) @ E.T  # the projected ellipse is {y : yᵀC⁻¹y ≤ β²}
    w, U = np.linalg.eigh(C)
    t = np.linspace(0, 2 * np.pi, 200)
    fig, ax = plt.subplots(figsize=(3.8, 3.4))
    for b, style, lab in (
        (_q(beta), "-", f"Ω with β_s = {_q(beta):.4g}"),
        (beta_max, "--", f"largest admissible β_s = {beta_max:.4g}" if beta_max else ""),
    ):
        if b is None or not np.isfinite(b):
            continue
        pts = U @ (np.sqrt(np.maximum(w, 0))[:, None] * b * np.vstack([np.cos(t), np.sin(t)]))
        ax.plot(pts[0], pts[1], style, color="#2c5aa0", label=lab)
    ax.set_xlabel("agent 1: (x_1 − x̄)[1] (state units)")
    ax.set_ylabel("agent 1: (x_1 − x̄)[2] (state units)")
    ax.set_title("Terminal region Ω projected on agent 1")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7, loc="upper right")
    return _svg(fig)


def _per_agent(series: Sequence[Sequence[float]], M: int) -> np.ndarray:
    arr = np.array(series, dtype=float)
    return arr.reshape(arr.shape[0], M, -1)


def _panels(
    X: np.ndarray, width: float, ylabel: str, title: str, *, legend: bool = False, bounds: Sequence[float] | None = None
) -> str:
    """One panel per component of a (steps × agents × components) series, one line per
    agent, with ±bounds dashed where given."""
    k = X.shape[2]
    fig, axes = plt.subplots(1, k, figsize=(min(width * k, 12), 2.8), squeeze=False, layout="constrained")
    for c in range(k):
        ax = axes[0][c]
        for i in range(X.shape[1]):
            ax.plot(X[:, i, c], lw=0.9, label=f"agent {i + 1}" if legend else None)
        if bounds is not None and c < len(bounds):
            for sgn in (1, -1):
                ax.axhline(sgn * bounds[c], color="#c0392b", ls="--", lw=1)
        ax.set_xlabel("time step k")
        ax.set_ylabel(ylabel.format(c + 1))
    if legend:
        axes[0][0].legend(fontsize=6)
    fig.suptitle(title)
    return _svg(fig)


def simulation(
    fam: dict[str, Any],
    M: int,
    u_bounds: Sequence[float] | None,
    bound: float | None,
    name: str,
    disagreement_label: str = "max_(a,b) ‖x_a − x_b‖∞ (state units)",
) -> list[str]:
    """States per agent, inputs with the bounds, ‖c‖ and the disagreement (log scale,
    with the certified bound), and for Algorithm 2 the deviation against Δ and messages."""
    out: list[str] = []
    states, inputs = fam.get("states"), fam.get("inputs")
    if states:
        out.append(
            _panels(_per_agent(states, M), 3.2, "state x_i[{}] (state units)", f"{name}: states per agent", legend=M <= 8)
        )
    if inputs:
        out.append(
            _panels(
                _per_agent(inputs, M),
                3.4,
                "input u_i[{}] (input units)",
                f"{name}: inputs per agent (bounds dashed)",
                bounds=u_bounds,
            )
        )
    fig, axes = plt.subplots(1, 2, figsize=(9.5, 2.8), layout="constrained")
    cn = fam.get("c_norm") or []
    axes[0].plot(cn, color="#2c5aa0")
    axes[0].set_xlabel("time step k")
    axes[0].set_ylabel("‖c(k)‖₂ (input units)")
    axes[0].set_title("MPC correction ‖c‖")
    dis = [max(v, 1e-300) for v in (fam.get("disagreement") or [])]
    axes[1].semilogy(dis, color="#2c5aa0", label="simulated")
    if bound is not None:
        axes[1].axhline(bound, color="#c0392b", ls="--", label=f"certified limsup bound {bound:.3g} (as k → ∞)")
        axes[1].legend(fontsize=7)
    axes[1].set_xlabel("time step k")
    axes[1].set_ylabel(disagreement_label)
    axes[1].set_title("Disagreement (log scale)")
    fig.suptitle(name)
    out.append(_svg(fig))
    uses = [(f.use_key, f.report_rows[0][1]) for f in FEATURES.values() if f.use_key and fam.get(f.use_key)]
    if uses:
        fig, ax = plt.subplots(figsize=(9.5, 2.6), layout="constrained")
        for (key, what), color in zip(uses, ("#2c5aa0", "#8e44ad"), strict=False):
            ax.plot(fam[key], color=color, label=f"{what}: max over rows of H x / h")
        ax.axhline(1.0, color="#c0392b", ls="--", lw=1, label="the bound")
        ax.set_xlabel("time step k")
        ax.set_ylabel("share of the state bound used")
        ax.set_title(f"{name}: simulated states against their bounds (≤ 1 inside)")
        ax.legend(fontsize=7)
        out.append(_svg(fig))
    dev = fam.get("deviation")
    if dev:
        D = np.array(dev, dtype=float)
        fig, axes = plt.subplots(1, 2, figsize=(9.5, 2.8), layout="constrained")
        for i in range(D.shape[1]):
            axes[0].plot(D[:, i], lw=0.9)
        for d in sorted(set(fam.get("delta") or [])):
            axes[0].axhline(d, color="#c0392b", ls="--", lw=1, label=f"Δ = {d:g}")
        axes[0].set_xlabel("time step k")
        axes[0].set_ylabel("max_t ‖x_i* − x̂_i‖₂ (state units)")
        axes[0].set_title("Deviation from the assumed trajectory")
        axes[0].legend(fontsize=7)
        axes[1].step(range(len(fam.get("messages") or [])), fam.get("messages") or [], where="mid", color="#2c5aa0")
        axes[1].set_xlabel("time step k")
        axes[1].set_ylabel("messages sent")
        axes[1].set_title("Messages per step (one per directed edge)")
        out.append(_svg(fig))
    return out


def timings(certs: Sequence[dict[str, Any]]) -> str:
    """Seconds per certificate (horizontal bars)."""
    data = [(c["id"], float(c.get("elapsed", 0.0))) for c in certs]
    if not data:
        return ""
    fig, ax = plt.subplots(figsize=(6.2, 0.22 * len(data) + 0.8))
    ax.barh([d[0] for d in data][::-1], [d[1] for d in data][::-1], color="#2c5aa0")
    ax.set_xlabel("time (s)")
    ax.set_title("Time per certificate")
    ax.tick_params(axis="y", labelsize=7)
    return _svg(fig)
