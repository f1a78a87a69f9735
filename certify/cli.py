"""The ``certify`` command line.

Exit codes: 0 CERTIFIED (or check passed), 1 NOT CERTIFIED (or check failed), 2 invalid
input or usage, 3 INCONCLUSIVE, 4 a simulation contradicted a PASS, 5 an internal error
(the traceback is written to a log file, whose path is printed).

Only the standard library and the trusted room are imported at start-up: ``certify
check`` runs without numpy, a solver or networkx ever being loaded.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, NoReturn

from certify._version import __version__
from certify.exitcodes import EXIT_CODES, EXIT_INTERNAL, EXIT_USAGE
from certify.input.examples import example_names, example_text
from certify.trusted.core.errors import BundleError, MascertError, ScenarioError, UsageError, printable

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2
        self.print_usage(sys.stderr)
        print(f"certify: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def _count(text: str) -> int:
    """An argparse type: an integer ≥ 1."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number ≥ 1, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number ≥ 1, got {v}")
    return v


def _seconds(text: str) -> float:
    """An argparse type: a positive finite number of seconds."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not 0 < v < float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text}")
    return v


@contextlib.contextmanager
def _first_interrupt_stops() -> Iterator[Callable[[], bool]]:
    """During the simulations: the first Ctrl-C asks them to stop after the current step
    (what they ran is kept, the bundle and the report are written); a second one
    interrupts at once."""
    import signal

    asked = threading.Event()

    def handler(_sig: int, _frame: Any) -> None:
        if asked.is_set():
            raise KeyboardInterrupt
        asked.set()
        print("\n  … stopping the simulation after this step (Ctrl-C again to abort)", file=sys.stderr, flush=True)

    try:
        old = signal.signal(signal.SIGINT, handler)
    except ValueError:  # not the main thread: no handler, no early stop
        yield asked.is_set
        return
    try:
        yield asked.is_set
    finally:
        signal.signal(signal.SIGINT, old)


def _wrapped(text: str, first: str) -> str:
    """A reason printed whole, wrapped to the terminal's width with a hanging indent
    (control characters shown escaped)."""
    import shutil
    import textwrap

    width = max(60, min(shutil.get_terminal_size((100, 24)).columns, 140))
    clean = " ".join(printable(text).split())
    return textwrap.fill(clean, width=width, initial_indent=first, subsequent_indent=" " * len(first))


def _notes(info: Any) -> list[str]:
    """A certificate's hints for the user (``info.notes``), when it has them."""
    notes = info.get("notes") if isinstance(info, dict) else None
    return [str(n) for n in notes] if isinstance(notes, list) else []


