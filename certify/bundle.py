"""Certificate bundles: writing, reading, schema validation.

A bundle is the JSON record of a run: the canonical exact scenario and its sha256, the
verdict, the certificates with their witnesses and the certificates' digest, the
simulation cross-checks and the environment.  ``certify/schema/bundle.schema.json``
documents it; ``certify check`` (:mod:`certify.trusted.checker`) reads it strictly and
re-derives everything in it.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import tempfile
from importlib import metadata, resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

from certify._version import __version__
from certify.trusted.checker import SCHEMA_VERSION
from certify.trusted.core.errors import BundleError
from certify.trusted.core.jsonio import certificates_sha256, read_json_file

if TYPE_CHECKING:
    from certify.results import Crosscheck, RunResult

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
    text = resources.files("certify.schema").joinpath("bundle.schema.json").read_text(encoding="utf-8")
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


def make_bundle(result: RunResult, *, crosscheck: Crosscheck, command: str) -> dict[str, Any]:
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
        "crosscheck": crosscheck.as_json(),
        "environment": environment(),
    }
    return bundle


def validate_bundle(bundle: Any) -> None:
    """Raise :class:`BundleError` if the bundle does not match the JSON Schema."""
    import jsonschema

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
    """Write JSON atomically (see :func:`atomic_write_text`); NaN and infinities are refused."""
    atomic_write_text(path, json.dumps(data, indent=1, ensure_ascii=False, allow_nan=False) + "\n")


def read_bundle(path: str | Path) -> dict[str, Any]:
    """Read a bundle's JSON strictly (duplicate keys, NaN, oversized numbers and deep
    nesting are refused); its content is checked by :func:`certify.trusted.checker.check_bundle`."""
    data = read_json_file(path)
    if not isinstance(data, dict):
        raise BundleError(f"{path}: a bundle is a JSON object")
    return data
