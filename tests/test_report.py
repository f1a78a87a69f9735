"""The HTML audit report (reports/): renders from the bundle alone, every section for both
schemes and every verdict, escapes scenario strings, reproduces itself from a bundle, an
index page for a folder, and a real headless Chromium load (console, sections, pixels)."""

import copy
import os
import re
import shutil
import tomllib
from pathlib import Path

import pytest

from certify.bundle import make_bundle
from certify.cli import main
from certify.crosscheck import dmpc_crosscheck, tube_crosscheck
from certify.input.examples import example_text
from certify.input.scenario import loads_scenario, scenario_from_dict
from certify.pipeline import run_certificates
from certify.results import Crosscheck
from reports import SECTIONS, render_index, render_report, write_report

HOSTILE = "<script>alert(1)</script><img src=x onerror=alert(2)>"


def _inconclusive_dmpc():
    """dmpc5's agents with small initial states and an admissible β_s: every decided
    certificate passes and recursive feasibility stays open → INCONCLUSIVE."""
    doc = tomllib.loads(example_text("dmpc5"))
    doc["name"] = "dmpc5_small"
    doc["dmpc"]["beta_s"] = "1.6"
    doc["initial"]["x0"] = [[f"{0.05 * ((i + j) % 3 - 1):.2f}" for j in range(5)] for i in range(5)]
    doc["simulation"] = {"steps": 12}
    return scenario_from_dict(doc)


@pytest.fixture(scope="module")
def bundles():
    out = {}
    r = run_certificates(loads_scenario(example_text("oscillators").replace("steps = 60", "steps = 12")))
    out["tube CERTIFIED"] = make_bundle(r, crosscheck=tube_crosscheck(r), command="certify run oscillators.toml")
    r = run_certificates(loads_scenario(example_text("oscillators_as_published")))
    out["tube NOT CERTIFIED"] = make_bundle(r, crosscheck=Crosscheck.skipped("--no-sim given"), command="x")
    r = run_certificates(loads_scenario(example_text("dmpc5_as_published").replace("steps = 60", "steps = 8")))
    out["dmpc NOT CERTIFIED"] = make_bundle(r, crosscheck=dmpc_crosscheck(r), command="certify run dmpc5_as_published.toml")
    r = run_certificates(_inconclusive_dmpc())
    out["dmpc INCONCLUSIVE"] = make_bundle(r, crosscheck=dmpc_crosscheck(r), command="certify run dmpc5_small.toml")
    return out


def test_the_fixture_covers_every_verdict(bundles):
    assert {b["verdict"] for b in bundles.values()} == {"CERTIFIED", "NOT CERTIFIED", "INCONCLUSIVE"}


@pytest.mark.parametrize("key", ["tube CERTIFIED", "tube NOT CERTIFIED", "dmpc NOT CERTIFIED", "dmpc INCONCLUSIVE"])
def test_every_section_and_every_certificate_is_rendered(bundles, key):
    b = bundles[key]
    html = render_report(b)
    for section in SECTIONS:
        assert f'id="{section}"' in html
    for c in b["certificates"]:
        assert f'id="cert-{c["id"]}"' in html
        if c["reason"]:
            assert c["reason"][:40].replace("'", "&#39;").replace('"', "&#34;") in html.replace("&gt;", ">").replace(
                "&lt;", "<"
            )
    assert f'class="banner v-{b["verdict"].split()[0]}"' in html
    assert b["scenario_sha256"] in html and b["command"] in html
    remote = r"""(src|href)\s*=\s*["']?(https?:)?//|url\(\s*["']?(https?:)?//|@import"""
    assert not re.search(remote, html)  # nothing to fetch
    assert "<script" not in html  # no JavaScript needed


def test_figures_are_inline_svg_with_titles_and_axis_labels(bundles):
    html = render_report(bundles["tube CERTIFIED"])
    svgs = re.findall(r"<svg.*?</svg>", html, flags=re.S)
    # graph, spectrum, modes, tightened bounds, terminal set, 3 per disturbance family, timings
    assert len(svgs) >= 5 + 3 * 3
    for title in (
        "Communication graph",
        "Laplacian spectrum",
        "Tightened input bounds",
        "Terminal set X_f",
        "Disagreement (log scale)",
        "Time per certificate",
    ):
        assert title in html
    assert "time step k" in html and "(state units)" in html and "(input units)" in html
    d = render_report(bundles["dmpc NOT CERTIFIED"])
    assert "Deviation from the assumed trajectory" in d and "Messages per step" in d


def test_audit_section_lists_the_errata_with_their_items(bundles):
    html = render_report(bundles["dmpc NOT CERTIFIED"])
    audit = html[html.index('id="audit"') : html.index('id="reproducibility"')]
    for ident, item in (
        ("dmpc.terminal_set.as_published", "10"),
        ("dmpc.mode_decrease", "6"),
        ("dmpc.terminal_admissible", "7"),
    ):
        row = audit[audit.index(f"#cert-{ident}") :].split("</tr>")[0]
        assert re.search(rf"<td>[§0-9., ]*§9\.{item}\b[§0-9., ]*</td>", row), (ident, row[:300])


