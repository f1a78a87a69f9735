"""The page of ``certify limits``: the bracket, every probe, and the smallest required
margin against the parameter (one figure; for a region, the limit against the second
parameter).  Standalone HTML, every string escaped."""

from __future__ import annotations

import html
from typing import Any

from reports.figures import _svg, plt

__all__ = ["render_limits"]

_COLOURS = {"CERTIFIED": "#2e8b57", "NOT CERTIFIED": "#c0392b", "INCONCLUSIVE": "#d4a017"}


def _e(v: Any) -> str:
    return html.escape(str(v))


def _axis(parameter: str, probes: list[dict[str, Any]]) -> str:
    """The axis of a parameter in the scenario's units: a whole list-valued bound is varied
    by a factor, and the axis says so."""
    if any(str(p.get("shown", "")).startswith("×") for p in probes):
        return f"{parameter}: the factor on the scenario's bound"
    return parameter


def _margin_figure(lim: dict[str, Any]) -> str:
    probes = [p for p in lim["probes"] if p.get("verdict")]
    if not probes:
        return ""
    fig, ax = plt.subplots(figsize=(6.4, 2.6))
    for p in probes:
        x = float(p["value"])
        y = p["margin"] if p["margin"] is not None else 0.0
        ax.scatter([x], [y], color=_COLOURS.get(p["verdict"], "#888888"), s=22, zorder=3)
    for key, style in (("certified", "-"), ("failing", "--")):
        if lim.get(key):
            shown = lim[key].get("shown") or lim[key]["value"]
            ax.axvline(float(lim[key]["value"]), color="#555555", ls=style, lw=1, label=f"{key}: {shown}")
    xs = [float(p["value"]) for p in probes]
    if min(xs) > 0 and max(xs) / min(xs) > 20:
        ax.set_xscale("log")
    ax.set_xlabel(_axis(lim["parameter"], probes))
    ax.set_ylabel("smallest required margin")
    ax.set_title("Probes (green CERTIFIED, red NOT CERTIFIED, amber INCONCLUSIVE)")
    ax.legend(fontsize=7)
    return _svg(fig)


def _region_figure(data: dict[str, Any]) -> str:
    """Every probe of the region at (second parameter, first parameter), coloured by its
    verdict, with the certified limit of each row joined: the certified region is the
    side of that line the green points lie on."""
    rows = [r for r in data["region"] if r.get("probes")]
    if not rows:
        return ""
    fig, ax = plt.subplots(figsize=(6.4, 3.4))
    xs_line, ys_line = [], []
    every = []
    for r in rows:
        x = float(r["value"])
        for p in r["probes"]:
            if p.get("verdict"):
                every.append(float(p["value"]))
                ax.scatter([x], [float(p["value"])], color=_COLOURS.get(p["verdict"], "#888888"), s=16, zorder=3)
        if r.get("certified"):
            xs_line.append(x)
            ys_line.append(float(r["certified"]["value"]))
    if xs_line:
        ax.plot(xs_line, ys_line, "-", color="#2e8b57", lw=1.2, label=f"certified {data['parameter']}")
        ax.legend(fontsize=7)
    if every and min(every) > 0 and max(every) / min(every) > 20:
        ax.set_yscale("log")
    ax.set_xlabel(data["over"])
    ax.set_ylabel(_axis(data["parameter"], [p for r in rows for p in r["probes"]]))
    ax.set_title("Probes (green CERTIFIED, red NOT CERTIFIED, amber INCONCLUSIVE)")
    return _svg(fig)


def _table(lim: dict[str, Any]) -> str:
    rows = []
    for p in lim["probes"]:
        margin = "" if p["margin"] is None else f"{p['margin']:.4g}"
        link = f'<a href="{_e(p["bundle"])}">{_e(p["bundle"])}</a>' if p["bundle"] else ""
        value = _e(p.get("shown") or p["value"])
        rows.append(
            f"<tr><td>{value}</td><td>{_e(p['verdict'])}</td><td>{margin}</td><td>{link}</td><td>{_e(p['why'])}</td></tr>"
        )
    return (
        "<table><tr><th>value</th><th>verdict</th><th>smallest margin</th><th>bundle</th><th>why not CERTIFIED</th></tr>"
        + "".join(rows)
        + "</table>"
    )


def _bracket(lim: dict[str, Any]) -> str:
    cert, fail = lim.get("certified"), lim.get("failing")
    parts = [
        f"<p><b>certified</b>: {_e(cert.get('shown') or cert['value']) if cert else '— (no probe certified)'}"
        + (f' (<a href="{_e(cert["bundle"])}">bundle</a>)' if cert and cert["bundle"] else "")
        + "</p>",
        "<p><b>first value past it</b>: "
        + (_e(fail.get("shown") or fail["value"]) if fail else "— (certified across the range)")
        + (f" — {_e(fail['verdict'])}: {_e(fail['why'])}" if fail else "")
        + "</p>",
    ]
    if lim.get("note"):
        parts.append(f'<p class="note">{_e(lim["note"])}</p>')
    return "".join(parts)


def render_limits(data: dict[str, Any]) -> str:
    """The page of a ``limits.json`` document (one parameter, or a region)."""
    if "region" in data:
        body = [f"<h1>Certified region: {_e(data['parameter'])} against {_e(data['over'])}</h1>"]
        rows = ""
        for r in data["region"]:
            cert = r.get("certified")
            rows += (
                f"<tr><td>{_e(r['value'])}</td><td>{_e(cert['value']) if cert else '—'}"
                + (f' (<a href="{_e(cert["bundle"])}">bundle</a>)' if cert and cert.get("bundle") else "")
                + "</td>"
                f"<td>{_e(r['failing']['value']) if r.get('failing') else '—'}</td><td>{_e(r.get('note', ''))}</td></tr>"
            )
        body.append(_region_figure(data))
        body.append(
            f"<table><tr><th>{_e(data['over'])}</th><th>certified {_e(data['parameter'])}</th><th>first failing</th>"
            f"<th>note</th></tr>{rows}</table>"
        )
    else:
        body = [f"<h1>Certified limit of {_e(data['parameter'])} ({_e(data['better'])} is better)</h1>", _bracket(data)]
        body.append(_margin_figure(data))
        body.append(_table(data))
    style = (
        "body{font-family:system-ui,sans-serif;max-width:60rem;margin:2rem auto;padding:0 1rem}"
        "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:.2rem .5rem;font-size:.85rem}"
        ".note{color:#8a5a00}"
    )
    return (
        '<!doctype html><html lang="en"><head><meta charset="utf-8"><title>certify limits</title>'
        f"<style>{style}</style></head><body>{''.join(body)}</body></html>"
    )
