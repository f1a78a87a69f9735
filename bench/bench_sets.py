"""Benchmark (issue sets/): maximal admissible set of the oscillator example's disagreement
dynamics on path graphs, M = 4, 8, 16, 32, 64.  Printed, never asserted.

Coordinates of docs/theory.md §2: x = (V⊗I)z with V = [I; −1ᵀ], Φ_D = (W⊗I)Φ(V⊗I), output
u = (L⊗K)(V⊗I)z, |u_i| ≤ 1/10, K designed for each graph by the modified Riccati equation
(docs/theory.md §4).  Columns: determination index, rows of the set, rows kept after exact
redundancy removal, float search time, exact verification time (the dual witnesses of the
stopping step and the minimality point), a tolerance-stop baseline written the usual way
(stop when a float LP says the next step's rows are within 1e-6 of redundant), the
index at which the `polytope` package's set equality stops the same loop (if installed;
M ≤ 16 only), and the time of the exact loop alone (``search=False``: the exact stopping
test at every step; M ≤ 16 only) — ``maximal_admissible_set`` runs the float Gilbert–Tan
search first and proves its index exactly.

    python bench/bench_sets.py [--sizes 4,8,16,32] [--cap SECONDS] [--redundancy]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import time
from fractions import Fraction


def _system(m: int):  # type: ignore[no-untyped-def]
    import networkx as nx
    import numpy as np

    from certify.design.tube import design_gain
    from certify.trusted.core.exact import rationalise_matrix

    L = nx.laplacian_matrix(nx.path_graph(m)).toarray()
    ev = np.linalg.eigvalsh(L.astype(float))
    A = np.array([[0.0, 1.0], [-1.0, 0.0]])
    B = np.array([[0.5], [0.5]])
    d = design_gain(A, B, np.diag([2.0, 1.0]), np.eye(1), 1e-3, float(ev[1]), float(ev[-1]))
    K = rationalise_matrix(d.K.tolist(), digits=10)
    Aq = [[Fraction(0), Fraction(1)], [Fraction(-1), Fraction(0)]]
    Bq = [[Fraction(1, 2)], [Fraction(1, 2)]]
    BK = [[Bq[i][0] * K[0][j] for j in range(2)] for i in range(2)]
    n = 2
    N = m * n
    Phi = [[Fraction(0)] * N for _ in range(N)]
    LK = [[Fraction(0)] * N for _ in range(m)]
    for a in range(m):
        for b in range(m):
            for i in range(n):
                for j in range(n):
                    Phi[a * n + i][b * n + j] = (Aq[i][j] if a == b else 0) + int(L[a][b]) * BK[i][j]
            for j in range(n):
                LK[a][b * n + j] = int(L[a][b]) * K[0][j]
    # D-coordinates
    V = [[Fraction(int(i == j)) for j in range(m - 1)] for i in range(m - 1)] + [[Fraction(-1)] * (m - 1)]

    def kronI(M):  # type: ignore[no-untyped-def]
        r, c = len(M), len(M[0])
        return [[M[i][j] if k == l else Fraction(0) for j in range(c) for l in range(n)] for i in range(r) for k in range(n)]

    VI = kronI(V)
    WI = kronI([[Fraction(int(i == j)) for j in range(m)] for i in range(m - 1)])

    def mm(X, Y):  # type: ignore[no-untyped-def]
        Yt = list(zip(*Y, strict=True))
        return [[sum((x * y for x, y in zip(r, c, strict=True)), Fraction(0)) for c in Yt] for r in X]

    PhiD = mm(mm(WI, Phi), VI)
    CD = mm(LK, VI)
    return PhiD, CD


def _tolerance_baseline(PhiD, CD, Y, tol=1e-6, max_steps=500):  # type: ignore[no-untyped-def]
    """The usual float loop: stop when every next-step row's LP value is within tol."""
    import numpy as np

    from sets._lp import maximize

    Pf = np.array(PhiD, dtype=float)
    C = np.array(CD, dtype=float)
    G = np.array(Y.H, dtype=float)
    g = np.array(Y.h, dtype=float)
    rows = [G @ C]
    rhs = [g]
    CP = C.copy()
    for t in range(max_steps):
        H = np.vstack(rows)
        h = np.concatenate(rhs)
        CP = CP @ Pf
        nxt = G @ CP
        if all((r := maximize(row, H, h)).value is not None and r.value <= b + tol for row, b in zip(nxt, g, strict=True)):
            return t
        rows.append(nxt)
        rhs.append(g)
    return None


