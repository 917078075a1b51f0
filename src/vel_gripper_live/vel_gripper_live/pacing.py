"""When the live node sends a frame: at most one per slot of a fixed grid of frame periods.

A frame goes out at the first change in a slot that has none yet, so it carries a state
that has not waited. A change that came in a slot already used waits for the next change
(in a stream at the frame rate or faster, one comes within a period); only when none has
come for a whole period does the timer's tick send it (the trailing frame of a burst,
then at most two periods late). The grid is fixed, so inputs faster than the frame rate
give the frame rate whatever their phase. The rule it replaced (a frame when the last one
is a period old, checked at each input and at each tick) let a frame wait up to a second
period: measured 38-42 frames a second of 50, and 25.9 in one CI run.
"""

from __future__ import annotations

import math


class FramePacer:
    """At most one frame per ``period_s`` slot of monotonic time, the newest state wins."""

    def __init__(self, period_s: float) -> None:
        if not (math.isfinite(period_s) and period_s > 0.0):
            raise ValueError(f"frame period {period_s} s must be finite and > 0")
        self.period_s = period_s
        self._last_slot: int | None = None
        self._dirty = False
        self._changed_s = -math.inf

    def _slot(self, now_s: float) -> int:
        return math.floor(now_s / self.period_s)

    def changed(self, now_s: float) -> bool:
        """An input came: True if its frame is to go now (else a later change or tick)."""
        self._dirty, self._changed_s = True, now_s
        return self._free(now_s)

    def tick(self, now_s: float) -> bool:
        """The timer's tick: True if a change has waited a period, none newer, slot free."""
        quiet = now_s - self._changed_s >= self.period_s
        return self._dirty and quiet and self._free(now_s)

    def sent(self, now_s: float) -> None:
        """A frame went out (also one sent for another reason: the turn to stale)."""
        self._dirty = False
        self._last_slot = self._slot(now_s)

    def _free(self, now_s: float) -> bool:
        return self._last_slot is None or self._slot(now_s) > self._last_slot
