"""Render certificate bundles as standalone HTML (renders only; computes nothing).

:func:`render_report` / :func:`write_report`: one audit report per bundle (verdict,
scenario, graph, gain, certificates, sets, simulations, published-design audit,
reproducibility), figures inlined as SVG.  :func:`render_index` / :func:`write_index`:
one page listing every bundle under a folder.
"""

from reports.html import SECTIONS, render_index, render_report, write_index, write_report

__all__ = ["SECTIONS", "render_index", "render_report", "write_index", "write_report"]
