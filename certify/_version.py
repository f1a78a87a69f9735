"""The version of mascert, read from the installed package's metadata (pyproject.toml is its
one definition; ``certify --version`` and every bundle's ``tool_version`` read it here)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("mascert")
except PackageNotFoundError:  # a source tree imported without being installed
    __version__ = "0+unknown"
