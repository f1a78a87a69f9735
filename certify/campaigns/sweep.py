"""``certify sweep GRID.toml``: certify every point of a parameter grid, locally or on Dask.

A grid file names a base scenario and the axes to vary::

    [base]
    example = "oscillators"          # or file = "my.toml" (relative to the grid file)

    [axes]                           # dotted scenario keys; the grid is their product
    "bounds.w_inf" = [0.001, 0.003]
    "mpc.horizon" = [6, 10]

    [options]                        # all optional
    out = "sweep-out"                # default: ./sweep-out/<grid file stem>
    no_sim = true                    # skip the simulation cross-checks
    no_report = false                # skip the per-point HTML reports
    fit_x0 = false                   # true: repeat x0's rows when an axis changes the agent count

Every point is validated before anything runs (a bad value is one message naming the
axis, exit 2).  Each point writes ``OUT/<name>/certificate.json`` and ``report.html``;
``OUT/results.csv`` holds one row per point and ``OUT/index.html`` links the reports.  A
point whose bundle already exists with the same scenario sha256 is skipped, so an
interrupted sweep resumes where it stopped.  Points run in a local process pool by
default, or on Dask: a LocalCluster, or an existing scheduler by address.
"""

from __future__ import annotations

import copy
import csv
import io
import itertools
import json
import re
import sys
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from certify.design import designed_from_dict
from certify.input.scenario import loads_document, read_scenario, read_text_file, refuse_tool_fields, scenario_from_dict
from certify.trusted.checker import passes_check
from certify.trusted.core.errors import ScenarioError
from certify.trusted.core.pool import SpawnPool
from certify.trusted.core.scenario import graph_from_section

__all__ = ["Grid", "load_grid", "run_point", "sweep", "reusable_row", "executor", "set_field", "slug", "RESULT_COLUMNS"]

RESULT_COLUMNS = (
    "index",
    "name",
    "scenario_sha256",
    "status",
    "verdict",
    "exit_code",
    "smallest_margin",
    "smallest_margin_id",
    "first_not_pass",
    "first_not_pass_reason",
    "alarms",
    "certificate_seconds",
    "wall_seconds",
    "error",
)
TIMING_COLUMNS = ("certificate_seconds", "wall_seconds", "status")
"""Columns that may differ between two runs of the same grid (time, skipped or ran)."""

_GRAPH_FORMS = ("laplacian", "edges", "family")


@dataclass(frozen=True)
class Grid:
    """A validated grid: the point scenarios (canonical dicts) and where they go."""

    name: str
    axes: tuple[tuple[str, tuple[Any, ...]], ...]
    points: tuple[dict[str, Any], ...]  # canonical scenario dicts
    values: tuple[tuple[str, ...], ...]  # the axis values of each point, as text
    out: Path
    no_sim: bool
    no_report: bool


def slug(v: Any) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", str(v))[:40]


def set_field(doc: dict[str, Any], path: str, value: Any) -> None:
    keys = path.split(".")
    node = doc
    for k in keys[:-1]:
        node = node.setdefault(k, {})
        if not isinstance(node, dict):
            raise ScenarioError(f"axes.{path}", f"{k} is not a table in the base scenario")
    if keys[0] == "graph" and len(keys) == 2 and keys[1] in _GRAPH_FORMS:
        for other in _GRAPH_FORMS:  # the point's graph form replaces the base's
            if other != keys[1]:
                node.pop(other, None)
    node[keys[-1]] = value


