"""Two runs of ``paper`` (or ``auto``) side by side: the same rows answered by two
fidelities, row by row (``python -m vel_gripper_sim.lab.compare BASE.json NEW.json
--out OUT.json``). A pull-out row is matched on its setup, cylinder, pressure, lock,
placement and shear (a best-depth row on all but its depth, which each run searched for
itself); a conformity row on its sample, lock, depth and pressure; an auto row on its
object."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from vel_gripper_sim.lab.pull_out import BEST_DEPTH, capped_force_n

Key = tuple[Any, ...]


def _pull_key(r: dict[str, Any]) -> Key:
    place = () if r["setup"] == BEST_DEPTH else (round(r["depth_mm"], 6), round(r["opening_mm"], 6))
    return (
        r["setup"],
        r["diameter_mm"],
        r["pressure_kpa"],
        r["locked_folds"],
        r["shear_pa"],
        *place,
    )


def _conf_key(r: dict[str, Any]) -> Key:
    return (r["object"], r["locked_folds"], round(r["depth_mm"], 6), r["pressure_kpa"])


def paired(
    base: Iterable[dict[str, Any]], new: Iterable[dict[str, Any]], key: Callable[..., Key]
) -> list[tuple[dict[str, Any], dict[str, Any]]]:
    """The rows of ``new`` with their match in ``base`` (rows without one are left out)."""
    by_key = {key(r): r for r in base}
    return [(by_key[key(r)], r) for r in new if key(r) in by_key]


def differences(
    pairs: list[tuple[dict[str, Any], dict[str, Any]]], value: Callable[[dict[str, Any]], float]
) -> dict[str, Any]:
    """Per fidelity of the new row: how many, and new - base (absolute, and % where the
    base is not 0): median and largest magnitude, and the rows past 10 %."""
    out: dict[str, Any] = {}
    for fid in sorted({n.get("fidelity", "dynamic") for _, n in pairs}):
        sel = [(b, n) for b, n in pairs if n.get("fidelity", "dynamic") == fid]
        diff = np.array([value(n) - value(b) for b, n in sel])
        rel = np.array([100 * (value(n) / value(b) - 1) for b, n in sel if value(b) != 0])
        zero = [(value(b), value(n)) for b, n in sel if (value(b) == 0) != (value(n) == 0)]
        out[fid] = {
            "rows": len(sel),
            "median_abs_diff": float(np.median(np.abs(diff))) if len(diff) else None,
            "max_abs_diff": float(np.max(np.abs(diff))) if len(diff) else None,
            "median_abs_pct": float(np.median(np.abs(rel))) if len(rel) else None,
            "max_abs_pct": float(np.max(np.abs(rel))) if len(rel) else None,
            "rows_past_10_pct": int(np.sum(np.abs(rel) > 10.0)),
            "zero_in_one_only": zero,
        }
    return out


def _band_mean(mode: str) -> Callable[[dict[str, Any]], float]:
    return lambda r: float(r["band_mean_n"][mode])


def compare(base: dict[str, Any], new: dict[str, Any]) -> dict[str, Any]:
    """The two runs' verdicts and wall times, and the rows' differences (``paper``:
    pull-out N, conformity mm; ``auto``: each mode's band mean, N)."""
    if base["experiment"] != new["experiment"]:
        raise ValueError(f"cannot compare {base['experiment']!r} with {new['experiment']!r}")
    out: dict[str, Any] = {
        "experiment": new["experiment"],
        "fidelity": [base.get("fidelity", "dynamic"), new.get("fidelity", "dynamic")],
        "wall_time_s": [base.get("wall_time_s"), new.get("wall_time_s")],
    }
    if new["experiment"] == "auto":
        pairs = paired(base["rows"], new["rows"], lambda r: (r["object"],))
        out["rule_holds"] = [base["rule_holds"], new["rule_holds"]]
        out["within_rule"] = [sum(r["within_rule"] for r in x["rows"]) for x in (base, new)]
        out["band_mean_n"] = {
            mode: differences(pairs, _band_mean(mode)) for mode in ("auto", "full", "tip")
        }
        out["choice_changed"] = [
            n["object"] for b, n in pairs if b["chosen_locked_folds"] != n["chosen_locked_folds"]
        ]
        return out
    out["verdicts"] = {
        r["finding"]: [b["verdict"], r["verdict"]]
        for b, r in zip(base["findings"], new["findings"], strict=True)
    }
    pulls = [*base["pullout"]["rows"], *base["trend"]["rows"]]
    new_pulls = [*new["pullout"]["rows"], *new["trend"]["rows"]]
    out["pull_out_n"] = differences(paired(pulls, new_pulls, _pull_key), capped_force_n)
    out["conformity_mm"] = differences(
        paired(base["conformity"]["rows"], new["conformity"]["rows"], _conf_key),
        lambda r: float(r["contact_length_mm"]),
    )
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m vel_gripper_sim.lab.compare")
    parser.add_argument("base", type=Path, help="the baseline run's JSON (e.g. dynamic)")
    parser.add_argument("new", type=Path, help="the run to compare with it")
    parser.add_argument("--out", type=Path, required=True, help="where to write the JSON")
    args = parser.parse_args(argv)
    base, new = (json.loads(p.read_text()) for p in (args.base, args.new))
    result = compare(base, new)
    args.out.write_text(json.dumps(result, indent=1))
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
