"""The trusted core: exact arithmetic, strict JSON, the one definition of a valid
scenario, the documented limits, witness reading and the per-agent pool.  It imports
only the standard library, python-flint and itself; every other room of the trusted base
builds on it."""
