"""The shipped example scenarios (``certify example``)."""

from __future__ import annotations

from importlib import resources

from certify.trusted.core.errors import UsageError

__all__ = ["example_names", "example_text"]


def example_names() -> list[str]:
    """Names of the shipped scenarios."""
    root = resources.files("certify._examples")
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def example_text(name: str) -> str:
    """The TOML text of a shipped scenario."""
    if name not in example_names():
        raise UsageError(f"no example named {name!r} (available: {', '.join(example_names())})")
    return resources.files("certify._examples").joinpath(f"{name}.toml").read_text(encoding="utf-8")