def load_grid(path: str | Path) -> Grid:
    """Read and validate a grid file (every point is a valid scenario)."""
    p = Path(path)
    g = loads_document(read_text_file(p, where="grid"), where="grid")
    unknown = set(g) - {"base", "axes", "options"}
    if unknown:
        raise ScenarioError(f"grid.{sorted(unknown)[0]}", "unknown key (expected [base], [axes], [options])")
    base = g.get("base")
    if not isinstance(base, dict) or len(set(base) & {"example", "file"}) != 1 or set(base) - {"example", "file"}:
        raise ScenarioError("base", 'give exactly one of example = "NAME" or file = "PATH"')
    if "example" in base:
        from certify.input.examples import example_text

        try:
            btext = example_text(str(base["example"]))
        except Exception as exc:
            raise ScenarioError("base.example", str(exc)) from None
    else:
        bp = (p.parent / str(base["file"])).resolve()
        btext = read_text_file(bp, where="base.file")
    bdoc = loads_document(btext, where="base")
    refuse_tool_fields(bdoc)
    base_s = read_scenario(bdoc)
    axes_t = g.get("axes")
    if not isinstance(axes_t, dict) or not axes_t:
        raise ScenarioError("axes", "give at least one axis: a dotted scenario key and a list of values")
    axes = []
    for k, vals in axes_t.items():
        if not isinstance(vals, list) or not vals:
            raise ScenarioError(f"axes.{k}", "expected a nonempty list of values")
        axes.append((str(k), tuple(vals)))
    opts = g.get("options", {})
    if not isinstance(opts, dict):
        raise ScenarioError("options", "expected a table")
    extra = set(opts) - {"out", "no_sim", "no_report", "fit_x0"}
    if extra:
        raise ScenarioError(f"options.{sorted(extra)[0]}", "unknown key (expected out, no_sim, no_report, fit_x0)")
    for b in ("no_sim", "no_report", "fit_x0"):
        if b in opts and not isinstance(opts[b], bool):
            raise ScenarioError(f"options.{b}", "expected true or false")
    points, values = [], []
    for combo in itertools.product(*(vals for _, vals in axes)):
        doc = copy.deepcopy(bdoc)
        labels = []
        for (k, _), v in zip(axes, combo, strict=True):
            set_field(doc, k, copy.deepcopy(v))
            labels.append(str(v))
        doc["name"] = "__".join(
            [base_s.name] + [f"{k.split('.')[-1]}-{slug(v)}" for (k, _), v in zip(axes, combo, strict=True)]
        )
        where = ", ".join(f"{k} = {v}" for (k, _), v in zip(axes, combo, strict=True))
        try:
            if opts.get("fit_x0"):
                _fit_x0(doc)
            s = designed_from_dict(doc)  # a designed gain is designed here, once per point
        except ScenarioError as exc:
            raise ScenarioError(f"axes ({where}): {exc.field}", exc.message) from None
        points.append(s.canonical)
        values.append(tuple(labels))
    out = Path(str(opts["out"])) if "out" in opts else Path("sweep-out") / p.stem
    if "out" in opts and not Path(str(opts["out"])).is_absolute():
        out = p.parent / str(opts["out"])
    return Grid(
        p.stem,
        tuple(axes),
        tuple(points),
        tuple(values),
        out,
        bool(opts.get("no_sim", False)),
        bool(opts.get("no_report", False)),
    )


def _fit_x0(doc: dict[str, Any]) -> None:
    """Repeat x0's rows cyclically to the point's agent count (options.fit_x0)."""
    from certify.input.scenario import expand_graph

    M = graph_from_section(expand_graph(doc["graph"]))[0].agents
    rows = doc["initial"]["x0"]
    doc["initial"]["x0"] = [rows[i % len(rows)] for i in range(M)]


_ONE_AT_A_TIME = threading.Lock()
"""mascert's exact core (python-flint) and its LP layer are not safe to run from two
threads of one process at once (two threads crashed the interpreter in a test), so a
worker process certifies one point at a time, whatever threads its scheduler gives it."""


def run_point(canonical_json: str, out_dir: str, no_sim: bool, no_report: bool) -> dict[str, Any]:
    """Certify one point (in a worker): write its bundle and report, return its CSV row."""
    with _ONE_AT_A_TIME:
        return _run_point(canonical_json, out_dir, no_sim, no_report)


