"""Strict reading of JSON bundles, and their digests.

A bundle is read as evidence, so its text is held to stricter rules than ``json.loads``
applies: a key given twice in one object is an error (JSON would silently keep the last
one, so two readers could see two different bundles); ``NaN`` and ``Infinity`` are
errors; an integer longer than :data:`~certify.trusted.core.limits.MAX_WITNESS_DIGITS`
digits is refused before it is converted; nesting deeper than
:data:`~certify.trusted.core.limits.MAX_DEPTH` is refused; and the file size is checked
before it is read.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from certify.trusted.core.errors import BundleError
from certify.trusted.core.limits import MAX_BUNDLE_BYTES, MAX_DEPTH, MAX_WITNESS_DIGITS, nesting_depth

__all__ = ["loads_strict", "read_json_file", "canonical_text", "sha256_of", "certificates_sha256"]


def _pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise BundleError(f"the key {k!r} appears twice in one JSON object")
        out[k] = v
    return out


def _constant(name: str) -> Any:
    raise BundleError(f"{name} is not a JSON number (NaN and infinities are refused)")


def _int(text: str) -> int:
    if len(text.lstrip("-")) > MAX_WITNESS_DIGITS:
        raise BundleError(f"an integer of {len(text)} digits is longer than the limit of {MAX_WITNESS_DIGITS}")
    return int(text)


def _float(text: str) -> float:
    v = float(text)
    if v in (float("inf"), float("-inf")):
        raise BundleError(f"the number {text[:40]} overflows a double")
    return v


def loads_strict(text: str, *, where: str = "bundle") -> Any:
    """Parse JSON text under the rules above.

    Raises
    ------
    BundleError
        naming what broke the rules.
    """
    try:
        data = json.loads(text, object_pairs_hook=_pairs, parse_constant=_constant, parse_int=_int, parse_float=_float)
    except BundleError as exc:
        raise BundleError(f"{where}: {exc}") from None
    except RecursionError:
        raise BundleError(f"{where}: JSON nested deeper than the limit of {MAX_DEPTH}") from None
    except (json.JSONDecodeError, ValueError) as exc:
        raise BundleError(f"{where}: not a JSON bundle (invalid JSON: {str(exc)[:200]})") from None
    if nesting_depth(data) > MAX_DEPTH:
        raise BundleError(f"{where}: JSON nested deeper than the limit of {MAX_DEPTH}")
    bad = _surrogate_path(data)
    if bad is not None:
        raise BundleError(
            f"{where}: the string at {bad} holds a lone surrogate escape (like \\ud800), which is not text; "
            "a bundle's strings are UTF-8 text"
        )
    return data


def _is_text(v: str) -> bool:
    try:
        v.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def _surrogate_path(data: Any) -> str | None:
    """Where a string (a key or a value) holds a lone surrogate, or None (iterative:
    the depth is already bounded, the breadth is not)."""
    stack: list[tuple[str, Any]] = [("$", data)]
    while stack:
        path, v = stack.pop()
        if isinstance(v, str):
            if not _is_text(v):
                return path
        elif isinstance(v, dict):
            for k, x in v.items():
                if not _is_text(k):
                    return f"{path} (a key)"
                stack.append((f"{path}.{k[:40]}", x))
        elif isinstance(v, list):
            stack.extend((f"{path}[{i}]", x) for i, x in enumerate(v))
    return None


def read_json_file(path: str | Path, *, limit: int = MAX_BUNDLE_BYTES) -> Any:
    """Read and parse a JSON file strictly; the size is checked before reading."""
    p = Path(path)
    try:
        size = p.stat().st_size
        if not p.is_file():
            raise BundleError(f"{p}: not a regular file")
        if size > limit:
            raise BundleError(f"{p}: {size} bytes is larger than the limit of {limit} bytes")
        raw = p.read_bytes()
    except FileNotFoundError:
        raise BundleError(f"{p}: no such file") from None
    except OSError as exc:
        raise BundleError(f"{p}: cannot be read ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise BundleError(f"{p}: not a JSON bundle (not UTF-8 text)") from None
    return loads_strict(text, where=str(p))


def canonical_text(value: Any) -> str:
    """The canonical JSON text of a value (sorted keys, no spaces), which digests hash."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False)


def sha256_of(value: Any) -> str:
    """sha256 hex digest of :func:`canonical_text`."""
    return hashlib.sha256(canonical_text(value).encode("utf-8")).hexdigest()


def certificates_sha256(certs: list[dict[str, Any]]) -> str:
    """sha256 of the certificates' canonical JSON (detects an edit by a careless editor;
    a careful one reseals it, which is why the checker re-derives everything)."""
    return sha256_of(certs)
