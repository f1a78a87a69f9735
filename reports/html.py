"""A standalone HTML audit report from a bundle, and an index page for a folder of them.

jinja2 with autoescape on (every scenario string is escaped), CSS inline, figures inlined
as SVG, no JavaScript and no network access.  The report renders only: it reads the
bundle and draws figures from its numbers, nothing else.
"""

from __future__ import annotations

import json
import re
from fractions import Fraction
from pathlib import Path
from typing import Any

from jinja2 import Environment, PackageLoader, select_autoescape

import reports.figures as figures
from certify.extensions import FEATURES
from certify.trusted.catalogue import catalogue
from certify.trusted.checker import passes_check
from certify.trusted.core import ids
from certify.trusted.core.errors import MascertError
from certify.trusted.core.exact import format_rational

__all__ = ["render_report", "write_report", "render_index", "write_index", "SECTIONS"]

SECTIONS = ("verdict", "scenario", "graph", "gain", "certificates", "sets", "crosscheck", "audit", "reproducibility")
"""The section ids of every report, in reading order."""

_ENV = Environment(
    loader=PackageLoader("reports", "templates"),
    autoescape=select_autoescape(default=True, default_for_string=True),
    trim_blocks=False,
)

_REFUTATION_KEYS = ("x", "z", "y", "alpha", "agent", "row", "neighbour", "x_hat_j", "component", "refutation", "point")


def _pairs_words(pairs: Any) -> str:
    """The pairs a relative state bound constrains, from the scenario (the same for every
    member of a network family and every switching step)."""
    if isinstance(pairs, list):
        shown = ", ".join(f"({a}, {b})" for a, b in pairs[:8])
        return f"the listed pairs {shown}" + (f", … ({len(pairs)} pairs)" if len(pairs) > 8 else "")
    return "every pair" if pairs == "all" else "the edges of the scenario's graph (whichever links are up)"


def _round(m: list[list[str]] | None) -> list[list[str]] | None:
    if not m:
        return None
    return [[f"{float(Fraction(v)):.4g}" for v in r] for r in m]


def _describe(v: Any) -> str:
    if isinstance(v, list):
        if v and isinstance(v[0], list):
            return f"{len(v)} × {len(v[0]) if v[0] else 0}"
        return f"{len(v)} entries"
    if isinstance(v, dict):
        return f"{len(v)} fields"
    text = str(v)
    if len(text) > 40:
        return (
            f"a rational with {len(text)} characters (≈ {float(Fraction(text)):.6g})"
            if "/" in text or text.lstrip("-").isdigit()
            else text[:40] + "…"
        )
    return text


def _checked_float(v: Any) -> float | None:
    """A witness number (exact text) as a float for reading, or None."""
    try:
        return float(Fraction(str(v))) if v is not None else None
    except (ValueError, ZeroDivisionError, OverflowError):
        return None


def _disagreement_label(s: dict[str, Any]) -> str:
    """What the scheme's simulations plot as the disagreement (its registry entry)."""
    from certify.kinds import scheme_of
    from certify.trusted.core.scenario import scenario_from_dict

    try:
        return scheme_of(scenario_from_dict(s)).disagreement
    except MascertError:
        return "disagreement (state units)"


def _claims(s: dict[str, Any]) -> dict[str, str]:
    """What each certificate claims, from the catalogue of the bundle's scenario (never the
    bundle's own statement text); empty when the stored scenario does not validate."""
    from certify.trusted.core.scenario import scenario_from_dict

    try:
        return {e.id: e.statement for e in catalogue(scenario_from_dict(s))}
    except MascertError:
        return {}


def _summary(c: dict[str, Any]) -> dict[str, Any]:
    w = c.get("witness") or {}
    entries = [(k, _describe(v)) for k, v in w.items()]
    counter = ""
    if c["status"] == "FAIL" and w:
        data = {k: w[k] for k in _REFUTATION_KEYS if k in w} or w
        counter = json.dumps(data, indent=1, ensure_ascii=False)
        if len(counter) > 4000:
            counter = counter[:4000] + "\n… (truncated; the bundle holds it all)"
    return {"entries": entries, "counterexample": counter}


