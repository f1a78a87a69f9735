"""Benchmark (tube scheme): terminal sets at network sizes, end to end.

Printed, never asserted.  Tables:

1. The oscillator example (its A, B, Q, R, u bound) on path, cycle and random 3-regular
   graphs, M = 4 … 64, once per terminal kind: verdict, the kind proved, index and rows
   (polytope) or α and ρ (ellipsoid), seconds per certificate, the seconds of
   ``certify check`` on the written bundle (a fresh interpreter), and in the same run a
   float-LP Gilbert–Tan loop written the usual way (one cold LP per row over all rows,
   stopping when every next-step row is within 1e-6 of its bound) on the same tightened
   data — the baseline the exact proof is measured against.
2. ``--large``: the ellipsoid on random 3-regular graphs of 100 and 1000 oscillators
   (N = 40, u = 1, w = 0.0005).
3. Ten double integrators on a cycle as a new user writes them (u = 1, w = 0.01, N = 10).
4. The shipped example end to end, and Algorithm 1's per-step time.

The disturbance bound of the scale table is w = 0.04/M² on paths and cycles (about half
the largest w whose limit set still has interior on a path) and 0.0005 on 3-regular
graphs, so that the terminal sets exist.

    python bench/bench_tube.py [--sizes 4,8,16,32] [--kinds polytope,ellipsoid] [--cap SECONDS] [--large]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any


def _scenario(family: str, m: int, kind: str, w: str, horizon: int = 10, u: str | None = None):  # type: ignore[no-untyped-def]
    import tomllib

    from certify.input.examples import example_text
    from certify.input.scenario import scenario_from_dict

    doc = tomllib.loads(example_text("oscillators"))
    doc["graph"] = {"family": family, "agents": m}
    if family == "random_regular":
        doc["graph"].update({"degree": 3, "seed": 1})
    doc["bounds"]["w_inf"] = w
    if u is not None:
        doc["bounds"]["u_inf"] = u
    doc["mpc"]["horizon"] = horizon
    doc["mpc"]["terminal"] = kind
    # a small spread around agreement, scaled with the disturbance
    base = [[-0.8, 1.1], [1.2, -0.8], [-0.9, -1.4], [-1.2, 0.4]]
    scale = 10 * float(w)
    doc["initial"] = {"x0": [[f"{v * scale:.3g}" for v in base[i % 4]] for i in range(m)]}
    return scenario_from_dict(doc)


def _double_integrators():  # type: ignore[no-untyped-def]
    from certify.input.examples import example_text
    from certify.input.scenario import loads_scenario

    return loads_scenario(example_text("double_integrators_cycle"))


def _check_seconds(result: Any) -> tuple[float, str]:
    """``certify check`` of the written bundle in a fresh interpreter."""
    from certify.bundle import make_bundle, write_json_atomic

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bundle.json"
        from certify.results import Crosscheck

        write_json_atomic(path, make_bundle(result, crosscheck=Crosscheck.skipped("bench"), command="bench"))
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "certify.cli", "check", str(path)], capture_output=True, text=True)
        return time.perf_counter() - t0, "ok" if proc.returncode == 0 else f"exit {proc.returncode}"


def _baseline(result: Any, cap: float, tol: float = 1e-6, max_steps: int = 2000) -> tuple[str, float]:
    """The usual float loop on the same data: cold LPs over all rows, tolerance stop."""
    import numpy as np

    from certify.tube.polytope import _float_supports, float_model
    from sets._lp import maximize

    tm = result.tube.model
    fm = float_model(tm)
    t0 = time.perf_counter()
    sig = np.zeros(fm.g.size)
    R = fm.GLK.copy()
    for _ in range(tm.N):
        sig = sig + _float_supports(fm, R)
        R = R @ fm.Phi
    rows, rhs = [fm.GCD], [fm.g - sig]
    CP = fm.GCD.copy()
    for t in range(max_steps):
        sig = sig + _float_supports(fm, R)
        R = R @ fm.Phi
        H, h = np.vstack(rows), np.concatenate(rhs)
        CP = CP @ fm.Phi_D
        b = fm.g - sig
        if b.min() <= 0:
            return f"empty at {t + 1}", time.perf_counter() - t0
        done = True
        for row, bound in zip(CP, b, strict=True):
            r = maximize(row, H, h)
            if r.value is None or r.value > bound + tol:
                done = False
                break
        if done:
            return f"index {t}", time.perf_counter() - t0
        if time.perf_counter() - t0 > cap:
            return f"> {cap:.0f} s (step {t})", time.perf_counter() - t0
        rows.append(CP)
        rhs.append(b)
    return f"no stop in {max_steps}", time.perf_counter() - t0


def _summary(result: Any) -> dict[str, Any]:
    term = next(c for c in result.certificates if c.id == "tube.terminal_constraints")
    info = term.info or {}
    times = {c.id: c.elapsed for c in result.certificates}
    why = next((f"{c.id}: {c.reason[:90]}" for c in result.certificates if c.required and c.status.value != "PASS"), "")
    if info.get("kind") == "polytope":
        shape = f"index {info.get('index')}, {info.get('rows')} rows"
    elif info.get("kind") == "ellipsoid":
        shape = f"α {info.get('alpha', 0):.3g}, ρ {info.get('rho', 0):.4f}"
    else:
        shape = "-"
    return {"verdict": result.verdict.value, "kind": info.get("kind", "-"), "shape": shape, "times": times, "why": why}


def _case(
    family: str, m: int, kind: str, w: str, horizon: int, u: str | None, baseline: bool, cap: float, q: mp.Queue[Any]
) -> None:
    from certify.pipeline import run_certificates

    s = _double_integrators() if family == "di10" else _scenario(family, m, kind, w, horizon, u)
    t0 = time.perf_counter()
    r = run_certificates(s)
    total = time.perf_counter() - t0
    out = _summary(r)
    out["total"] = total
    out["check"] = _check_seconds(r) if out["verdict"] == "CERTIFIED" or r.tube is not None else (0.0, "-")
    out["baseline"] = _baseline(r, cap) if baseline and r.tube is not None and r.tube.model is not None else ("-", 0.0)
    # only small data on the queue: a large object blocks the child until the parent reads
    q.put(out)


_IDS = (
    "gain.riccati",
    "tube.tightened_inputs",
    "tube.terminal_constraints",
    "tube.initial_feasibility",
    "tube.disagreement_bound",
)
_SHORT = ("gain", "tighten", "terminal", "initial", "disagree")


def _row(label: str, args: tuple[Any, ...], cap: float) -> None:
    q: mp.Queue = mp.Queue()  # type: ignore[type-arg]
    p = mp.Process(target=_case, args=(*args, cap, q))
    t0 = time.perf_counter()
    p.start()
    out = None
    while p.is_alive() and time.perf_counter() - t0 < 3 * cap:
        try:
            out = q.get(timeout=1.0)
            break
        except Exception:  # noqa: BLE001 - queue.Empty; keep waiting
            continue
    p.join(5)
    if p.is_alive():
        p.terminate()
        p.join()
    if out is None:
        print(f"{label}  stopped at the {3 * cap:.0f} s cap")
        return
    t = out["times"]
    secs = " ".join(f"{t.get(i, 0.0):8.2f}" for i in _IDS)
    base, bsec = out["baseline"]
    print(
        f"{label} {out['verdict']:>13} {out['kind']:>9} {out['shape']:>26} {secs} {out['total']:8.2f} "
        f"{out['check'][0]:7.2f} {out['check'][1]:>4}  {base:>16} {bsec:7.2f}  {out['why']}",
        flush=True,
    )


def _header(first: str) -> None:
    print(
        f"{first} {'verdict':>13} {'kind':>9} {'shape':>26} "
        + " ".join(f"{s:>8}" for s in _SHORT)
        + f" {'run s':>8} {'check s':>7} {'':>4}  {'float GT (tol)':>16} {'its s':>7}  first unproved",
        flush=True,
    )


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
    ap.add_argument("--sizes", default="4,8,16,32")
    ap.add_argument("--families", default="path,cycle,random_regular")
    ap.add_argument("--kinds", default="polytope,ellipsoid")
    ap.add_argument("--cap", type=float, default=300.0, help="seconds per baseline; a case is stopped at 3× this")
    ap.add_argument("--large", action="store_true", help="also the ellipsoid at M = 100 and 1000 (3-regular)")
    ap.add_argument("--skip-small", action="store_true", help="only the tables, not the end-to-end lines")
    args = ap.parse_args()
    if not args.skip_small:
        _end_to_end()
        _per_step()
    sizes = [int(v) for v in args.sizes.split(",")]
    print("\nTerminal sets at scale (oscillators, N = 10)")
    _header(f"{'graph':>14} {'M':>4} {'asked':>9}")
    for family in args.families.split(","):
        for m in sizes:
            w = "0.0005" if family == "random_regular" else f"{0.04 / m**2:.3g}"
            for kind in args.kinds.split(","):
                label = f"{family:>14} {m:4d} {kind:>9}"
                _row(label, (family, m, kind, w, 10, None, kind == "polytope"), args.cap)
    if args.large:
        print("\nEllipsoids on random 3-regular graphs (N = 40, u = 1, w = 0.0005)")
        _header(f"{'graph':>14} {'M':>4} {'asked':>9}")
        for m in (100, 1000):
            _row(
                f"{'random_regular':>14} {m:4d} {'ellipsoid':>9}",
                ("random_regular", m, "ellipsoid", "0.0005", 40, "1", False),
                args.cap,
            )
    print("\nTen double integrators on a cycle (u = 1, w = 0.01, N = 10), no simulation")
    _header(f"{'graph':>14} {'M':>4} {'asked':>9}")
    _row(f"{'cycle':>14} {10:4d} {'auto':>9}", ("di10", 10, "auto", "0.01", 10, None, True), args.cap)


if __name__ == "__main__":
    main()
