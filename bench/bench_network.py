"""Benchmark (a network that changes, docs/theory.md §13).  Printed, never asserted; on a
noisy machine the ratios to the baseline measured in the same run are the figures that hold.

1. Members proved per second: network.spectrum (one λ_lo proved below λ2 of every member,
   λ_hi from the base graph) on random 3-regular graphs with ``failures = 1``, against the
   base graph's own graph.spectrum in the same run.
2. The tube scheme, static failures: four and eight oscillators on a cycle (every member
   certified in full), ``certify run``'s certificates and ``certify check`` in a fresh
   interpreter, against the same scenario without ``[network]``.
3. The corrected distributed variant on a random 3-regular graph of 1000 agents with
   ``failures = 1``, arbitrary switching (1501 members): every certificate (no
   simulation) and ``certify check``, against the same without ``[network]``.

    python bench/bench_network.py [--sizes 20,100,1000] [--cycles 4,8] [--corrected 1000]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any


def _check_seconds(result: Any) -> str:
    """``certify check`` of the run's bundle in a fresh interpreter (bench_states' helper)."""
    sys.path.insert(0, str(Path(__file__).parent))
    from bench_states import _check_seconds as timed

    return str(timed(result))


def _members(sizes: list[int]) -> None:
    import os

    import networkx as nx

    from certify.analysis.graph import analyse_graph, spectral_enclosure
    from certify.analysis.network import certify_network_connected, certify_network_spectrum
    from certify.trusted.core.graph import Graph
    from certify.trusted.core.network import Failures, Network

    print(
        f"{'M':>6} {'members':>8} {'lower':8} {'base s':>7} {'1 proc s':>9} {'pool s':>7} {'members/s':>10} "
        f"{'× base':>8} {'pool ×':>7}"
    )
    for M in sizes:
        g0 = nx.random_regular_graph(3, M, seed=1)
        g = Graph(M, tuple(sorted((min(a, b), max(a, b)) for a, b in g0.edges())))
        t0 = time.perf_counter()
        a = analyse_graph(g)
        enc = spectral_enclosure(g, a.algebraic_connectivity, a.lambda_max)
        base = time.perf_counter() - t0
        net = Network(Failures(1), "arbitrary")
        seconds = {}
        for label, workers in (("serial", "1"), ("pool", "")):
            if workers:
                os.environ["MASCERT_WORKERS"] = workers
            else:
                os.environ.pop("MASCERT_WORKERS", None)
            t0 = time.perf_counter()
            conn = certify_network_connected(g, net)
            spec, _fam = certify_network_spectrum(g, net, enc, conn.status.value == "PASS")
            seconds[label] = time.perf_counter() - t0
        count = net.count(g)
        fam_s = seconds["pool"]
        from certify.trusted.common.members import PARALLEL_DOWNDATE_WORK

        pooled = count * M > PARALLEL_DOWNDATE_WORK  # below: both rows ran in this process
        print(
            f"{M:6d} {count:8d} {spec.witness.get('lower', spec.status.value):8} {base:7.2f} {seconds['serial']:9.2f} "
            f"{fam_s:7.2f} {count / fam_s:10.1f} {fam_s / base:8.1f} "
            + (f"{seconds['serial'] / fam_s:7.2f}" if pooled else "   (one process: below the pool threshold)"),
            flush=True,
        )


def _cycles(sizes: list[int]) -> None:
    import re

    from certify.input.examples import example_text
    from certify.input.scenario import loads_scenario
    from certify.pipeline import run_certificates

    print(f"\n{'cycle M':>7} {'network':10} {'verdict':14} {'run s':>7} {'× without':>9}  check s")
    for M in sizes:
        text = re.sub(r"laplacian = \[\[.*\]\]", f'family = "cycle"\nagents = {M}', example_text("oscillators"))
        x0 = ", ".join(["[0.01, -0.02]", "[-0.02, 0.01]"] * (M // 2) + ["[0, 0]"] * (M % 2))
        text = re.sub(r"x0 = \[\[.*\]\]", f"x0 = [{x0}]", text).replace("w_inf = 0.003", "w_inf = 0.001")
        base_s = None
        for label, extra in (("none", ""), ("static k=1", "\n[network]\nfailures = 1\n")):
            t0 = time.perf_counter()
            r = run_certificates(loads_scenario(text + extra))
            sec = time.perf_counter() - t0
            base_s = base_s or sec
            print(f"{M:7d} {label:10} {r.verdict.value:14} {sec:7.2f} {sec / base_s:9.2f}  {_check_seconds(r)}", flush=True)


def _tube_switching(sizes: list[int]) -> None:
    """Theorem T′: the tube under arbitrary switching (modal ellipsoid), against the same
    scenario without [network]; the disturbance scaled by 6/M so that σ_W = √M·‖w‖_P stays."""
    import re

    from certify.input.examples import example_text
    from certify.input.scenario import loads_scenario
    from certify.pipeline import run_certificates

    print(f"\n{'cycle M':>7} {'network':16} {'verdict':14} {'run s':>7} {'× without':>9}  check s  tube.switching")
    base_text = example_text("oscillators_switching")
    for M in sizes:
        text = base_text.replace("agents = 6", f"agents = {M}").replace("w_inf = 0.0005", f"w_inf = {0.0005 * 6 / M:.3g}")
        x0 = ", ".join(["[0.005, -0.01]", "[-0.01, 0.005]"] * (M // 2) + ["[0, 0]"] * (M % 2))
        text = re.sub(r"x0 = \[\[.*\]\]", f"x0 = [{x0}]", text)
        base_s = None
        for label, doc in (("none", text.split("\n[network]\n")[0]), ("arbitrary k=1", text)):
            t0 = time.perf_counter()
            r = run_certificates(loads_scenario(doc))
            sec = time.perf_counter() - t0
            base_s = base_s or sec
            sw = next((c.status.value for c in r.certificates if c.id == "tube.switching"), "—")
            print(
                f"{M:7d} {label:16} {r.verdict.value:14} {sec:7.2f} {sec / base_s:9.2f}  {_check_seconds(r)}  {sw}",
                flush=True,
            )


def _corrected(sizes: list[int]) -> None:
    sys.path.insert(0, str(Path(__file__).parent))
    from bench_dmpc import _document

    from certify.input.scenario import scenario_from_dict
    from certify.pipeline import run_certificates

    print(f"\n{'M':>6} {'network':14} {'verdict':14} {'run s':>7} {'× without':>9}  check s")
    for M in sizes:
        base_s = None
        for label, net in (("none", None), ("arbitrary k=1", {"failures": 1, "switching": "arbitrary"})):
            doc = _document("3-regular", M, 0, "bench_network")
            doc["dmpc"] = {"variant": "corrected", "S2": doc["dmpc"]["S2"], "beta_s": "1"}
            doc["mpc"] = {"horizon": 30}
            if net is not None:
                doc["network"] = net
            t0 = time.perf_counter()
            r = run_certificates(scenario_from_dict(doc))
            sec = time.perf_counter() - t0
            base_s = base_s or sec
            print(f"{M:6d} {label:14} {r.verdict.value:14} {sec:7.2f} {sec / base_s:9.2f}  {_check_seconds(r)}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="20,100,1000")
    ap.add_argument("--cycles", default="4,8")
    ap.add_argument("--switching", default="6,10,20")
    ap.add_argument("--corrected", default="1000")
    args = ap.parse_args()
    if args.sizes:
        _members([int(v) for v in args.sizes.split(",")])
    if args.cycles:
        _cycles([int(v) for v in args.cycles.split(",")])
    if args.switching:
        _tube_switching([int(v) for v in args.switching.split(",")])
    if args.corrected:
        _corrected([int(v) for v in args.corrected.split(",")])


if __name__ == "__main__":
    main()