def _run_point(canonical_json: str, out_dir: str, no_sim: bool, no_report: bool) -> dict[str, Any]:
    from certify.bundle import write_json_atomic
    from certify.run import execute

    t0 = time.perf_counter()
    doc = json.loads(canonical_json)
    s = scenario_from_dict(doc)
    out = Path(out_dir) / s.name
    row: dict[str, Any] = {"name": s.name, "scenario_sha256": s.sha256, "status": "ran", "error": ""}
    try:
        bundle = execute(
            s,
            command=f"certify run {s.name}.toml  (from certify sweep)",
            simulate=not no_sim,
            not_simulated="options.no_sim",
        ).bundle
        write_json_atomic(out / "certificate.json", bundle)
        if not no_report:
            from reports import write_report

            write_report(bundle, out / "report.html")
        row.update(_row_from_bundle(bundle))
    except Exception as exc:  # a crash is recorded in the row, not hidden; the sweep goes on
        row.update(status="error", verdict="", exit_code="", error=f"{type(exc).__name__}: {exc}")
    row["wall_seconds"] = round(time.perf_counter() - t0, 3)
    return row


def _row_from_bundle(bundle: dict[str, Any]) -> dict[str, Any]:
    from certify.certificate import Verdict
    from certify.exitcodes import EXIT_CODES

    certs = bundle["certificates"]
    margins = [(c["margin"], c["id"]) for c in certs if c.get("margin") is not None and c.get("required", True)]
    low = min(margins) if margins else (None, "")
    alarms = len((bundle.get("crosscheck") or {}).get("contradictions") or [])
    required = [c for c in certs if c.get("required", True)]
    # the certificate that decides the verdict: the first FAIL, else the first undecided one
    blocking = next((c for c in required if c["status"] == "FAIL"), None) or next(
        (c for c in required if c["status"] != "PASS"), None
    )
    return {
        "first_not_pass": "" if blocking is None else f"{blocking['id']} {blocking['status']}",
        "first_not_pass_reason": "" if blocking is None else " ".join(str(blocking.get("reason") or "").split()),
        "verdict": bundle["verdict"],
        "exit_code": 4 if alarms else EXIT_CODES[Verdict(bundle["verdict"])],
        "smallest_margin": "" if low[0] is None else f"{low[0]:.6g}",
        "smallest_margin_id": low[1],
        "alarms": alarms,
        "certificate_seconds": round(sum(float(c.get("elapsed", 0.0)) for c in certs), 3),
    }


def reusable_row(out: Path, point: dict[str, Any]) -> dict[str, Any] | None:
    """The row of a point already certified with the same scenario hash, else None.

    A bundle found on disk is evidence, not a result: it is re-checked exactly (``certify
    check``) before its verdict is reused, and a bundle that does not check is run again."""
    from certify.input.scenario import scenario_sha256

    p = out / point["name"] / "certificate.json"
    try:
        b = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if b.get("scenario_sha256") != scenario_sha256(point) or not passes_check(b):
        return None
    row = {
        "name": point["name"],
        "scenario_sha256": b["scenario_sha256"],
        "status": "skipped",
        "error": "",
        "wall_seconds": 0.0,
    }
    row.update(_row_from_bundle(b))
    return row


def _star(call: tuple[Callable[..., Any], tuple[Any, ...]]) -> Any:
    """``fn(*args)`` for a spawned worker (module-level, so that it pickles)."""
    fn, args = call
    return fn(*args)


POOL_WORTH_SECONDS = 4.0
"""A pool of spawned processes starts only for points (or probes) measured to take at least
this long each: a spawned worker is ready for its first point about 3 s after it starts (a
fresh interpreter importing the pipeline and its solvers, measured on the CI machine), so
shorter points run faster here, one at a time."""


def worth_a_pool(seconds_per_point: float, remaining: int, workers: int) -> bool:
    """Whether ``remaining`` points of about ``seconds_per_point`` each gain from a pool."""
    return workers > 1 and remaining >= 2 and seconds_per_point >= POOL_WORTH_SECONDS


def _serial(fn: Callable[..., Any], jobs: list[tuple[int, tuple[Any, ...]]]) -> Iterable[tuple[int, Any]]:
    """The executor of one process: each job here, in order."""
    return ((i, fn(*args)) for i, args in jobs)


def _noop() -> None:
    return None


def serial_executor() -> tuple[Callable[..., Iterable[tuple[int, Any]]], Callable[[], None]]:
    """The ``(submit_all, close)`` pair of :func:`executor` for this process alone."""
    return _serial, _noop


