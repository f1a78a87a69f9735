"""The shipped scenarios (docs/theory.md §10), installed as the package ``certify._examples``."""
