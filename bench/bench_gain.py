"""Benchmark: gain design + exact certificate for path and random 3-regular graphs,
M = 10, 100, 1000 agents, n = 4 (issue: foundation).  Printed, never asserted.

Time is split into the float eigen-solve, the exact spectrum enclosure (sparse exact
LDLᵀ of L − σI and σI − L), the float gain design, and the exact n×n proofs.  Each case
runs in a child process with a time cap so that one slow case cannot stall the table.

    python bench/bench_gain.py [--cap SECONDS] [--sizes 10,100,1000]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import time
from fractions import Fraction


def _case(kind: str, m: int, q: mp.Queue) -> None:  # type: ignore[type-arg]
    import networkx as nx
    import numpy as np

    from certify.analysis.gain import certify_gain
    from certify.analysis.graph import spectral_enclosure
    from certify.design.tube import design_gain
    from certify.trusted.core.scenario import scenario_from_dict  # the bench certifies the gain only

    g = nx.path_graph(m) if kind == "path" else nx.random_regular_graph(3, m, seed=1)
    lap = nx.laplacian_matrix(g, nodelist=range(m)).toarray()
    # two rational rotations (cos, sin) = (3/5, 4/5) and (5/13, 12/13): marginal, n = 4
    A = [
        ["3/5", "-4/5", "0", "0"],
        ["4/5", "3/5", "0", "0"],
        ["0", "0", "5/13", "-12/13"],
        ["0", "0", "12/13", "5/13"],
    ]
    B = [["1/2"], ["0"], ["1/2"], ["1/4"]]
    doc = {
        "name": "bench",
        "protocol": "tube",
        "agents": {"A": A, "B": B},
        "graph": {"edges": sorted([min(a, b) + 1, max(a, b) + 1] for a, b in g.edges), "agents": m},
        "bounds": {"u_inf": "1", "w_inf": "1/1000"},
        "design": {
            "Q": [["1" if i == j else "0" for j in range(4)] for i in range(4)],
            "R": [["1"]],
            "epsilon": "1/1000",
        },
        "mpc": {"horizon": 5},
        "initial": {"x0": [["0"] * 4 for _ in range(m)]},
    }
    s = scenario_from_dict(doc)
    t0 = time.perf_counter()
    ev = np.linalg.eigvalsh(lap.astype(float))
    t1 = time.perf_counter()
    enc = spectral_enclosure(s.graph, float(ev[1]), float(ev[-1]))
    t2 = time.perf_counter()
    Af, Bf = np.array(s.A, dtype=float), np.array(s.B, dtype=float)
    design_gain(Af, Bf, np.eye(4), np.eye(1), 1e-3, float(ev[1]), float(ev[-1]))
    t3 = time.perf_counter()
    res = certify_gain(s, enc, float(ev[1]), float(ev[-1]), tuple(float(v) for v in ev[1:]))
    t4 = time.perf_counter()
    c = res.certificate
    # certify_gain designs again, so the exact-proof time is its total minus one design
    q.put(
        (
            t1 - t0,
            t2 - t1,
            t3 - t2,
            max(0.0, (t4 - t3) - (t3 - t2)),
            c.status.value + ("" if c.status.value == "PASS" else f": {c.reason[:60]}"),
            float(Fraction(enc.lower or 0)),
        )
    )


def main() -> None:
    # children must not inherit solver threads (HiGHS) from the parent: spawn, not fork
    mp.set_start_method("spawn", force=True)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cap", type=float, default=240.0, help="seconds per case")
    ap.add_argument("--sizes", default="10,100,1000")
    args = ap.parse_args()
    sizes = [int(v) for v in args.sizes.split(",")]
    print(f"{'graph':14} {'M':>5} {'eigen':>8} {'enclosure':>10} {'design':>8} {'proof':>8} {'total':>9}  result")
    for kind in ("path", "3-regular"):
        for m in sizes:
            q: mp.Queue = mp.Queue()  # type: ignore[type-arg]
            p = mp.Process(target=_case, args=(kind, m, q))
            start = time.perf_counter()
            p.start()
            p.join(args.cap)
            if p.is_alive():
                p.terminate()
                p.join()
                cap = f">{int(args.cap)} s"
                print(f"{kind:14} {m:5d} {'':>8} {'> cap':>10} {'':>8} {'':>8} {cap:>9}  stopped at the cap")
                continue
            if q.empty():
                print(f"{kind:14} {m:5d}  (the case crashed)")
                continue
            e, enc, des, proof, result, _ = q.get()
            total = time.perf_counter() - start
            print(f"{kind:14} {m:5d} {e:8.3f} {enc:10.3f} {des:8.3f} {proof:8.3f} {total:9.2f}  {result}")


if __name__ == "__main__":
    main()
