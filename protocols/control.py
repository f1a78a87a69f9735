"""Progress and a clean stop for long simulations.

A simulation of 10⁵ steps takes minutes.  Every simulator takes an optional
:class:`StepControl`: it is asked before each step whether to stop (the command line sets
that flag on the first Ctrl-C), and it reports progress at most every few seconds.  A
stopped simulation keeps the steps it ran, and the cross-check says where it stopped.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

__all__ = ["StepControl"]


@dataclass
class StepControl:
    """``stop()`` says whether to stop before the next step; ``say`` receives a progress
    line every ``every`` seconds of wall time."""

    stop: Callable[[], bool] = lambda: False
    say: Callable[[str], None] = lambda _m: None
    label: str = "simulation"
    every: float = 5.0
    _last: float = field(default_factory=time.monotonic)

    def proceed(self, k: int, steps: int) -> bool:
        """Called before step ``k`` of ``steps``: False when the simulation must stop."""
        if self.stop():
            self.say(f"{self.label}: stopped before step {k} of {steps} (the steps run so far are kept)")
            return False
        now = time.monotonic()
        if k and now - self._last >= self.every:
            self._last = now
            self.say(f"{self.label}: step {k} of {steps}")
        return True
