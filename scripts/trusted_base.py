"""Print or rewrite the table of the trusted base in docs/trusted.md (file, lines, purpose).

python scripts/trusted_base.py           # print the table; exit 1 if the doc differs
python scripts/trusted_base.py --write   # rewrite the doc's table (purposes kept)
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "trusted.md"
START, END = "<!-- trusted-table:start", "<!-- trusted-table:end -->"


def files() -> list[Path]:
    return sorted((ROOT / "certify" / "trusted").rglob("*.py"))


def table(purposes: dict[str, str]) -> str:
    rows = ["| file | lines | what it is for |", "|---|---:|---|"]
    total = 0
    for p in files():
        rel = p.relative_to(ROOT).as_posix()
        n = len(p.read_text(encoding="utf-8").splitlines())
        total += n
        rows.append(f"| `{rel}` | {n} | {purposes.get(rel, 'TODO: say what this file is for')} |")
    rows.append(f"| **total** | **{total}** | |")
    return "\n".join(rows)


def current() -> tuple[str, str, str, dict[str, str]]:
    text = DOC.read_text(encoding="utf-8")
    head, rest = text.split(START, 1)
    marker, rest = rest.split("\n", 1)
    body, tail = rest.split(END, 1)
    purposes = dict(re.findall(r"^\| `([^`]+)` \| \d+ \| (.*) \|$", body, flags=re.M))
    return head + START + marker + "\n", body.strip(), END + tail, purposes


def main() -> int:
    head, body, tail, purposes = current()
    new = table(purposes)
    if "--write" in sys.argv:
        DOC.write_text(head + new + "\n" + tail, encoding="utf-8")
        return 0
    print(new)
    return 0 if new == body else 1


if __name__ == "__main__":
    sys.exit(main())
