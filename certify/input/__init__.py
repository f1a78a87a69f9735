"""Scenario input: TOML files and Python documents become validated exact scenarios."""