def _cmd_run(args: argparse.Namespace) -> int:
    from certify.input.scenario import Draft, load_scenario

    s = load_scenario(args.scenario)  # validated before anything heavy is imported
    from certify.kinds import scheme_of

    scheme = scheme_of(s.placeholder if isinstance(s, Draft) else s)
    if args.dask is not None and not scheme.dask:
        raise UsageError(
            f'--dask runs the distributed scheme\'s local problems (protocol = "dmpc"); this scenario is {scheme.title}'
        )
    from certify.input.scenario import read_text_file
    from certify.run import execute

    out = Path(args.out) if args.out else Path("certify-out") / s.name
    start = time.perf_counter()

    def progress(msg: str) -> None:
        print(f"  … {msg}", file=sys.stderr, flush=True)

    command = "certify run scenario.toml --out .   # in the folder of certificate.json"
    run = execute(
        s,
        command=command,
        simulate=not args.no_sim,
        not_simulated="--no-sim given",
        progress=progress,
        stoppable=_first_interrupt_stops,
        dask=args.dask,
        workers=args.workers,
    )
    result, crosscheck, bundle = run.result, run.crosscheck, run.bundle
    # the scenario is kept beside the bundle, and the command is relative to that folder
    out.mkdir(parents=True, exist_ok=True)
    (out / "scenario.toml").write_text(read_text_file(args.scenario), encoding="utf-8")
    from certify.bundle import write_json_atomic

    path = out / "certificate.json"
    write_json_atomic(path, bundle)
    width = max(len(c.id) for c in result.certificates)
    print(f"{'certificate'.ljust(width)}  {'status':12}  {'margin':>10}  {'time':>7}")
    for c in result.certificates:
        margin = "" if c.margin is None else f"{c.margin:.3g}"
        tag = "" if c.required else "  (info)"
        print(f"{c.id.ljust(width)}  {c.status.value:12}  {margin:>10}  {c.elapsed:6.2f}s{tag}")
        if c.status.value != "PASS" and c.reason:
            print(_wrapped(c.reason, "    ↳ "))
            for note in _notes(c.info):
                print(_wrapped(note, "      note: "))
    if not crosscheck.ran:
        print(f"  simulation not run: {crosscheck.reason or 'no reason recorded'}")
    for name, why in crosscheck.not_run.items():
        print(f"  simulation {name:12} not run: {why}")
    if crosscheck.ran:
        for name, fam in crosscheck.families.items():
            print(
                f"  simulation {name:12} steps {fam.steps:4d}  infeasible {len(fam.infeasible_steps):3d}  "
                f"max|u| {fam.max_abs_u:.4g}  tail disagreement {fam.tail_disagreement:.3g}"
                + (f" (bound {fam.disagreement_bound:.3g})" if fam.disagreement_bound is not None else "")
                + "".join(f"  {note}" for note in fam.notes)
                + (f"  STOPPED at step {fam.stopped_at} of {fam.requested_steps}" if fam.stopped_at is not None else "")
                + (f"  members met {fam.members_met}" if fam.members_met is not None else "")
                + ("  (information: no certificate claims this run)" if fam.information is not None else "")
                + (f"  (claimed by {fam.claimed_by})" if fam.claimed_by is not None else "")
            )
    print(f"\nverdict: {result.verdict.value}   ({time.perf_counter() - start:.2f} s)")
    print(f"bundle:  {path}")
    if not args.no_report:
        try:
            from reports import write_report

            report = write_report(bundle, out / "report.html")
            print(f"report:  {report}")
        except Exception as exc:  # the verdict stands; the report is a rendering of it
            log = _write_log(exc)
            print(f"report:  not written ({type(exc).__name__}: {str(exc)[:200]}); traceback in {log}", file=sys.stderr)
    alarms = crosscheck.contradictions
    if alarms:
        for a in alarms:
            print(
                f"SOUNDNESS ALARM: {a.claim} is contradicted by the {a.family} simulation at step {a.step}: {a.detail}",
                file=sys.stderr,
            )
        return 4
    return EXIT_CODES[result.verdict]


def _cmd_check(args: argparse.Namespace) -> int:
    from certify.trusted.checker import check_bundle
    from certify.trusted.core.jsonio import read_json_file

    bundle = read_json_file(args.bundle)
    if not isinstance(bundle, dict):
        raise BundleError(f"{args.bundle}: not a bundle (a bundle is a JSON object)")
    findings = check_bundle(bundle)
    for f in findings:
        print(f)
    bad = [f for f in findings if not f.ok]
    print(f"\ncheck {'FAILED' if bad else 'passed'}: {len(findings) - len(bad)} ok, {len(bad)} failed")
    return 1 if bad else 0


def _cmd_report(args: argparse.Namespace) -> int:
    from reports import write_index, write_report

    if Path(args.bundle).is_dir():  # a folder of bundles: the index page
        folder = Path(args.bundle)
        print(write_index(folder, Path(args.out) if args.out else None))
        return 0
    from certify.bundle import read_bundle
    from certify.trusted.checker import check_bundle

    bundle = read_bundle(args.bundle)
    failures = [(f.subject, f.detail) for f in check_bundle(bundle) if not f.ok]
    out = Path(args.out) if args.out else Path(args.bundle).with_name("report.html")
    try:
        print(write_report(bundle, out, check_failures=failures))
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        if not failures:
            raise
        raise BundleError(
            f"{args.bundle}: the check failed ({failures[0][0]}: {failures[0][1]}) and the bundle cannot be drawn ({exc!r})"
        ) from None
    if failures:
        print(
            f"the bundle does not pass certify check ({len(failures)} findings failed, e.g. {failures[0][0]}); "
            "the report says so",
            file=sys.stderr,
        )
        return 1
    return 0