def _polytope_package_baseline(PhiD, CD, Y, max_steps=200):  # type: ignore[no-untyped-def]
    """The same loop with the `polytope` package, stopping on its set equality (a
    tolerance/volume test).  Returns None when the package is not installed."""
    import contextlib
    import io
    import warnings

    warnings.simplefilter("ignore")
    try:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            import polytope as pc
    except ImportError:
        return None
    import numpy as np

    Pf = np.array(PhiD, dtype=float)
    C = np.array(CD, dtype=float)
    G = np.array(Y.H, dtype=float)
    g = np.array(Y.h, dtype=float)
    O = pc.Polytope(G @ C, g)
    CP = C.copy()
    for t in range(max_steps):
        CP = CP @ Pf
        nxt = O.intersect(pc.Polytope(G @ CP, g))
        if nxt == O:
            return t
        O = nxt
    return f">{max_steps}"


def _case(m: int, redundancy: bool, q: mp.Queue) -> None:  # type: ignore[type-arg]
    from sets import HPolytope, maximal_admissible_set

    PhiD, CD = _system(m)
    u = Fraction(1, 10)
    Y = HPolytope(
        [[int(i == j) for j in range(m)] for i in range(m)] + [[-int(i == j) for j in range(m)] for i in range(m)],
        [u] * (2 * m),
    )
    t0 = time.perf_counter()
    O = maximal_admissible_set(PhiD, CD, Y)
    t1 = time.perf_counter()
    # exact re-verification of the recorded proof (dual witnesses and the minimality point)
    P = O.polytope
    ok = O.verify()
    t2 = time.perf_counter()
    kept = P.remove_redundancy().rows if redundancy else None
    t3 = time.perf_counter()
    base = _tolerance_baseline(PhiD, CD, Y)
    t4 = time.perf_counter()
    pkg = _polytope_package_baseline(PhiD, CD, Y) if m <= 16 else "skipped"
    # the same set by the exact loop alone (every step's stopping test exact), the engine
    # before the float search came first: same index, rows and witnesses (tests/test_sets.py)
    t5 = time.perf_counter()
    exact_only = None
    if m <= 16:
        same = maximal_admissible_set(PhiD, CD, Y, search=False)
        exact_only = time.perf_counter() - t5
        assert same.index == O.index and same.polytope.rows == P.rows
    q.put((O.index, P.rows, kept, t1 - t0, t2 - t1, t3 - t2, base, t4 - t3, pkg, ok, O.minimality is not None, exact_only))


def main() -> None:
    # children must not inherit solver threads (HiGHS) from the parent: spawn, not fork
    mp.set_start_method("spawn", force=True)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="4,8,16,32")
    ap.add_argument("--cap", type=float, default=300.0)
    ap.add_argument("--redundancy", action="store_true", help="also time exact redundancy removal")
    args = ap.parse_args()
    head = f"{'M':>3} {'dim':>4} {'index':>5} {'rows':>6} {'kept':>6} {'search s':>9} {'verify s':>9} {'redund s':>9}"
    print(head + f" {'tol-stop':>8} {'base s':>7} {'polytope':>8} {'exact-only s':>12}  proof")
    for m in [int(v) for v in args.sizes.split(",")]:
        q: mp.Queue = mp.Queue()  # type: ignore[type-arg]
        p = mp.Process(target=_case, args=(m, args.redundancy, q))
        p.start()
        p.join(args.cap)
        if p.is_alive():
            p.terminate()
            p.join()
            print(f"{m:3d} {2 * (m - 1):4d}  stopped at the {args.cap:.0f} s cap")
            continue
        if q.empty():
            print(f"{m:3d}  crashed")
            continue
        idx, rows, kept, ts, tv, tr, base, tb, pkg, ok, minimal, exact_only = q.get()
        kept_s = "" if kept is None else str(kept)
        tr_s = "" if kept is None else f"{tr:9.2f}"
        print(
            f"{m:3d} {2 * (m - 1):4d} {idx:5d} {rows:6d} {kept_s:>6} {ts:9.2f} {tv:9.2f} {tr_s:>9} "
            f"{str(base):>8} {tb:7.2f} {str(pkg):>8} {'—' if exact_only is None else f'{exact_only:.2f}':>12}  "
            f"{'verified' if ok else 'FAILED'}{', minimal' if minimal else ''}"
        )


if __name__ == "__main__":
    main()
