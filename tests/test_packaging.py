"""What a user installs is the whole tool: the wheel and the sdist built from the tracked
tree hold every module, template, schema and example (a hand-kept package list once left
five sub-packages out of the wheel, and ``certify --help`` failed on import)."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("certify", "sets", "protocols", "reports")
DATA = (".py", ".j2", ".json", ".toml", "py.typed")


def _tracked() -> list[str]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout: the tracked tree is unknown")
    out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    return [line for line in out.splitlines() if line]


def _expected_wheel_files(tracked: list[str]) -> set[str]:
    """Every tracked file a user's install needs, at its installed path: the packages'
    modules and data, and the shipped scenarios as ``certify/_examples``."""
    out = set()
    for path in tracked:
        top = path.split("/", 1)[0]
        if top in PACKAGES and path.endswith(DATA) and (ROOT / path).is_file() and not (ROOT / path).is_symlink():
            out.add(path)
        elif top == "examples" and path.endswith((".py", ".toml")):
            out.add("certify/_examples/" + path.split("/", 1)[1])
    return out


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, list[str]]:
    """The sdist and the wheel built from a copy of the tracked tree (the wheel from the
    sdist, as ``python -m build`` does)."""
    tracked = _tracked()
    src = tmp_path_factory.mktemp("src")
    for path in tracked:
        where = src / path
        where.parent.mkdir(parents=True, exist_ok=True)
        if (ROOT / path).is_symlink():
            where.symlink_to((ROOT / path).readlink())
        else:
            shutil.copy2(ROOT / path, where)
    dist = tmp_path_factory.mktemp("dist")
    pytest.importorskip("build")
    run = subprocess.run(
        [sys.executable, "-m", "build", "--no-isolation", "--outdir", str(dist), str(src)], capture_output=True, text=True
    )
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    (wheel,) = dist.glob("*.whl")
    (sdist,) = dist.glob("*.tar.gz")
    return wheel, sdist, tracked


def test_wheel_holds_every_module_template_schema_and_example(built: tuple[Path, Path, list[str]]) -> None:
    wheel, _sdist, tracked = built
    names = {n for n in zipfile.ZipFile(wheel).namelist() if ".dist-info/" not in n}
    expected = _expected_wheel_files(tracked)
    assert expected - names == set(), "missing from the wheel"
    assert names - expected == set(), "in the wheel but not tracked"
    modules = [n for n in names if n.endswith(".py")]
    assert len(modules) == len([n for n in expected if n.endswith(".py")])
    required = ("certify/trusted/core/errors.py", "certify/schema/bundle.schema.json", "reports/templates/report.html.j2")
    assert set(required) <= names


def test_wheel_entry_point_and_version_metadata(built: tuple[Path, Path, list[str]]) -> None:
    wheel, _sdist, _tracked = built
    z = zipfile.ZipFile(wheel)
    entry = next(n for n in z.namelist() if n.endswith("entry_points.txt"))
    assert "certify = certify.cli:main" in z.read(entry).decode()
    meta = next(n for n in z.namelist() if n.endswith(".dist-info/METADATA"))
    lines = z.read(meta).decode().splitlines()
    version = next(line.split(":", 1)[1].strip() for line in lines if line.startswith("Version:"))
    import certify

    assert certify.__version__ == version  # read from the installed metadata, not kept twice


def test_sdist_holds_the_tracked_tree(built: tuple[Path, Path, list[str]]) -> None:
    _wheel, sdist, tracked = built
    with tarfile.open(sdist) as tar:
        names = {m.name.split("/", 1)[1] for m in tar.getmembers() if m.isfile() and "/" in m.name}
    wanted = {p for p in tracked if not p.startswith(".git") and not (ROOT / p).is_symlink()}
    assert wanted - names == set(), "tracked files missing from the sdist"