def _cmd_fuzz(args: argparse.Namespace) -> int:
    # Hypothesis keeps its files under --out, not in the current folder
    os.environ.setdefault("HYPOTHESIS_STORAGE_DIRECTORY", str(Path(args.out) / ".hypothesis"))
    from certify.campaigns.fuzz import PROPERTIES, fuzz

    profiles = {"ci": 10, "deep": 200}
    examples = args.examples if args.examples is not None else profiles[args.profile]
    props = args.property or [p for p, (_f, prots) in PROPERTIES.items() if args.protocol in prots]
    for p in props:
        if args.protocol not in PROPERTIES[p][1]:
            raise UsageError(f"--property {p} applies to protocol {', '.join(PROPERTIES[p][1])} only")
    print(
        f"certify fuzz: protocol {args.protocol}, {examples} examples per property, seed {args.seed}"
        + (f", time budget {args.time_budget:g} s" if args.time_budget else "")
    )
    results = fuzz(
        props,
        protocol=args.protocol,
        examples=examples,
        seed=args.seed,
        out=Path(args.out),
        budget=args.time_budget,
        n=args.states,
        shrink_budget=args.shrink_budget,
    )
    found = [r for r in results if r.counterexample is not None]
    print(f"\n{'property':12} {'examples':>8} {'time s':>8}  verdicts")
    for r in results:
        counts = ", ".join(f"{k} {v}" for k, v in sorted(r.verdicts.items()))
        flag = (
            "  COUNTEREXAMPLE" if r.counterexample is not None else ("  (time budget reached)" if r.budget_exhausted else "")
        )
        print(f"{r.prop:12} {r.examples:8d} {r.seconds:8.1f}  {counts or '—'}{flag}")
    print(
        "(verdicts count every scenario certified: a property certifies one to three per example — the generated "
        "scenario and its relabelled, transformed or perturbed copies)"
    )
    margins: dict[str, float] = {}
    for r in results:
        for k, m in r.smallest_margins.items():
            margins[k] = min(m, margins.get(k, m))
    if margins:
        print(
            "smallest margins seen: "
            + ", ".join(f"{k} {v:.3g}" for k, v in sorted(margins.items(), key=lambda kv: kv[1])[:6])
        )
    for r in found:
        print(f"COUNTEREXAMPLE ({r.prop}): {r.message}")
        for f in r.files:
            print(f"  written: {f}   (reproduce: certify run {f})")
    idle = [r.prop for r in results if r.examples == 0 and r.counterexample is None]
    if found:
        return 1
    if idle:
        # a property that ran no example has not passed: that is no evidence at all
        print(
            f"{len(idle)} of {len(results)} properties ran no example ({', '.join(idle)}): they are untested, "
            "not passed (raise --time-budget or lower --examples)"
        )
        print(f"no counterexample found in {sum(r.examples for r in results)} examples, but the campaign is incomplete")
        return 3
    print(f"no counterexample found in {sum(r.examples for r in results)} examples")
    return 0


def _cmd_limits(args: argparse.Namespace) -> int:
    from certify.campaigns.limits import limits, region
    from certify.input.scenario import loads_document, read_scenario, read_text_file, refuse_tool_fields

    path = Path(args.scenario)
    if not path.exists() and args.scenario in example_names():
        from certify.input.examples import example_text

        text = example_text(args.scenario)
    else:
        text = read_text_file(path, where="scenario")
    doc = loads_document(text, where="scenario")
    refuse_tool_fields(doc)
    read_scenario(doc)  # validated before any probe runs
    if len(args.vary) > 2:
        raise ScenarioError("--vary", "give one parameter (a limit) or two (a region)")
    mode = "pool" if args.dask is None else args.dask
    out = Path(args.out) if args.out else Path("limits-out") / str(doc.get("name", "scenario"))
    kw = {"value_range": args.range, "rel_tol": args.rel_tol, "out": out, "workers": args.workers, "mode": mode}
    if len(args.vary) == 2:
        reg = region(doc, args.vary[0], args.vary[1], **kw)
        for v, lim in reg.rows:
            got = lim.certified.label if lim.certified else "—"
            print(f"{args.vary[1]} = {v}: certified {args.vary[0]} = {got}")
        print(f"limits: {out / 'limits.json'}\npage:   {out / 'limits.html'}")
        return 0 if any(lim.certified for _v, lim in reg.rows) else 3
    lim = limits(doc, args.vary[0], **kw)
    if lim.certified is not None:
        print(f"certified: {lim.parameter} = {lim.certified.label}  ({out / lim.certified.bundle})")
    else:
        print(f"certified: none in the range ({lim.note})")
    if lim.failing is not None:
        print(f"failing:   {lim.parameter} = {lim.failing.label}  {lim.failing.verdict}: {lim.failing.why[:300]}")
    if lim.note:
        print(f"note:      {lim.note}")
    print(f"limits: {out / 'limits.json'}\npage:   {out / 'limits.html'}")
    return 0 if lim.certified is not None else 3