def executor(
    mode: str, workers: int, dask_processes: bool
) -> tuple[Callable[..., Iterable[tuple[int, Any]]], Callable[[], None]]:
    """A ``submit_all(fn, jobs) → iterator of (index, result)`` and a closer."""
    if mode == "pool":  # one result per job, in the jobs' order, on one set of spawned processes
        pool = SpawnPool(workers, what="points")

        def submit_all(fn: Callable[..., Any], jobs: list[tuple[int, tuple[Any, ...]]]) -> Iterable[tuple[int, Any]]:
            calls = [(fn, args) for _, args in jobs]
            return zip((i for i, _ in jobs), pool.map(_star, calls), strict=True)

        return submit_all, pool.close
    from dask.distributed import Client, LocalCluster
    from dask.distributed import as_completed as das_completed

    if mode == "local":
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=dask_processes, dashboard_address=None)
        client = Client(cluster)
    else:
        cluster = None
        client = Client(mode)

    def submit_all_dask(fn: Callable[..., Any], jobs: list[tuple[int, tuple[Any, ...]]]) -> Iterable[tuple[int, Any]]:
        futs = {client.submit(fn, *args, pure=False): i for i, args in jobs}
        for f in das_completed(list(futs)):
            yield futs[f], f.result()

    def close() -> None:
        client.close()
        if cluster is not None:
            cluster.close()

    return submit_all_dask, close


def sweep(
    grid: Grid,
    *,
    mode: str = "pool",
    workers: int = 2,
    dask_processes: bool = True,
    progress: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """Run every point (skipping those already done); write results.csv and index.html.

    ``mode``: ``"pool"`` (a local process pool), ``"local"`` (a dask.distributed
    LocalCluster; ``dask_processes=False`` keeps it in-process) or a scheduler address.
    """
    say = progress or (lambda m: print(m, file=sys.stderr, flush=True))
    grid.out.mkdir(parents=True, exist_ok=True)
    rows: dict[int, dict[str, Any]] = {}
    jobs = []
    for i, pt in enumerate(grid.points):
        done = reusable_row(grid.out, pt)
        if done is not None:
            rows[i] = done
        else:
            jobs.append((i, (json.dumps(pt), str(grid.out), grid.no_sim, grid.no_report)))
    total = len(grid.points)
    say(
        f"sweep {grid.name}: {total} points, {total - len(jobs)} already done, {len(jobs)} to run "
        f"({mode}, {workers} workers)"
    )
    if jobs:
        first: list[tuple[int, dict[str, Any]]] = []
        if mode == "pool" and workers > 1:  # measure one point here before starting a pool
            first = [(jobs[0][0], run_point(*jobs[0][1]))]
            jobs = jobs[1:]
            if not worth_a_pool(float(first[0][1]["wall_seconds"]), len(jobs), workers):
                say(f"  points take {first[0][1]['wall_seconds']:.1f} s: run here, one at a time (see POOL_WORTH_SECONDS)")
                workers = 1
        submit_all, close = executor(mode, workers, dask_processes) if workers > 1 or mode != "pool" else (_serial, _noop)
        try:
            for k, (i, row) in enumerate(itertools.chain(first, submit_all(run_point, jobs)), start=1):
                rows[i] = row
                say(
                    f"  [{k}/{len(jobs) + len(first)}] {row['name']}: {row.get('verdict') or row['status']} "
                    f"({row['wall_seconds']:.1f} s){'  ' + row['error'] if row['error'] else ''}"
                )
        finally:
            close()
    ordered = []
    for i in range(total):
        r = dict(rows[i])
        r["index"] = i
        for (axis, _), text in zip(grid.axes, grid.values[i], strict=True):
            r[axis] = text
        ordered.append(r)
    write_results(grid, ordered)
    from reports import write_index

    write_index(grid.out)
    return ordered


def results_csv(grid: Grid, rows: list[dict[str, Any]]) -> str:
    """The results table as CSV text (one row per point, axis values last)."""
    buf = io.StringIO()
    cols = list(RESULT_COLUMNS) + [k for k, _ in grid.axes]
    w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({c: r.get(c, "") for c in cols})
    return buf.getvalue()


def write_results(grid: Grid, rows: list[dict[str, Any]]) -> Path:
    from certify.bundle import atomic_write_text

    return atomic_write_text(grid.out / "results.csv", results_csv(grid, rows))