def test_scenario_strings_are_escaped():
    text = example_text("oscillators").replace(
        'description = "Chapter 2 example: four oscillators on a path, tube-based robust MPC"',
        f'description = "{HOSTILE}"',
    )
    b = make_bundle(run_certificates(loads_scenario(text)), crosscheck=Crosscheck.skipped("test"), command="certify run x")
    html = render_report(b)
    assert "<script>alert" not in html and "<img src=x" not in html
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in html


def test_certify_report_reproduces_the_run_report(tmp_path):
    scen = tmp_path / "osc.toml"
    scen.write_text(example_text("oscillators").replace("steps = 60", "steps = 10"))
    out = tmp_path / "out"
    main(["run", str(scen), "--out", str(out)])
    again = tmp_path / "again.html"
    assert main(["report", str(out / "certificate.json"), "--out", str(again)]) == 0
    assert again.read_text() == (out / "report.html").read_text()


def test_report_is_written_atomically_and_readable(tmp_path, bundles):
    p = write_report(bundles["tube NOT CERTIFIED"], tmp_path / "r" / "report.html")
    assert p.read_text().startswith("<!doctype html>")
    assert [q.name for q in p.parent.iterdir()] == ["report.html"]  # no temporary file left behind
    assert os.stat(p).st_mode & 0o044  # readable by others (mkstemp would have made it 0600)


def test_index_page_lists_every_bundle_with_links(tmp_path):
    for name in ("oscillators_as_published", "dmpc5_as_published"):
        assert main(["run", f"examples/{name}.toml", "--out", str(tmp_path / name), "--no-sim"]) == 1
    assert main(["report", str(tmp_path)]) == 0
    html = (tmp_path / "index.html").read_text()
    assert html.count("NOT CERTIFIED") >= 2
    for name in ("oscillators_as_published", "dmpc5_as_published"):
        assert f'href="{name}/report.html"' in html and (tmp_path / name / "report.html").exists()
    assert render_index(tmp_path) == html


# ----------------------------------------------------------------- a real browser


def _chromium():
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return None
    return exe


@pytest.mark.skipif(_chromium() is None, reason="Debian's chromium and the playwright package are needed (CI installs both)")
def test_report_in_headless_chromium(tmp_path, bundles):
    from PIL import Image
    from playwright.sync_api import sync_playwright

    b = copy.deepcopy(bundles["dmpc NOT CERTIFIED"])
    b["scenario"]["description"] = HOSTILE  # rendering only: the hostile string must stay inert
    page_path = write_report(b, tmp_path / "report.html")
    errors, dialogs = [], []
    with sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=_chromium(),
            args=[
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--no-first-run",
            ],
        )
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("dialog", lambda d: (dialogs.append(d.message), d.dismiss()))
        requests = []
        page.on("request", lambda r: requests.append(r.url))
        page.goto(Path(page_path).as_uri())
        page.wait_for_load_state("load")
        for section in SECTIONS:
            assert page.locator(f"section#{section}").count() == 1, section
        assert page.locator("img").count() == 0  # the onerror image was escaped, not created
        assert page.locator("svg").count() >= 5
        shot = tmp_path / "report.png"
        page.screenshot(path=str(shot), full_page=True)
        browser.close()
    assert errors == [] and dialogs == []
    assert all(u.startswith("file://") for u in requests)  # nothing loaded from the network
    im = Image.open(shot).convert("L")
    hist = im.histogram()
    non_white = sum(hist[:240]) / (im.width * im.height)
    assert im.height > 3000 and non_white > 0.01  # a long page with real content, not blank


@pytest.mark.parametrize("graph", ['family = "cycle"\nagents = 5', "edges = [[1, 2], [2, 3], [3, 5], [5, 4], [4, 1]]"])
def test_a_distributed_scenario_given_by_family_or_edges_gets_its_report(tmp_path, graph):
    """The report reads the graph from the canonical edges (it crashed on a missing
    'laplacian' before), and its Ω figure is drawn from them."""
    lap = example_text("dmpc5")
    start = lap.index("laplacian = ")
    end = lap.index("[bounds]")
    scen = tmp_path / "d.toml"
    scen.write_text(lap[:start] + graph + "\n\n" + lap[end:])
    out = tmp_path / "out"
    assert main(["run", str(scen), "--out", str(out), "--no-sim"]) == 1  # NOT CERTIFIED, as dmpc5
    html = (out / "report.html").read_text()
    assert "Terminal region Ω projected on agent 1" in html
    assert main(["check", str(out / "certificate.json")]) == 0
