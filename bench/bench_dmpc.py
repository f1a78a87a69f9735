"""Distributed scheme (docs/theory.md §6): certificate time and Algorithm 2 step time against the
number of agents, for cycles and random 3-regular graphs (printed, not asserted).

The agents are the thesis' §3.5 system (dmpc5: A, B, K with K(1,5) = −0.2443, S2, Δ = 0.3,
N = 10, |u|∞ ≤ 0.3) with β_s = 1.6 (admissible); initial states are uniform in
[−0.2, 0.2]^5, seeded.  A 3-regular graph needs an even M, so its sizes are 6, 50, 500.

A second table runs the corrected scheme (docs/theory.md §6.5) on 3-regular graphs, next
to the thesis' variant on the same graph in the same process.

Run: ``python bench/bench_dmpc.py [--sizes 5 50 500] [--steps 5] [--corrected 10 100 1000]``.
"""

from __future__ import annotations

import argparse
import time
import tomllib
from fractions import Fraction

import networkx as nx
import numpy as np

from certify.input.examples import example_text
from certify.input.scenario import scenario_from_dict
from certify.pipeline import run_certificates
from protocols.dmpc import DmpcData, simulate_dmpc


def _document(family: str, M: int, seed: int, name: str) -> dict:
    """dmpc5's agents on a cycle or a random 3-regular graph, x0 uniform in [−0.2, 0.2]^5."""
    base = tomllib.loads(example_text("dmpc5"))
    g = nx.cycle_graph(M) if family == "cycle" else nx.random_regular_graph(3, M, seed=seed)
    rng = np.random.default_rng(seed)
    base["name"] = f"{name}_{family}_{M}"
    base["graph"] = {"edges": [[a + 1, b + 1] for a, b in g.edges()]}
    base["initial"] = {"x0": [[f"{v:.3f}" for v in rng.uniform(-0.2, 0.2, 5)] for _ in range(M)]}
    base["simulation"] = {"steps": 5}
    return base


def scenario(family: str, M: int, seed: int = 0):
    base = _document(family, M, seed, "bench")
    base["dmpc"]["beta_s"] = "1.6"
    return scenario_from_dict(base)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="*", default=[5, 50, 500])
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--dask-agents", type=int, default=1000, help="cycle size of the Dask comparison (0: skip)")
    ap.add_argument(
        "--corrected", type=int, nargs="*", default=[10, 100, 1000], help="3-regular sizes for the corrected scheme"
    )
    ap.add_argument(
        "--disturbed", type=int, nargs="*", default=[100, 1000, 10000], help="3-regular sizes, disturbed against not"
    )
    args = ap.parse_args()
    print(
        f"{'graph':10} {'M':>5} {'verdict':>14} {'graph+gain s':>12} {'dmpc local s':>12} {'init feas s':>11} "
        f"{'cases':>5} {'step s':>8} {'ms/agent-step':>13} {'msgs/step':>9}"
    )
    for family in ("cycle", "3-regular"):
        for M0 in args.sizes:
            M = M0 + (M0 % 2 if family == "3-regular" else 0)
            s = scenario(family, M)
            t0 = time.perf_counter()
            r = run_certificates(s)
            total = time.perf_counter() - t0
            el = {c.id: c.elapsed for c in r.certificates}
            local = sum(v for k, v in el.items() if k.startswith("dmpc.") and k != "dmpc.initial_feasibility")
            init = el.get("dmpc.initial_feasibility", 0.0)
            cases = next(c for c in r.certificates if c.id == "dmpc.tightened_inputs").info.get("cases", "")
            d = DmpcData.from_scenario(s)
            x0 = np.array([[float(v) for v in row] for row in s.x0])
            t1 = time.perf_counter()
            tr = simulate_dmpc(d, x0, steps=args.steps)
            per_step = (time.perf_counter() - t1) / args.steps
            print(
                f"{family:10} {M:5d} {r.verdict.value:>14} {total - local - init:12.2f} {local:12.3f} {init:11.2f} "
                f"{cases!s:>5} {per_step:8.3f} {1000 * per_step / M:13.2f} {tr.steps[-1].messages:9d}",
                flush=True,
            )
    if args.corrected:
        corrected_table(args.corrected, args.steps)
    if args.disturbed:
        disturbed_table(args.disturbed)
    if args.dask_agents:
        dask_table(args.dask_agents, args.steps)


