"""The project stands on its own: every cited section of docs/theory.md exists, and no
tracked file sends a reader to a document outside the repository."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TEXT = re.compile(r"\.(py|md|toml|j2|html|rst|txt)$")


def _tracked() -> list[Path]:
    out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    return [ROOT / f for f in out.split() if TEXT.search(f) and (ROOT / f).is_file()]


def _sections() -> set[str]:
    text = (ROOT / "docs" / "theory.md").read_text(encoding="utf-8")
    return set(re.findall(r"^#{2,4} §([0-9]+(?:\.[0-9]+)*)\b", text, flags=re.M))


def test_theory_sections_are_numbered_without_gaps():
    secs = _sections()
    tops = sorted(int(s) for s in secs if "." not in s)
    assert tops == list(range(1, len(tops) + 1))
    assert {f"9.{k}" for k in range(1, 11)} <= secs  # one section per thesis error


def test_every_cited_section_exists():
    secs = _sections()
    missing = []
    for p in _tracked():
        for m in re.finditer(r"theory\.md §([0-9]+(?:\.[0-9]+)*)", p.read_text(encoding="utf-8", errors="replace")):
            if m.group(1).rstrip(".") not in secs:
                missing.append(f"{p.relative_to(ROOT)}: §{m.group(1)}")
    assert not missing, missing


def test_no_reference_leaves_the_repository():
    bad = [
        str(p.relative_to(ROOT))
        for p in _tracked()
        if re.search(r"\bSPEC\b|shared/|reference/thesis", p.read_text(encoding="utf-8", errors="replace"))
        and p.name != "test_docs.py"
    ]
    assert not bad, bad


def test_the_api_page_runs():
    """docs/api.md's worked example, executed as written."""
    text = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks
    for code in blocks:
        exec(compile(code, "docs/api.md", "exec"), {})
