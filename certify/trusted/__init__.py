"""The trusted base: what ``certify check`` runs.

This package imports only the standard library, FLINT and itself; nothing from the
producers (``certify.analysis``, ``certify.tube``, ``certify.dmpc``, ``sets``,
``protocols``) and no solver; numpy only in its two floating-point proofs.  It is built in
rooms, each importing only the rooms below it:

- :mod:`certify.trusted.core`: exact arithmetic, strict JSON, the valid scenario, limits,
  witness reading, the per-agent pool;
- :mod:`certify.trusted.common`: the spectral enclosure (exact inertia, Rump's
  criterion) and the rules for the graph, the agents and the gain;
- :mod:`certify.trusted.tube` and :mod:`certify.trusted.dmpc`: each scheme's exact model
  and rules (neither imports the other);
- at the top, what assembles them: the catalogue, the workload limits, the kinds'
  registry and the checker.
"""
