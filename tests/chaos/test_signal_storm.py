"""The signal storm (issue 12 item 2; D6, D16, D17) at the size that fits ``make test``;
``storm.py`` runs the issue's 100 per node. Prints k of n per node and the exit times.

A failure here is behaviour: a non-zero exit, a traceback, a missed vent, or a node still
running 10 s after the signal. The 2 s exit bound is a speed figure, reported here and
enforced by ``storm.py`` on a quiet machine: beside a second CI run and ``make bench``, one
controller exit in 24 took 2.86 s (run B2)."""

from __future__ import annotations

import os
import time

import pytest
from storm import report, storm, summary

pytestmark = [pytest.mark.chaos, pytest.mark.timeout(900)]

#: Runs per node here (about 5 s each on 2 cores); the issue's 100 per node: storm.py.
STORM_PER_NODE = 8


def test_every_signal_at_any_moment_exits_0_without_a_traceback():
    seed = int(os.environ.get("STORM_SEED", time.time()))
    result = summary(storm(STORM_PER_NODE, seed), seed)
    print(report(result))
    assert result["failures"] == [], (
        f"seed {seed} (rerun with STORM_SEED={seed}): {result['failures']}"
    )