def _cmd_sweep(args: argparse.Namespace) -> int:
    from certify.campaigns.sweep import load_grid, sweep

    grid = load_grid(args.grid)
    if args.out:
        from dataclasses import replace

        grid = replace(grid, out=Path(args.out))
    mode = "pool" if args.dask is None else args.dask
    rows = sweep(grid, mode=mode, workers=args.workers)
    verdicts: dict[str, int] = {}
    for r in rows:
        key = r.get("verdict") or r["status"]
        verdicts[key] = verdicts.get(key, 0) + 1
    if not rows:
        print("the grid has no point: nothing was certified")
        return 3
    print(f"{len(rows)} points: " + ", ".join(f"{k} {v}" for k, v in sorted(verdicts.items())))
    print(f"results: {grid.out / 'results.csv'}")
    print(f"index:   {grid.out / 'index.html'}")
    if any(r.get("alarms") for r in rows):
        return 4
    return 1 if any(r["status"] == "error" for r in rows) else 0


def _cmd_example(args: argparse.Namespace) -> int:
    if args.name is None:
        import tomllib

        names = example_names()
        width = max(len(n) for n in names)
        for n in names:
            desc = tomllib.loads(example_text(n)).get("description", "")
            print(f"{n.ljust(width)}  {desc}")
        return 0
    sys.stdout.write(example_text(args.name))
    return 0


