"""Benchmark: certifying with model error (Theorem H, docs/theory.md §15) against the same
scenario without it, measured in the same run (printed, not asserted).

The tube scheme on platoons of M double integrators on a path (platoon6_spacing's agents and
bounds, x0 spread evenly), with ±2 % actuator gain (``B_rel = 0.02``); the corrected
distributed scheme on random 3-regular graphs (dmpc5's agents, β_s = 9/10), with
``B_rel = 0.01`` and no other disturbance, so the uncertain run is also the first disturbed
one.  Model error only changes the disturbance set, so the ratio should stay near 1 for the
tube and near the disturbed/undisturbed ratio for the distributed scheme.

Run: ``python bench/bench_uncertainty.py [--tube 6 12 24] [--dmpc 100 1000]``.
"""

from __future__ import annotations

import argparse
import copy
import time
import tomllib

from certify.input.examples import example_text
from certify.input.scenario import scenario_from_dict
from certify.pipeline import run_certificates


def _platoon(M: int) -> dict:
    doc = tomllib.loads(example_text("platoon6_spacing"))
    doc["graph"] = {"family": "path", "agents": M}
    doc["initial"] = {"x0": [[str(round(0.2 - 0.4 * i / max(M - 1, 1), 6)), "0"] for i in range(M)]}
    return doc


def _timed(doc: dict) -> tuple[str, float]:
    t = time.perf_counter()
    r = run_certificates(scenario_from_dict(doc))
    return r.verdict.value, time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tube", type=int, nargs="*", default=[6, 8, 10, 12])
    ap.add_argument("--dmpc", type=int, nargs="*", default=[100, 1000])
    args = ap.parse_args()
    print("Tube scheme, platoon on a path, B_rel = 0.02 against nominal (same run)")
    print(f"{'M':>5} {'nominal':>14} {'uncertain':>14} {'nominal s':>9} {'uncertain s':>11} {'ratio':>6}")
    for M in args.tube:
        base = _platoon(M)
        unc = copy.deepcopy(base)
        unc["uncertainty"] = {"B_rel": "0.02"}
        (v0, t0), (v1, t1) = _timed(base), _timed(unc)
        print(f"{M:5d} {v0:>14} {v1:>14} {t0:9.1f} {t1:11.1f} {t1 / t0:6.2f}", flush=True)
    if args.dmpc:
        from bench_dmpc import _document  # the same agents and graphs as bench_dmpc's tables

        print("\nCorrected scheme, random 3-regular graphs, B_rel = 0.01 (no w) against nominal (same run)")
        print(f"{'M':>6} {'nominal':>14} {'uncertain':>14} {'nominal s':>9} {'uncertain s':>11} {'ratio':>6}")
        for M0 in args.dmpc:
            M = M0 + M0 % 2
            base = _document("3-regular", M, 0, "bench_uncertain")
            base["dmpc"] = {"variant": "corrected", "S2": base["dmpc"]["S2"], "beta_s": "9/10"}
            base["mpc"] = {"horizon": 30}
            unc = copy.deepcopy(base)
            unc["uncertainty"] = {"B_rel": "0.01"}
            (v0, t0), (v1, t1) = _timed(base), _timed(unc)
            print(f"{M:6d} {v0:>14} {v1:>14} {t0:9.1f} {t1:11.1f} {t1 / t0:6.2f}", flush=True)


if __name__ == "__main__":
    main()
