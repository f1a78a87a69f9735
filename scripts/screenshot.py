"""Regenerate docs/img/report-oscillators.png: the top of the demo's report, as headless
Chromium draws it (run by ``make docs``; skipped, with a note, where Debian's chromium or
the playwright package is missing).

python scripts/screenshot.py [OUT.png]
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "img" / "report-oscillators.png"
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        exe = None
    if exe is None:
        print("screenshot: skipped (Debian's chromium and the playwright package are needed); the image is unchanged")
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        scen = Path(tmp) / "oscillators.toml"
        scen.write_text(
            subprocess.run(["certify", "example", "oscillators"], capture_output=True, text=True, check=True).stdout
        )
        folder = Path(tmp) / "oscillators"
        subprocess.run(["certify", "run", str(scen), "--out", str(folder)], capture_output=True, check=True)
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=exe, args=["--headless", "--no-sandbox", "--disable-gpu"])
            page = browser.new_page(viewport={"width": 1100, "height": 1400})
            page.goto((folder / "report.html").as_uri())
            page.wait_for_load_state("load")
            page.screenshot(path=str(out), full_page=False)
            browser.close()
    print(f"screenshot: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
