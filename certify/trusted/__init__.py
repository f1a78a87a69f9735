"""The trusted base: what ``certify check`` runs.

This package imports only the standard library, FLINT and itself; nothing from the
producers (``certify.analysis``, ``certify.tube``, ``certify.dmpc``, ``sets``,
``protocols``) and no solver or float array library.  It holds the exact core
(:mod:`certify.trusted.exact`), the exact statements certificates rest on
(:mod:`certify.trusted.proofs`), the exact models of both schemes, and the checker.
"""
