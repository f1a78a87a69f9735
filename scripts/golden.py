"""Fingerprints of the shipped examples' certificates, to show a refactoring changed nothing.

``python scripts/golden.py --write`` records, for every shipped example, the verdict and,
per certificate, its status, required flag, premises, margin and the sha256 of its
witness (canonical JSON), in ``tests/data/golden/<example>.json``.  ``tests/test_golden.py``
recomputes them and compares.  Re-write them only when a change of behaviour is meant,
and say so in the commit.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = ROOT / "tests" / "data" / "golden"


def fingerprint(bundle: dict[str, Any]) -> dict[str, Any]:
    """What a behaviour-preserving change must keep: verdict, statuses, margins, witnesses."""

    def digest(value: Any) -> str:
        text = json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
        return hashlib.sha256(text.encode()).hexdigest()

    return {
        "verdict": bundle["verdict"],
        "scenario_sha256": bundle["scenario_sha256"],
        "certificates": [
            {
                "id": c["id"],
                "status": c["status"],
                "required": c["required"],
                "depends_on": list(c["depends_on"]),
                "margin": c["margin"],
                "witness_sha256": digest(c["witness"]),
            }
            for c in bundle["certificates"]
        ],
    }


def example_bundle(name: str) -> dict[str, Any]:
    """The bundle of a shipped example, computed now (no simulation)."""
    from certify.bundle import make_bundle
    from certify.input.examples import example_text
    from certify.input.scenario import loads_scenario
    from certify.pipeline import run_certificates

    r = run_certificates(loads_scenario(example_text(name)))
    from certify.results import Crosscheck

    return make_bundle(r, crosscheck=Crosscheck.skipped("golden"), command=f"certify run {name}")


def main() -> int:
    from certify.input.examples import example_names

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="write the fingerprints (default: compare)")
    ap.add_argument("names", nargs="*", help="examples (default: all)")
    args = ap.parse_args()
    bad = 0
    for name in args.names or example_names():
        got = fingerprint(example_bundle(name))
        path = GOLDEN / f"{name}.json"
        if args.write:
            GOLDEN.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(got, indent=1) + "\n", encoding="utf-8")
            print(f"wrote {path.relative_to(ROOT)}: {got['verdict']}")
        elif json.loads(path.read_text(encoding="utf-8")) != got:
            bad += 1
            print(f"{name}: differs from {path.relative_to(ROOT)}")
        else:
            print(f"{name}: unchanged ({got['verdict']})")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
