"""Exit codes of the ``certify`` command line, in one place."""

from __future__ import annotations

from certify.certificate import Verdict

__all__ = ["EXIT_CODES", "EXIT_NOT_CERTIFIED", "EXIT_USAGE", "EXIT_ALARM", "EXIT_INTERNAL", "EXIT_INCONCLUSIVE"]

EXIT_NOT_CERTIFIED = 1
EXIT_USAGE = 2
EXIT_INCONCLUSIVE = 3
EXIT_ALARM = 4
EXIT_INTERNAL = 5
EXIT_CODES = {Verdict.CERTIFIED: 0, Verdict.NOT_CERTIFIED: EXIT_NOT_CERTIFIED, Verdict.INCONCLUSIVE: EXIT_INCONCLUSIVE}
"""Exit code of ``certify run`` for each verdict."""