def _row_label(row: list[str]) -> str:
    vals = [Fraction(v) for v in row]
    nz = [(i, v) for i, v in enumerate(vals) if v]
    if len(nz) == 1:
        i, v = nz[0]
        return f"{'+' if v > 0 else '−'}u{i + 1}"
    return "row"


def _audit(certs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    out = []
    for c in certs:
        reason = c.get("reason", "")
        nums = sorted({int(x) for x in re.findall(r"§9\.([0-9]+)", reason)})
        if c["id"].endswith(".as_published") or nums:
            out.append(
                {
                    "id": c["id"],
                    "status": c["status"],
                    "errors": [f"§9.{v}" for v in nums] or ["—"],
                    "reason": c.get("reason", ""),
                }
            )
    return out


def _member_name(net: dict[str, Any], name: Any) -> str:
    """A member as the bundle names it: its failed links, or its position in topologies."""
    if isinstance(name, int):
        return "the scenario's graph" if name == 0 else f"topologies[{name - 1}]"
    return "without " + (", ".join(f"{a}–{b}" for a, b in name) or "none")


def _network_notes(s: dict[str, Any], by: dict[str, dict[str, Any]], cc: dict[str, Any]) -> list[str]:
    """What the report says about a [network] family (docs/theory.md §13)."""
    net = s.get("network")
    if not net:
        return []
    conn, fam = by.get(ids.NETWORK_CONNECTED), by.get(ids.NETWORK_SPECTRUM)
    # the family's claim: member by member, or a switching theorem in its place
    line = next((i for i in (ids.NETWORK_SCHEME, ids.TUBE_SWITCHING, ids.DMPC_SWITCHING) if i in by), ids.NETWORK_SCHEME)
    scheme = by.get(line)
    info = (fam or {}).get("info", {})
    what = (
        f"at most {net['failures']} link(s) down"
        if "failures" in net
        else f"the scenario's graph or one of the {len(net.get('topologies', []))} listed topologies"
    )
    out = [
        f'Network: {what}, switching "{net["switching"]}"; '
        f"{info.get('members', (conn or {}).get('info', {}).get('members', '—'))} member graphs."
    ]
    if conn and conn["status"] == "FAIL":
        w = conn["witness"]
        if w.get("cut") is not None:
            out.append(
                f"Losing the link(s) {', '.join(f'{a}–{b}' for a, b in w['cut'])} disconnects the agents "
                "(network.connected FAIL)."
            )
        else:
            out.append(f"{_member_name(net, w.get('member'))} is disconnected (network.connected FAIL).")
    # what certify check re-derives is the witness (λ_lo, λ_hi); the members' float λ2 are
    # commentary: shown as such, and only when they agree with the proved enclosure
    proved = (fam or {}).get("witness", {}) if (fam or {}).get("status") == "PASS" else {}
    if proved.get("lambda_lo") is not None and proved.get("lambda_hi") is not None:
        lo, hi = float(Fraction(proved["lambda_lo"])), float(Fraction(proved["lambda_hi"]))
        out.append(f"Proved for every member (network.spectrum, re-checked): λ_lo = {lo:.4g} < λ2 and λM ≤ λ_hi = {hi:.4g}.")
        weak = info.get("weakest_lambda2")
        if info.get("weakest_member") is not None and isinstance(weak, int | float) and lo <= weak <= hi * (1 + 1e-9):
            out.append(f"Weakest member found: {info['weakest_member']}, λ2 ≈ {weak:.4g} (a float estimate: information).")
        if isinstance(info.get("fiedler_looseness"), int | float):
            out.append(
                f"Fiedler's bound λ_lo is {info['fiedler_looseness']:.3g} times the least member λ2 found "
                "(a float estimate: information)."
            )
    if scheme:
        why = f" {scheme.get('reason', '')}" if scheme["status"] != "PASS" else ""
        out.append(f"The scheme on the family ({line}): {scheme['status']}.{why}".rstrip())
        ms = (scheme.get("witness") or {}).get("members") or []
        if ms:
            shown = "; ".join(f"{_member_name(net, m.get('member'))}: {m.get('verdict')}" for m in ms[:40])
            out.append(f"Per member: {shown}{'; …' if len(ms) > 40 else ''}.")
    for name, sched in ((cc or {}).get("network") or {}).items():
        if isinstance(sched, dict) and sched.get("max_ratio") is not None:
            out.append(
                f"Linear protocol, {name} schedule: {sched['steps']} steps, {sched['members_met']} members met, "
                f"largest one-step V ratio {sched['max_ratio']:.4g} ({sched['worst_member']})."
            )
    return out


def _figures(b: dict[str, Any], by: dict[str, dict[str, Any]]) -> tuple[dict[str, Any], list[str]]:
    s = b["scenario"]
    g = b["analysis"]["graph"]
    M, n = len(s["initial"]["x0"]), len(s["initial"]["x0"][0])
    fig: dict[str, Any] = {"network": figures.network(s["graph"], g)}
    if not fig["network"]:  # too big to draw: the degrees instead
        fig["network"] = figures.degree_histogram(g.get("degree_histogram") or {}, M)
    spec = by.get(ids.GRAPH_SPECTRUM)
    sw = spec["witness"] if spec and spec["status"] == "PASS" else {}
    lam2, lam_max = g.get("algebraic_connectivity", 0.0), g.get("lambda_max", 0.0)
    if g.get("eigenvalues"):
        fig["spectrum"] = figures.spectrum(g["eigenvalues"], sw.get("lambda_lo"), sw.get("lambda_hi"), lam2, lam_max)
    elif g.get("spectrum_histogram"):
        fig["spectrum"] = figures.spectrum_histogram(
            g["spectrum_histogram"], sw.get("lambda_lo"), sw.get("lambda_hi"), lam2, lam_max
        )
    else:
        fig["spectrum"] = ""
    fam = by.get(ids.NETWORK_SPECTRUM)
    if fam and fam.get("info", {}).get("lambda2"):
        fw = fam["witness"] if fam["status"] == "PASS" else {}
        fig["family"] = figures.member_lambda2(fam["info"]["lambda2"], fw.get("lambda_lo"))
    gain = by.get(ids.GAIN_RICCATI)
    radii = (gain or {}).get("info", {}).get("mode_spectral_radii") or []
    fig["modes"] = figures.mode_radii(radii, (g.get("eigenvalues") or [None])[1:])
    notes: list[str] = _network_notes(s, by, b.get("crosscheck") or {})
    model = _model(b)
    if model["continuous"] is not None:
        notes.append(
            f"Continuous-time agents (Ac, Bc, dt = {model['continuous']['dt']}): "
            + (
                "A_c is nilpotent, so the zero-order hold is a finite rational series and the certificates are exact "
                "statements about the exact sampled model (docs/theory.md §2.7)."
                if model["distance"] == 0
                else "the certificates are exact statements about the zero-order-hold model rounded to 10⁻³² — every "
                f"entry of A and B within {model['distance']:.3g} of the exact one (docs/theory.md §2.7)."
            )
        )
    u_rows = s["bounds"].get("u_H")
    u_h = s["bounds"].get("u_h")
    if u_rows is None:  # a box: rows +e_j, then −e_j
        box = [Fraction(v) for v in s["bounds"]["u_inf"]]
        m = len(box)
        u_rows = [[str(int(i == j)) for j in range(m)] for i in range(m)] + [
            [str(-int(i == j)) for j in range(m)] for i in range(m)
        ]
        u_h = [str(v) for v in box + box]
    labels = [_row_label(r) for r in u_rows]
    tight = by.get(ids.TUBE_TIGHTENED_INPUTS)
    if tight and tight["witness"].get("bounds"):
        bounds = [[float(Fraction(v)) for v in row] for row in tight["witness"]["bounds"]]
        per = len(labels)
        lab = [f"agent {r // per + 1}: {labels[r % per]}" for r in range(len(bounds[0]))]
        fig["tightened"] = figures.tightened_bounds(
            bounds, [float(Fraction(v)) for v in u_h], lab, "Tightened input bounds U_t (tube.tightened_inputs)"
        )
    dt = by.get(ids.DMPC_TIGHTENED_INPUTS)
    if dt and dt.get("info", {}).get("bounds_by_case"):
        cases = dt["info"]["bounds_by_case"]
        cols, lab = [], []
        for case in cases:
            for r, name in enumerate(labels):
                cols.append([row[r] for row in case["bounds"]])
                lab.append(f"degree {case['degree']}: {name}")
        rows = [list(x) for x in zip(*cols, strict=True)]
        fig["tightened"] = figures.tightened_bounds(
            rows, [float(Fraction(v)) for v in u_h], lab, "Tightened local input bounds (dmpc.tightened_inputs)"
        )
    ts = by.get(ids.TUBE_TIGHTENED_STATES)
    rel_rows = s["bounds"].get("relative_H")
    rel_h = s["bounds"].get("relative_h")
    if s["bounds"].get("relative_inf") is not None:
        rb = [Fraction(v) for v in s["bounds"]["relative_inf"]]
        k = len(rb)
        rel_rows = [[str(int(i == j)) for j in range(k)] for i in range(k)] + [
            [str(-int(i == j)) for j in range(k)] for i in range(k)
        ]
        rel_h = [str(v) for v in rb + rb]
    if ts and ts["witness"].get("least_bounds") and rel_rows is not None and rel_h is not None:
        least = [[float(Fraction(v)) for v in row] for row in ts["witness"]["least_bounds"]]
        lab = [f"x_i − x_j: {_row_label(r)}" for r in rel_rows]
        fig["tightened_states"] = figures.tightened_bounds(
            least,
            [float(Fraction(v)) for v in rel_h],
            lab,
            "Tightened relative state bounds X_t, least over the pairs (tube.tightened_states)",
            ylabel="remaining relative state bound",
        )
        pair = ts["witness"].get("pair") or ["—", "—"]
        notes.append(
            f"Relative state bound (tube.tightened_states, {ts['status']}): over "
            + _pairs_words(s["bounds"].get("relative_pairs", "edges"))
            + f", the binding pair is agents {pair[0]} and {pair[1]}, "
            f"row {ts['witness'].get('row', '—')}."
        )
    sb = by.get(ids.DMPC_STATE_BOUNDS)
    if sb and (s.get("dmpc") or {}).get("rho"):
        rho = ", ".join(f"{float(Fraction(v)):.4g}" for v in s["dmpc"]["rho"])
        notes.append(
            f"Relative state bound (dmpc.state_bounds, {sb['status']}): every agent keeps |x_i − r_i| ≤ ρ = ({rho}) "
            "around its reference in its local problems (the scenario's rho, or the largest that Theorem Rₛ admits)."
        )
    term = by.get(ids.TUBE_TERMINAL_CONSTRAINTS)
    tw = (term or {}).get("witness") or {}
    if tw.get("kind"):
        inv = (by.get(ids.TUBE_TERMINAL_INVARIANCE) or {}).get("witness") or {}
        fig["terminal"] = figures.terminal_projection(
            {**inv, **tw}, M, n, f"Terminal set X_f ({tw['kind']}) projected on agent 1"
        )
        info = term.get("info", {}) if term else {}
        from certify.tube.terminals import KINDS

        kind = KINDS.get(str(tw["kind"]))
        if kind is not None:
            notes.append(kind.report_note(tw, info, M, n))
    db = by.get(ids.TUBE_DISAGREEMENT_BOUND)
    if db:
        beta = _checked_float((db.get("witness") or {}).get("beta"))  # the witness is re-derived; info is not
        notes.append(
            f"Disagreement bound (tube.disagreement_bound, {db['status']}): limsup max_(a,b) ‖x_a − x_b‖∞ ≤ "
            + (f"{beta:.4g}" if isinstance(beta, float) else "—")
            + "."
        )
    ta = by.get(ids.DMPC_TERMINAL_ADMISSIBLE)
    # the largest admissible β_s from the witness's β_max² (re-derived by certify check), never from info
    bmax_sq = _checked_float((ta or {}).get("witness", {}).get("beta_max_sq")) if ta else None
    bm = None if bmax_sq is None or bmax_sq < 0 else bmax_sq**0.5
    if ta and s.get("dmpc"):
        fig["terminal"] = figures.omega_projection(s["graph"], s["dmpc"]["S2"], s["dmpc"]["beta_s"], bm)
    if ta:
        notes.append(
            f"Terminal set Ω = {{x : xᵀ(L⊗S2)x ≤ β_s²}} (dmpc.terminal_admissible, {ta['status']}): β_s = "
            f"{(s.get('dmpc') or {}).get('beta_s', '—')}, the largest admissible β_s is "
            + (f"{bm:.6g}" if bm is not None else "—")
            + "."
        )
    cc = b.get("crosscheck") or {}
    sims = []
    if cc.get("ran"):
        u_box: list[float] | None = [float(Fraction(v)) for v in s["bounds"]["u_inf"]] if s["bounds"].get("u_inf") else None
        for key, what in (row for f in FEATURES.values() for row in f.report_rows):
            got = [v for fam in cc.get("families", {}).values() if isinstance(v := fam.get(key), int | float)]
            if got:
                low = min(float(v) for v in got)
                notes.append(
                    f"Simulated {what} states: the smallest slack of the {what} state bound over every run is {low:.4g}"
                    + (" (inside the bound)." if low >= 0 else " — OUTSIDE the bound.")
                )
        for name, fam in cc.get("families", {}).items():
            label = _disagreement_label(s)
            sims.append((name, figures.simulation(fam, M, u_box, fam.get("disagreement_bound"), name, label)))
    fig["sims"] = sims
    fig["timings"] = figures.timings(b["certificates"])
    return fig, notes


def _model(bundle: dict[str, Any]) -> dict[str, Any]:
    """The discrete model the certificates are about: the scenario's A and B, or for
    continuous-time agents the rounded zero-order hold, recomputed here from Ac, Bc and dt
    exactly as certify check does (the bundle's analysis is commentary, never shown as it)."""
    agents = bundle["scenario"]["agents"]
    if "A" in agents:
        return {"A": agents["A"], "B": agents["B"], "continuous": None}
    from certify.trusted.core.scenario import scenario_from_dict

    s = scenario_from_dict(bundle["scenario"])
    return {
        "A": [[format_rational(v) for v in r] for r in s.A],
        "B": [[format_rational(v) for v in r] for r in s.B],
        "continuous": agents,
        "distance": None if s.discretisation_distance is None else float(s.discretisation_distance),
    }


def render_report(bundle: dict[str, Any], *, check_failures: list[tuple[str, str]] | None = None) -> str:
    """The report HTML of a bundle (every string escaped).

    ``check_failures`` lists the findings of a failed ``certify check`` (subject, detail);
    the report then says, before anything else, that the bundle is not evidence."""
    certs = bundle["certificates"]
    by = {c["id"]: c for c in certs}
    s = bundle["scenario"]
    required = [c for c in certs if c.get("required", True)]
    deciding = [c for c in required if c["status"] != "PASS"]
    gain = by.get(ids.GAIN_RICCATI)
    fig, notes = _figures(bundle, by)
    cc = bundle.get("crosscheck") or {}
    model = _model(bundle)
    return _ENV.get_template("report.html.j2").render(
        b=bundle,
        s=s,
        model=model,
        M=len(s["initial"]["x0"]),
        n=len(model["A"]),
        m=len(model["B"][0]),
        required=required,
        deciding=deciding,
        alarms=cc.get("contradictions") or [],
        spec=by.get(ids.GRAPH_SPECTRUM),
        gain=gain,
        cost=by.get(ids.GAIN_COST_BOUND),
        rounded={
            "K": _round((gain or {}).get("witness", {}).get("K")),
            "P": _round((gain or {}).get("witness", {}).get("P")),
        },
        summaries={c["id"]: _summary(c) for c in certs},
        claims=_claims(s),
        fig=fig,
        set_notes=notes,
        cc=cc,
        audit=_audit(certs),
        total_time=sum(float(c.get("elapsed", 0.0)) for c in certs),
        scenario_json=json.dumps(s, indent=1, ensure_ascii=False),
        linear_json=json.dumps(cc.get("linear_protocol", {}), indent=1, ensure_ascii=False)[:20000],
        check_failures=check_failures or [],
    )


def write_report(bundle: dict[str, Any], path: Path, *, check_failures: list[tuple[str, str]] | None = None) -> Path:
    """Render and write atomically (temporary file, then rename)."""
    from certify.bundle import atomic_write_text

    return atomic_write_text(path, render_report(bundle, check_failures=check_failures))


def _index_rows(folder: Path) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    for p in sorted(folder.rglob("certificate.json")):
        try:
            b = json.loads(p.read_text(encoding="utf-8"))
            certs = b["certificates"]
        except (OSError, ValueError, KeyError, TypeError):
            rows.append(
                {
                    "name": str(p.parent.relative_to(folder)),
                    "verdict": "unreadable bundle",
                    "margin": None,
                    "time": None,
                    "report": None,
                    "bundle": str(p.relative_to(folder)),
                }
            )
            continue
        required = [c for c in certs if c.get("required", True)]
        # a verdict that is not CERTIFIED is decided by its first FAIL (else its first undecided
        # certificate): that is the row's entry, never some PASS certificate's margin
        blocking = next((c for c in required if c.get("status") == "FAIL"), None) or next(
            (c for c in required if c.get("status") != "PASS"), None
        )
        margins = [(c["margin"], c["id"]) for c in required if c.get("margin") is not None]
        low = min(margins) if margins and blocking is None else None
        if blocking is not None:
            low = (blocking.get("margin"), f"{blocking['id']} {blocking.get('status')}")
        rep = p.parent / "report.html"
        claimed = str(b.get("verdict", "?"))
        checks = passes_check(b)
        if not checks:
            low = None
        rows.append(
            {
                "name": b.get("scenario", {}).get("name", p.parent.name),
                # a verdict is shown only from a bundle that certify check passes
                "verdict": claimed if checks else f"does not pass certify check (claims {claimed[:40]})",
                "margin": low[0] if low else None,
                "margin_id": low[1] if low else "",
                "time": sum(float(c.get("elapsed", 0.0)) for c in certs),
                "report": str(rep.relative_to(folder)) if rep.exists() else None,
                "bundle": str(p.relative_to(folder)),
                "sha": b.get("scenario_sha256", "")[:12],
            }
        )
    return rows


def _end_checks(folder: Path, end: Any) -> bool:
    """Whether a limit's end (a probe of limits.json) has a bundle that checks with the
    verdict the probe claims."""
    try:
        b = json.loads((folder / str(end["bundle"])).read_text(encoding="utf-8"))
    except (OSError, ValueError, KeyError, TypeError):
        return False
    return b.get("verdict") == end.get("verdict") and passes_check(b)


def _limits_rows(folder: Path) -> list[dict[str, Any]]:
    """One row per ``limits.json`` under ``folder`` (written by ``certify limits``): the
    parameter, the bracket as the search found it, and its page.  The probes' bundles are
    rows of the bundle table like any other."""
    rows: list[dict[str, Any]] = []
    for p in sorted(folder.rglob("limits.json")):
        page = p.with_name("limits.html")
        row: dict[str, Any] = {
            "where": str(p.parent.relative_to(folder)) or ".",
            "page": str(page.relative_to(folder)) if page.exists() else None,
            "json": str(p.relative_to(folder)),
        }
        try:
            data = json.loads(p.read_text(encoding="utf-8"))
            if "region" in data:
                row["parameter"] = f"{data['parameter']} against {data['over']}"
                done = sum(1 for r in data["region"] if r.get("certified"))
                row["certified"] = f"a limit at {done} of {len(data['region'])} values"
                row["failing"] = ""
            else:
                row["parameter"] = f"{data['parameter']} ({data['better']} is better)"
                good, fail = data.get("certified"), data.get("failing")
                here = p.parent
                row["certified"] = (
                    "— (none)"
                    if not good
                    else good["value"]
                    if _end_checks(here, good)
                    else f"— ({good['value']} claimed; its bundle does not pass certify check)"
                )
                row["failing"] = (
                    "— (certified across the range)"
                    if not fail
                    else f"{fail['value']}: {fail['verdict']}"
                    if fail.get("verdict") == "INVALID" or _end_checks(here, fail)
                    else f"{fail['value']}: its bundle does not pass certify check"
                )
        except (OSError, ValueError, KeyError, TypeError):
            row.update(parameter="unreadable limits.json", certified="", failing="")
        rows.append(row)
    return rows


def render_index(folder: Path, title: str = "mascert results") -> str:
    """An index page: one row per bundle under ``folder`` (verdict, smallest margin, time,
    links), and one per certified limit (``limits.json``) found there."""
    return _ENV.get_template("index.html.j2").render(
        rows=_index_rows(folder), limits=_limits_rows(folder), title=title, folder=str(folder)
    )


def write_index(folder: Path, path: Path | None = None) -> Path:
    """Write ``folder/index.html`` (or ``path``) atomically."""
    from certify.bundle import atomic_write_text

    return atomic_write_text(path or folder / "index.html", render_index(folder))
