"""The version of mascert (one definition: the package and every bundle it writes read it here)."""

__version__ = "0.1.0"
