"""The one percentile definition of the CLI and the benchmarks."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence


def percentiles(samples: Iterable[float], qs: Sequence[float] = (50, 90, 99)) -> dict[str, float]:
    """``{"p50": .., "p90": .., "p99": ..}``: THE percentile definition of every benchmark.

    Linear interpolation between closest ranks: the value at rank ``q / 100 * (n - 1)`` of
    the sorted samples, i.e. numpy's default ``percentile`` method and
    ``statistics.quantiles(method="inclusive")`` (Hyndman & Fan type 7). It is continuous in
    ``q`` and p0/p100 are the min/max; nearest-rank and ``statistics.quantiles``' default
    ("exclusive") give different p99s on the same data, which is why there is only this one.
    ``vel-gripper bench`` and the benchmarks report through it. NaN for no samples.
    """
    xs = sorted(float(s) for s in samples)
    out = {}
    for q in qs:
        if not 0.0 <= q <= 100.0:
            raise ValueError(f"percentile {q} is outside [0, 100]")
        if not xs:
            out[f"p{q:g}"] = math.nan
            continue
        rank = q / 100.0 * (len(xs) - 1)
        lo = math.floor(rank)
        hi = min(lo + 1, len(xs) - 1)
        out[f"p{q:g}"] = xs[lo] + (rank - lo) * (xs[hi] - xs[lo])
    return out
