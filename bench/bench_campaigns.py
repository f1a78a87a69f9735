"""Campaign throughput (examples per second, small systems) and sweep scaling with 1 and
2 workers, in a process pool and on a Dask LocalCluster (printed, not asserted).

Run: ``python bench/bench_campaigns.py [--examples 20] [--points 8]``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from certify.campaigns.fuzz import run_campaign
from certify.campaigns.sweep import load_grid, sweep

GRID = """
[base]
example = "stable"

[axes]
"bounds.w_inf" = {w}
"mpc.horizon" = [4, 6]

[options]
out = "out"
no_sim = true
no_report = true
"""


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--examples", type=int, default=20)
    ap.add_argument("--points", type=int, default=8, help="grid points (even)")
    args = ap.parse_args()
    print(f"{'campaign':22} {'examples':>8} {'seconds':>8} {'examples/s':>10}  verdicts")
    for protocol, prop in (
        ("tube", "soundness"),
        ("tube", "check"),
        ("tube", "relabel"),
        ("dmpc", "soundness"),
        ("dmpc", "check"),
    ):
        t0 = time.perf_counter()
        r = run_campaign(prop, protocol=protocol, examples=args.examples, seed=0)
        dt = time.perf_counter() - t0
        counts = ", ".join(f"{k} {v}" for k, v in sorted(r.verdicts.items()))
        flag = "  COUNTEREXAMPLE: " + r.message if r.counterexample else ""
        print(f"{protocol + ' ' + prop:22} {r.examples:8d} {dt:8.1f} {r.examples / dt:10.2f}  {counts}{flag}", flush=True)
    w = [f"{0.001 * (k + 1):.3f}" for k in range(args.points // 2)]
    print(f"\n{'sweep':22} {'workers':>7} {'points':>6} {'seconds':>8} {'points/s':>8}")
    for mode in ("pool", "local"):
        for workers in (1, 2):
            with tempfile.TemporaryDirectory() as d:
                g = Path(d) / "grid.toml"
                g.write_text(GRID.format(w="[" + ", ".join(w) + "]"))
                grid = load_grid(g)
                t0 = time.perf_counter()
                rows = sweep(grid, mode=mode, workers=workers, progress=lambda m: None)
                dt = time.perf_counter() - t0
            name = "process pool" if mode == "pool" else "dask LocalCluster"
            print(f"{name:22} {workers:7d} {len(rows):6d} {dt:8.1f} {len(rows) / dt:8.2f}", flush=True)


if __name__ == "__main__":
    main()
