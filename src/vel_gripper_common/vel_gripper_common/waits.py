"""Polling waits, for states with no event to wait on (a graph, an executor's task list)."""

from __future__ import annotations

import time
from collections.abc import Callable


def wait_until(predicate: Callable[[], object], timeout_s: float, poll_s: float) -> bool:
    """Poll ``predicate`` until it is truthy, at most ``timeout_s``; whether it became so."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() >= deadline:
            return False
        time.sleep(poll_s)
    return True
