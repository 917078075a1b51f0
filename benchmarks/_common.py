"""What every benchmark shares, so that their figures mean the same thing.

One percentile definition, one description of the machine, one way to isolate ROS traffic,
one ``--quick``/``--out`` command line and one writer for ``<name>.json`` + ``<name>.png``.
A script in ``benchmarks/`` (run as ``python benchmarks/x.py``, so this directory is on
``sys.path``) uses it like this::

    from _common import parse_args, ros_isolation, write_results

    ros_isolation()                      # before anything imports rclpy (ROS scripts only)
    args = parse_args(__doc__)           # or parse_args(parser) with the script's own flags
    sizes = QUICK if args.quick else FULL
    ...
    write_results("x", report, fig, args.out, quick=args.quick)

``--quick`` runs the same code paths with tiny sizes, so that ``make test`` (through
``make bench-quick``) notices a refactor that breaks a benchmark. Its output goes to
``out/bench-quick/`` and can never overwrite ``benchmarks/results/``.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import math
import os
import platform
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # benchmarks run headless; works before or after pyplot's import

from vel_gripper_common.domains import isolate_ros_domain
from vel_gripper_common.stats import percentiles

ROOT = Path(__file__).resolve().parent.parent
#: Where the full runs write: the figures the READMEs cite.
RESULTS = ROOT / "benchmarks" / "results"
#: Where ``--quick`` writes: throwaway output (``out/`` is git-ignored).
QUICK_OUT = ROOT / "out" / "bench-quick"
#: Modules whose version can change a benchmark's figures.
VERSIONED = ("numpy", "scipy", "matplotlib", "pymunk", "mujoco", "rclpy")


def latency_ms(samples_s: Sequence[float]) -> dict[str, float]:
    """Round trips (s) as ``p50_ms``, ``p90_ms``, ``p99_ms``, ``mean_ms``, ``max_ms``, ``n``."""
    ms = [1e3 * s for s in samples_s]
    out = {f"{k}_ms": v for k, v in percentiles(ms).items()}
    out["mean_ms"] = math.fsum(ms) / len(ms) if ms else math.nan
    out["max_ms"] = max(ms) if ms else math.nan
    out["n"] = len(ms)
    return out


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _version(module: str) -> str | None:
    """The installed version(s) of ``module``, without importing it (rclpy is heavy).

    Several distributions can provide one module (the PyPI ROS wheels ship ``rclpy`` twice);
    then every distinct one is listed.
    """
    dists = importlib.metadata.packages_distributions().get(module, [])
    versions = sorted({f"{importlib.metadata.version(d)} ({d})" for d in dists})
    if not versions:
        return None
    plain = {v.split()[0] for v in versions}
    return plain.pop() if len(plain) == 1 else "; ".join(versions)


def machine_info() -> dict[str, Any]:
    """What a reader needs to compare figures between runs: CPU, OS, Python, library versions."""
    versions = {m: v for m in VERSIONED if (v := _version(m)) is not None}
    return {
        "cpu_count": os.cpu_count(),
        "cpu_model": _cpu_model(),
        "processor": platform.processor() or platform.machine(),
        "platform": platform.platform(),
        "python": sys.version.split()[0],
        "versions": versions,
    }


def ros_isolation() -> int:
    """Reserve this run's ROS domain (see ``vel_gripper_common.domains``); return its ID.

    Call it before anything imports rclpy, so that a benchmark never sees the nodes of a
    test or of another benchmark running beside it. An inherited ``ROS_DOMAIN_ID`` wins, as
    upstream does: isolation is then the caller's job. Child processes inherit the ID.
    """
    return isolate_ros_domain()


def argument_parser(description: str | None) -> argparse.ArgumentParser:
    """A parser with the standard ``--quick`` and ``--out DIR``; add the script's own flags."""
    parser = argparse.ArgumentParser(description=(description or "").strip().split("\n")[0])
    parser.add_argument(
        "--quick",
        action="store_true",
        help="same code paths with tiny sizes, for make test; writes to out/bench-quick/",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help=f"output directory (default {RESULTS.relative_to(ROOT)}/, "
        f"or {QUICK_OUT.relative_to(ROOT)}/ with --quick)",
    )
    return parser


def parse_args(
    description_or_parser: str | argparse.ArgumentParser | None,
    argv: Sequence[str] | None = None,
) -> argparse.Namespace:
    """Parse the command line; ``args.out`` is always set (quick: ``out/bench-quick/``)."""
    parser = (
        description_or_parser
        if isinstance(description_or_parser, argparse.ArgumentParser)
        else argument_parser(description_or_parser)
    )
    args = parser.parse_args(argv)
    if args.out is None:
        args.out = QUICK_OUT if args.quick else RESULTS
    return args


def jsonable(x: Any) -> Any:
    """Plain JSON: numpy scalars and arrays as numbers and lists, inf/nan as strings.

    ``json.dumps`` would otherwise write ``NaN``, which strict JSON readers refuse.
    """
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if hasattr(x, "tolist"):  # numpy array or scalar, without importing numpy here
        return jsonable(x.tolist())
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    if isinstance(x, Path):
        return str(x)
    return x


def write_results(
    name: str,
    report: dict[str, Any],
    figure: Any,
    out_dir: Path,
    *,
    quick: bool,
    dpi: int = 110,
) -> Path:
    """Write ``<name>.json`` (``machine`` and ``quick`` first, then ``report``) and ``<name>.png``.

    ``figure`` is a matplotlib Figure (closed after saving) or None. A quick run is refused
    if it would write into ``benchmarks/results/``: quick figures are not results.
    Returns the JSON's path.
    """
    out_dir = Path(out_dir)
    if quick and out_dir.resolve() == RESULTS.resolve():
        raise ValueError(f"--quick output must not overwrite {RESULTS}")
    if clash := {"machine", "quick"} & report.keys():
        raise ValueError(f"write_results adds {sorted(clash)} itself; drop them from the report")
    out_dir.mkdir(parents=True, exist_ok=True)
    doc = {"machine": machine_info(), "quick": quick, **report}
    path = out_dir / f"{name}.json"
    path.write_text(json.dumps(jsonable(doc), indent=2) + "\n")
    if figure is not None:
        import matplotlib.pyplot as plt  # noqa: PLC0415 - only when there is a figure

        figure.savefig(out_dir / f"{name}.png", dpi=dpi)
        plt.close(figure)
    return path
