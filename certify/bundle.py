"""Certificate bundles (SPEC §7, §11): writing, reading, schema validation."""

from __future__ import annotations

import hashlib
import json
import os
import platform
import sys
import tempfile
from importlib import metadata, resources
from pathlib import Path
from typing import Any

import jsonschema

from certify import __version__
from certify.pipeline import RunResult
from certify.trusted.errors import BundleError

__all__ = [
    "SCHEMA_VERSION",
    "bundle_schema",
    "make_bundle",
    "certificates_sha256",
    "environment",
    "write_json_atomic",
    "atomic_write_text",
    "read_bundle",
    "validate_bundle",
]

SCHEMA_VERSION = "1"
_PACKAGES = (
    "numpy",
    "scipy",
    "cvxpy",
    "clarabel",
    "pycddlib",
    "python-flint",
    "networkx",
    "jinja2",
    "matplotlib",
    "jsonschema",
)


def bundle_schema() -> dict[str, Any]:
    """The JSON Schema of a bundle (``certify/schema/bundle.schema.json``)."""
    text = resources.files("certify").joinpath("schema/bundle.schema.json").read_text(encoding="utf-8")
    schema: dict[str, Any] = json.loads(text)
    return schema


def environment() -> dict[str, Any]:
    """Python, platform and package versions."""
    versions: dict[str, str | None] = {}
    for pkg in _PACKAGES:
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = None
    return {
        "python": sys.version.split()[0],
        "implementation": platform.python_implementation(),
        "platform": platform.platform(),
        "packages": versions,
    }


def certificates_sha256(certs: list[dict[str, Any]]) -> str:
    """sha256 of the certificates' canonical JSON (detects any edit of a certificate)."""
    text = json.dumps(certs, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def make_bundle(result: RunResult, *, crosscheck: dict[str, Any], command: str) -> dict[str, Any]:
    """The bundle of a run, as a JSON-ready dict."""
    certs = [c.to_json() for c in result.certificates]
    bundle = {
        "schema_version": SCHEMA_VERSION,
        "tool_version": __version__,
        "command": command,
        "scenario": result.scenario.canonical,
        "scenario_sha256": result.scenario.sha256,
        "verdict": result.verdict.value,
        "certificates": certs,
        "certificates_sha256": certificates_sha256(certs),
        "analysis": result.analysis,
        "crosscheck": crosscheck,
        "environment": environment(),
    }
    validate_bundle(bundle)
    return bundle


def validate_bundle(bundle: Any) -> None:
    """Raise :class:`BundleError` if the bundle does not match the schema."""
    try:
        jsonschema.validate(bundle, bundle_schema())
    except jsonschema.ValidationError as exc:
        where = "/".join(str(p) for p in exc.absolute_path) or "(top level)"
        raise BundleError(f"bundle does not match the schema at {where}: {exc.message}") from None


def atomic_write_text(path: Path, text: str) -> Path:
    """Write text to a temporary file beside ``path``, then rename it into place, so a
    reader never sees a half-written bundle or report."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a bundle or report is for reading
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_json_atomic(path: Path, data: Any) -> None:
    """Write JSON atomically (see :func:`atomic_write_text`)."""
    atomic_write_text(path, json.dumps(data, indent=1, ensure_ascii=False) + "\n")


def read_bundle(path: str | Path) -> dict[str, Any]:
    """Read a bundle's JSON (no validation: the checker reports schema problems itself)."""
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise BundleError(f"{p}: no such file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise BundleError(f"{p}: not a JSON bundle ({exc})") from None
    if not isinstance(data, dict):
        raise BundleError(f"{p}: a bundle is a JSON object")
    return data