EXIT_HELP = """exit codes:
  0  CERTIFIED (run), check passed (check)
  1  NOT CERTIFIED (run), check failed (check)
  2  invalid input or usage: one message naming the field
  3  INCONCLUSIVE
  4  soundness alarm: a simulation contradicted a PASS
  5  internal error: a log file is written and named

The theory behind every certificate is in docs/theory.md of the project."""


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="certify",
        description="Exact certificates for MPC-based consensus (mascert).",
        epilog=EXIT_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--version", action="version", version=f"mascert {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    r = sub.add_parser(
        "run",
        help="certify a scenario, write DIR/certificate.json and DIR/report.html",
        epilog=EXIT_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    r.add_argument("scenario", help="the scenario file (TOML; `certify example NAME` prints one)")
    r.add_argument("--out", metavar="DIR", help="output folder (default ./certify-out/NAME)")
    r.add_argument("--no-sim", action="store_true", help="skip the simulation cross-checks")
    r.add_argument("--no-report", action="store_true", help="do not write report.html")
    r.add_argument(
        "--dask",
        metavar="local|tcp://HOST:PORT",
        help="run Algorithm 2's local problems on Dask: a LocalCluster or an existing scheduler (dmpc only)",
    )
    r.add_argument("--workers", type=_count, default=2, help="workers of a local Dask cluster (default 2)")
    r.set_defaults(func=_cmd_run)
    c = sub.add_parser(
        "check",
        help="re-verify a bundle exactly (no floats, no solver)",
        epilog="exit codes: 0 check passed, 1 check failed, 2 unreadable bundle or usage, 5 internal error",
    )
    c.add_argument("bundle", help="a certificate.json written by `certify run`")
    c.set_defaults(func=_cmd_check)
    rep = sub.add_parser("report", help="render the HTML report of a bundle (or, for a folder, an index of its bundles)")
    rep.add_argument("bundle", help="BUNDLE.json, or a folder holding */certificate.json")
    rep.add_argument("--out", metavar="FILE", help="where to write the HTML (default: report.html beside the bundle)")
    rep.set_defaults(func=_cmd_report)
    fz = sub.add_parser("fuzz", help="property campaigns over generated scenarios (Hypothesis)")
    fz.add_argument("--protocol", choices=["tube", "dmpc"], default="tube")
    fz.add_argument(
        "--property",
        action="append",
        metavar="NAME",
        help="soundness | check | relabel | coordinates | monotone_w | monotone_u (repeatable; default: all)",
    )
    fz.add_argument("--examples", type=_count, metavar="N", help="examples per property (default from --profile)")
    fz.add_argument("--profile", choices=["ci", "deep"], default="ci", help="ci: 10 examples, deep: 200")
    fz.add_argument("--seed", type=int, default=0, help="Hypothesis seed, for a reproducible campaign (default 0)")
    fz.add_argument("--out", default="certify-fuzz", metavar="DIR", help="where counterexamples are written")
    fz.add_argument(
        "--time-budget", type=_seconds, metavar="SECONDS", help="stop generating after this many seconds (default: no limit)"
    )
    fz.add_argument(
        "--shrink-budget",
        type=_seconds,
        default=120.0,
        metavar="SECONDS",
        help="time allowed for shrinking a counterexample (default 120)",
    )
    fz.add_argument(
        "--states", type=int, default=2, choices=[1, 2, 3], help="state dimension n of the generated agents (default 2)"
    )
    fz.set_defaults(func=_cmd_fuzz)
    li = sub.add_parser("limits", help="the certified limit of a parameter, by bisection on the verdict")
    li.add_argument("scenario", help="SCENARIO.toml, or the name of a shipped example")
    li.add_argument(
        "--vary",
        action="append",
        required=True,
        metavar="PARAM",
        help="bounds.w_inf | bounds.u_inf | bounds.relative_inf | mpc.horizon | initial.scale | network.failures "
        "(twice: a region, the first's limit for each value of the second)",
    )
    li.add_argument("--range", nargs=2, metavar=("LO", "HI"), help="the values searched (default: from the scenario)")
    li.add_argument("--rel-tol", type=float, default=0.01, help="relative width of the answer's bracket (default 0.01)")
    li.add_argument("--out", metavar="DIR", help="where the probes' bundles, limits.json and limits.html go")
    li.add_argument("--workers", type=_count, default=1, help="probes at a time (a k-section; default 1)")
    li.add_argument("--dask", metavar="local|tcp://HOST:PORT", help="run the probes on Dask")
    li.set_defaults(func=_cmd_limits)
    sw = sub.add_parser("sweep", help="certify every point of a parameter grid (process pool or Dask)")
    sw.add_argument("grid", help="GRID.toml: [base], [axes], [options]")
    sw.add_argument("--out", metavar="DIR", help="override options.out")
    sw.add_argument("--workers", type=_count, default=2, help="processes (pool) or Dask workers (local; default 2)")
    sw.add_argument("--dask", metavar="local|tcp://HOST:PORT", help="run on a Dask LocalCluster or an existing scheduler")
    sw.set_defaults(func=_cmd_sweep)
    e = sub.add_parser("example", help="list the shipped scenarios, or print one as TOML")
    e.add_argument("name", nargs="?", help="the example to print (omit to list them with a description)")
    e.set_defaults(func=_cmd_example)
    return p


def _write_log(exc: BaseException) -> str:
    """Write the traceback of an unexpected exception to a log file; return its path."""
    import tempfile
    import traceback

    folder = Path(tempfile.gettempdir()) / "certify-logs"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"certify-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}.log"
        path.write_text(
            f"mascert {__version__}\nargv: {sys.argv!r}\n\n" + "".join(traceback.format_exception(exc)), encoding="utf-8"
        )
        return str(path)
    except OSError:
        return "(no log: the temporary folder is not writable)"


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``certify`` console script."""
    args = _parser().parse_args(argv)
    try:
        code: int = args.func(args)
        return code
    except MascertError as exc:
        print(f"certify: error: {printable(exc)}".replace("\n", " "), file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("certify: interrupted", file=sys.stderr)
        return 130
    except (Exception, RecursionError, MemoryError) as exc:  # an internal error is never a verdict
        log = _write_log(exc)
        print(
            f"certify: internal error ({type(exc).__name__}: {str(exc)[:200]}); this is a bug in mascert, "
            f"not a verdict. The traceback is in {log}",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
