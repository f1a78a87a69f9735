"""Count comparisons of a kind tag outside the registries.

A *kind comparison* is an ``==``/``!=``/``in`` test between an expression and one of the
kind names (the schemes ``"tube"``/``"dmpc"``, the variants ``"thesis"``/``"corrected"``,
the terminal sets ``"polytope"``/``"ellipsoid"``).  The registries (the modules listed in
REGISTRIES) are where such names may be compared; everywhere else asks a registry.
``python scripts/kind_comparisons.py`` prints each one found and the count.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("certify", "sets", "protocols", "reports")
KINDS = {"tube", "dmpc", "thesis", "corrected", "polytope", "ellipsoid", "auto"}
REGISTRIES = {
    "certify/trusted/core/forms.py",
    "certify/trusted/kinds.py",
    "certify/kinds.py",
    "certify/trusted/tube/terminals.py",
    "certify/tube/terminals.py",
}


def _names(node: ast.expr) -> set[str]:
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return {node.value}
    if isinstance(node, ast.Tuple | ast.List | ast.Set):
        return {e.value for e in node.elts if isinstance(e, ast.Constant) and isinstance(e.value, str)}
    return set()


def comparisons(root: Path = ROOT) -> list[tuple[str, int, str]]:
    """(file, line, source) of every kind comparison outside the registries."""
    found = []
    for pkg in PACKAGES:
        for path in sorted((root / pkg).rglob("*.py")):
            rel = path.relative_to(root).as_posix()
            if rel in REGISTRIES:
                continue
            text = path.read_text(encoding="utf-8")
            for node in ast.walk(ast.parse(text)):
                if not isinstance(node, ast.Compare):
                    continue
                if not all(isinstance(op, ast.Eq | ast.NotEq | ast.In | ast.NotIn) for op in node.ops):
                    continue
                if any(_names(x) & KINDS for x in [node.left, *node.comparators]):
                    found.append((rel, node.lineno, ast.get_source_segment(text, node) or ""))
    return found


def main() -> int:
    found = comparisons()
    for rel, line, src in found:
        print(f"{rel}:{line}: {src}")
    files = len({f for f, _, _ in found})
    print(f"{len(found)} kind comparisons in {files} files outside {', '.join(sorted(REGISTRIES))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
