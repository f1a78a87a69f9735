"""Spectral enclosures of big graphs (docs/theory.md §3.3, §12.3): exact sparse LDLᵀ
against Rump's verified criterion, side by side in one run (printed, not asserted).

For each family and size: the float λ2 (Lanczos on the grounded pseudo-inverse), then
the exact inertia proof of λ_lo = λ2(1 − 10⁻³) in a subprocess killed after
``--exact-timeout`` seconds (the baseline), then the verified enclosure the tool uses
above 200 agents, with its method and relative widths 1 − λ_lo/λ2 and λ_hi/λM − 1.

Run: ``python bench/bench_graphs.py [--sizes 100 1000 10000] [--large]`` (``--large`` adds
10⁵ agents for path, cycle and random 3-regular graphs).
"""

from __future__ import annotations

import argparse
import math
import random
import subprocess
import sys
import time
from fractions import Fraction

import networkx as nx

from certify.analysis.graph import _extreme_eigenvalues, simplest_between, spectral_enclosure
from certify.trusted.core.graph import Graph

FAMILIES = ("path", "cycle", "random 3-regular", "Erdős–Rényi")


def graph(family: str, M: int) -> Graph:
    if family == "path":
        E = [(i, i + 1) for i in range(M - 1)]
    elif family == "cycle":
        E = [(i, i + 1) for i in range(M - 1)] + [(0, M - 1)]
    elif family == "random 3-regular":
        E = list(nx.random_regular_graph(3, M, seed=0).edges)
    else:  # connected G(M, 2 ln M / M), seeded
        r = random.Random(0)
        while True:
            G = nx.fast_gnp_random_graph(M, 2 * math.log(M) / M, seed=r.randrange(2**32))
            if nx.is_connected(G):
                break
        E = list(G.edges)
    return Graph(M, tuple(sorted((min(a, b), max(a, b)) for a, b in E)))


EXACT = """
import json, sys, time
from fractions import Fraction
sys.path.insert(0, {root!r})
from certify.trusted.core.graph import Graph
from certify.trusted.core.proofs import lambda2_exceeds
M, edges = json.load(open(sys.argv[1]))
g = Graph(M, tuple(tuple(e) for e in edges))
t = time.perf_counter()
ok = lambda2_exceeds(g, Fraction({num}, {den}))
print(ok, time.perf_counter() - t)
"""


def exact_seconds(g: Graph, sigma: Fraction, timeout: float) -> str:
    import json
    import pathlib
    import tempfile

    code = EXACT.format(root=str(pathlib.Path(__file__).resolve().parents[1]), num=sigma.numerator, den=sigma.denominator)
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump([g.agents, [list(e) for e in g.edges]], f)
    try:
        out = subprocess.run([sys.executable, "-c", code, f.name], capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return f"> {timeout:.0f}"
    finally:
        pathlib.Path(f.name).unlink()
    ok, secs = out.stdout.split()
    return f"{float(secs):.2f}" + ("" if ok == "True" else " (refused)")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="*", default=[100, 1000, 10000])
    ap.add_argument("--large", action="store_true", help="add 10⁵ agents (path, cycle, 3-regular)")
    ap.add_argument("--exact-timeout", type=float, default=120.0)
    args = ap.parse_args()
    cells = [(f, M) for M in args.sizes for f in FAMILIES]
    if args.large:
        cells += [(f, 100_000) for f in FAMILIES[:3]]
    print(
        f"{'graph':18} {'M':>7} {'|E|':>7} {'λ2 float s':>10} {'exact s':>12} {'verified s':>10} "
        f"{'method':>18} {'1−λlo/λ2':>10} {'λhi/λM−1':>10}"
    )
    for fam, M in cells:
        g = graph(fam, M)
        t = time.perf_counter()
        lam2, lam_max = _extreme_eigenvalues(g)
        t_eig = time.perf_counter() - t
        sigma = simplest_between(Fraction(lam2) * Fraction(998, 1000), Fraction(lam2) * Fraction(999, 1000))
        t_exact = exact_seconds(g, sigma, args.exact_timeout)
        t = time.perf_counter()
        import certify.analysis.graph as ag

        saved = ag.EXACT_SPECTRUM_LIMIT
        ag.EXACT_SPECTRUM_LIMIT = 0  # the verified criterion at every size, for the comparison
        try:
            enc = spectral_enclosure(g, lam2, lam_max)
        finally:
            ag.EXACT_SPECTRUM_LIMIT = saved
        t_ver = time.perf_counter() - t
        if enc.lower is None or enc.upper is None:
            method, w_lo, w_hi = "not proved", "—", "—"
        else:
            method = f"{enc.lower_method}/{enc.upper_method}"
            w_lo = f"{1 - float(enc.lower) / lam2:.2e}"
            w_hi = f"{float(enc.upper) / lam_max - 1:.2e}"
        print(
            f"{fam:18} {M:7d} {len(g.edges):7d} {t_eig:10.2f} {t_exact:>12} {t_ver:10.2f} {method:>18} "
            f"{w_lo:>10} {w_hi:>10}",
            flush=True,
        )


if __name__ == "__main__":
    main()