def corrected_scenario(family: str, M: int, seed: int = 0):
    """The same agents under the corrected scheme (docs/theory.md §6.5): N = 30, β_s = 1
    (admissible for degree 3), θ chosen automatically, no Δ."""
    base = _document(family, M, seed, "bench_corrected")
    base["dmpc"] = {"variant": "corrected", "S2": base["dmpc"]["S2"], "beta_s": "1"}
    base["mpc"] = {"horizon": 30}
    return scenario_from_dict(base)


def corrected_table(sizes: list[int], steps: int) -> None:
    """The corrected scheme: certificates, the per-agent initial plans, certify check and one
    simulated step, against M (the baseline column is the thesis' variant's run on the
    same graph, measured in the same process)."""
    from certify.bundle import make_bundle
    from certify.trusted.checker import check_bundle
    from certify.trusted.dmpc.corrected import reference
    from protocols.dmpc_corrected import CorrectedData, simulate_corrected

    print("\nCorrected scheme (reference tracking, N = 30), random 3-regular graphs")
    print(
        f"{'M':>6} {'verdict':>14} {'θ':>9} {'run s':>7} {'init s':>7} {'ms/agent':>8} {'check s':>7} "
        f"{'step s':>7} {'thesis run s':>12} {'run/thesis':>10}"
    )
    for M0 in sizes:
        M = M0 + M0 % 2
        base = scenario("3-regular", M)
        t = time.perf_counter()
        run_certificates(base)
        thesis = time.perf_counter() - t
        s = corrected_scenario("3-regular", M)
        t = time.perf_counter()
        r = run_certificates(s)
        run = time.perf_counter() - t
        init = next(c for c in r.certificates if c.id == "dmpc.initial_feasibility").elapsed
        from certify.results import Crosscheck

        b = make_bundle(r, crosscheck=Crosscheck.skipped("bench"), command="bench")
        t = time.perf_counter()
        ok = all(f.ok for f in check_bundle(b))
        check = time.perf_counter() - t
        ref = reference(s)
        N = s.horizon
        rr = np.array([ref.r.floats(i, 0, N + 1) for i in range(M)])
        nu = np.array([ref.nu.floats(i, 0, N) for i in range(M)])
        x0 = np.array([[float(v) for v in row] for row in s.x0])
        t = time.perf_counter()
        simulate_corrected(CorrectedData.from_scenario(s), x0, rr, nu, steps=steps)
        step = (time.perf_counter() - t) / steps
        print(
            f"{M:6d} {r.verdict.value:>14} {float(s.theta or 0):9.6f} {run:7.1f} {init:7.1f} {1000 * init / M:8.1f} "
            f"{check:7.1f}{'' if ok else '!'} {step:7.2f} {thesis:12.1f} {run / thesis:10.2f}",
            flush=True,
        )


