"""Benchmark (tube scheme): `certify run` end to end for the oscillator example, time per
certificate on path and cycle graphs with M = 4, 8, 16, and Algorithm 1 per-step time
against rebuilding the cvxpy problem every step and against Clarabel's own solve time.
Printed, never asserted.

    python bench/bench_tube.py [--sizes 4,8,16] [--cap SECONDS]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import time


def _scenario(kind: str, m: int):  # type: ignore[no-untyped-def]
    import tomllib

    from certify.input.examples import example_text
    from certify.input.scenario import scenario_from_dict

    doc = tomllib.loads(example_text("oscillators"))
    doc["graph"] = {"family": kind, "agents": m}
    doc["bounds"]["w_inf"] = "0.0005"  # small enough to certify the larger networks
    base = [[-0.08, 0.11], [0.12, -0.08], [-0.09, -0.14], [-0.12, 0.04]]
    doc["initial"] = {"x0": [[str(v / 2) for v in base[i % 4]] for i in range(m)]}
    return scenario_from_dict(doc)


def _case(kind: str, m: int, q: mp.Queue) -> None:  # type: ignore[type-arg]
    from certify.pipeline import run_certificates

    t0 = time.perf_counter()
    r = run_certificates(_scenario(kind, m))
    total = time.perf_counter() - t0
    times = {c.id: c.elapsed for c in r.certificates}
    # send only small data: a large object on the queue blocks the child until the parent
    # reads, and the parent is waiting in join()
    why = next((f"{c.id}: {c.reason[:70]}" for c in r.certificates if c.required and c.status.value != "PASS"), "")
    q.put((r.verdict.value, total, times, why))


def _end_to_end() -> None:
    from certify.crosscheck import tube_crosscheck
    from certify.input.examples import example_text
    from certify.input.scenario import loads_scenario
    from certify.pipeline import run_certificates

    t0 = time.perf_counter()
    r = run_certificates(loads_scenario(example_text("oscillators")))
    t1 = time.perf_counter()
    cc = tube_crosscheck(r)
    t2 = time.perf_counter()
    print(
        f"oscillators end to end: certificates {t1 - t0:.2f} s, simulations (3 families × 60 steps) {t2 - t1:.2f} s, "
        f"total {t2 - t0:.2f} s, verdict {r.verdict.value}, contradictions {len(cc['contradictions'])}"
    )


def _per_step() -> None:
    import warnings

    import cvxpy as cp
    import numpy as np

    from certify.crosscheck import problem_data
    from certify.input.examples import example_text
    from certify.input.scenario import loads_scenario
    from certify.pipeline import run_certificates
    from protocols import TubeMPC

    r = run_certificates(loads_scenario(example_text("oscillators")))
    d = problem_data(r)
    x = np.array([float(v) for row in r.scenario.x0 for v in row])
    mpc = TubeMPC(d)
    mpc.solve(x)
    reps = 40
    t0 = time.perf_counter()
    solver = 0.0
    for _ in range(reps):
        _, _, st = mpc.solve(x)
        solver += st
    param = (time.perf_counter() - t0) / reps
    t0 = time.perf_counter()
    for _ in range(reps // 4):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            TubeMPC(d).solve(x)
    rebuild = (time.perf_counter() - t0) / (reps // 4)
    print(
        f"Algorithm 1 per step (M = 4, N = 10): parametrised {1000 * param:.2f} ms, rebuilt every step "
        f"{1000 * rebuild:.1f} ms ({rebuild / param:.1f}× slower), Clarabel's own solve {1000 * solver / reps:.2f} ms "
        f"(parametrised/solver = {param / (solver / reps):.1f}×)"
    )
    del cp


def main() -> None:
    # children must not inherit solver threads (HiGHS) from the parent: spawn, not fork
    mp.set_start_method("spawn", force=True)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="4,8,16")
    ap.add_argument("--cap", type=float, default=300.0)
    args = ap.parse_args()
    _end_to_end()
    _per_step()
    ids = [
        "gain.riccati",
        "tube.tightened_inputs",
        "tube.terminal_invariance",
        "tube.initial_feasibility",
        "tube.disagreement_bound",
    ]
    short = ["gain", "tighten", "terminal+(i)(ii)", "initial", "disagree"]
    print(f"{'graph':6} {'M':>3} " + " ".join(f"{s:>16}" for s in short) + f" {'total s':>8}  verdict")
    for kind in ("path", "cycle"):
        for m in [int(v) for v in args.sizes.split(",")]:
            q: mp.Queue = mp.Queue()  # type: ignore[type-arg]
            p = mp.Process(target=_case, args=(kind, m, q))
            p.start()
            p.join(args.cap)
            if p.is_alive():
                p.terminate()
                p.join()
                print(f"{kind:6} {m:3d}  stopped at the {args.cap:.0f} s cap")
                continue
            if q.empty():
                print(f"{kind:6} {m:3d}  crashed")
                continue
            verdict, total, times, why = q.get()
            # the terminal set search is charged to terminal_constraints; report it with (i)+(ii)
            term = times.get("tube.terminal_constraints", 0) + times.get("tube.terminal_invariance", 0)
            vals = [times.get(ids[0], 0), times.get(ids[1], 0), term, times.get(ids[3], 0), times.get(ids[4], 0)]
            print(f"{kind:6} {m:3d} " + " ".join(f"{v:16.2f}" for v in vals) + f" {total:8.2f}  {verdict}  {why}")


if __name__ == "__main__":
    main()