def disturbed_table(sizes: list[int], w: str = "0.001") -> None:
    """The corrected scheme with disturbed agents (Theorem R_w, docs/theory.md §6.8) against
    the same scenario undisturbed, measured in the same process: the certificates and
    certify check.  The local tube is n-dimensional, so the ratio should stay near 1."""
    from certify.bundle import make_bundle
    from certify.results import Crosscheck
    from certify.trusted.checker import check_bundle

    print(f"\nCorrected scheme, |w|∞ ≤ {w} against undisturbed (N = 30), random 3-regular graphs")
    print(
        f"{'M':>6} {'undisturbed':>14} {'disturbed':>14} {'run s':>7} {'run w s':>7} {'ratio':>6} "
        f"{'check s':>7} {'check w s':>9} {'ratio':>6} {'ζ':>9}"
    )
    for M0 in sizes:
        M = M0 + M0 % 2
        times = []
        for dist in (False, True):
            doc = _document("3-regular", M, 0, "bench_disturbed")
            doc["dmpc"] = {"variant": "corrected", "S2": doc["dmpc"]["S2"], "beta_s": "9/10"}
            doc["mpc"] = {"horizon": 30}
            if dist:
                doc["bounds"]["w_inf"] = w
            s = scenario_from_dict(doc)
            t = time.perf_counter()
            r = run_certificates(s)
            run = time.perf_counter() - t
            b = make_bundle(r, crosscheck=Crosscheck.skipped("bench"), command="bench")
            t = time.perf_counter()
            ok = all(f.ok for f in check_bundle(b))
            check = time.perf_counter() - t
            conv = next(c for c in r.certificates if c.id == "dmpc.convergence")
            times.append((r.verdict.value + ("" if ok else "!"), run, check, conv.witness.get("zeta")))
        (v0, r0, c0, _), (v1, r1, c1, z) = times
        zeta = f"{float(Fraction(z)):9.4g}" if z else f"{'—':>9}"
        print(
            f"{M:6d} {v0:>14} {v1:>14} {r0:7.1f} {r1:7.1f} {r1 / r0:6.2f} {c0:7.1f} {c1:9.1f} {c1 / c0:6.2f} {zeta}",
            flush=True,
        )


def dask_table(M: int, steps: int, reps: int = 3) -> None:
    """Algorithm 2 per step on a cycle of M agents: serial against a Dask LocalCluster of
    1 and 2 workers (the results are identical; only time differs).  The engines take
    turns, ``reps`` rounds, and each row is its fastest round (this machine is noisy; the
    minimum is the least disturbed measurement), so the ratios compare like with like."""
    from bench_pool import PoolEngine  # the machine's own parallel ceiling, for reference

    from protocols.dmpc import DaskEngine

    s = scenario("cycle", M)
    d = DmpcData.from_scenario(s)
    x0 = np.array([[float(v) for v in row] for row in s.x0])
    engines = {w: DaskEngine("local", d, workers=w) for w in (1, 2)}
    pool = PoolEngine(d, 2)
    best: dict[object, float] = {"serial": np.inf, 1: np.inf, 2: np.inf, "pool": np.inf}
    try:
        for e in engines.values():
            simulate_dmpc(d, x0, steps=1, engine=e)  # builds the local problems on the workers
            e.worker_seconds.clear()
        for _ in range(reps):
            for key in best:
                eng = None if key == "serial" else pool if key == "pool" else engines[key]  # type: ignore[index]
                t = time.perf_counter()
                simulate_dmpc(d, x0, steps=steps, engine=eng)
                best[key] = min(best[key], (time.perf_counter() - t) / steps)
    finally:
        pool.close()
        for e in engines.values():
            e.close()
    # ("batch compute": the slowest batch's compute on its worker as a share of the engine's
    # wall time over every timed step; the rest is Dask's transfer and scheduling)
    print(f"\nAlgorithm 2 on a cycle of {M} agents, {steps} steps, fastest of {reps} rounds")
    print(f"{'engine':>16} {'s/step':>8} {'ms/agent-step':>13} {'vs serial':>9} {'batch compute':>13}")
    for key, per in best.items():
        name = {"serial": "serial", "pool": "fork pool, 2"}.get(key, f"Dask, {key} worker(s)")  # type: ignore[arg-type]
        e = engines.get(key)  # type: ignore[call-overload]
        batch = f"{sum(e.worker_seconds) / sum(e.step_seconds):13.0%}" if e is not None else f"{'':13}"
        print(f"{name:>16} {per:8.2f} {1000 * per / M:13.2f} {best['serial'] / per:9.2f} {batch}", flush=True)


if __name__ == "__main__":
    main()
