"""Pull-out force against pressure for one object and one lock: the curve a user asks for
when choosing a pressure (``python -m vel_gripper_sim.lab pullout-curve --object
block_202g --locked 7``). Each point is :func:`~vel_gripper_sim.lab.pull_out.pull_out_object`
at the table-top placement, the object's own plan opening."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from vel_gripper_common.lock import Lock
from vel_gripper_model import PAPER_TESTED_MAX_PRESSURE_PA, FingerModel
from vel_gripper_sim.lab.common import KPA, cached_law, parallel_map
from vel_gripper_sim.lab.fidelity import AUTO, check_fidelity
from vel_gripper_sim.lab.plots import figure, save
from vel_gripper_sim.lab.pull_out import PULL_MAX_N, pull_out_object
from vel_gripper_sim.objects import parse_object_spec
from vel_gripper_sim.scenes import PullSetup

#: The paper's test pressures above the first contact (kPa).
DEFAULT_PRESSURES_KPA = (40.0, 70.0, 100.0, 130.0)


def _point(case: tuple[FingerModel, str, int, float, str]) -> dict[str, Any]:
    model, obj, locked, pressure_kpa, fidelity = case
    spec = parse_object_spec(obj)
    assert spec is not None  # checked by pull_out_curve
    row = pull_out_object(
        model,
        spec,
        pressure_kpa * KPA,
        Lock(model.geometry.n_folds, locked),
        PullSetup(law=cached_law(model)),
        fidelity=fidelity,
    )
    return {
        "pressure_kpa": pressure_kpa,
        "pull_out_n": row["pull_out_force_n"],
        **{k: row[k] for k in ("fidelity", "fidelity_reason", "expected_force_error_pct")},
    }


def pull_out_curve(
    model: FingerModel,
    obj: str,
    locked: int,
    pressures_kpa: Sequence[float] = DEFAULT_PRESSURES_KPA,
    jobs: int = 1,
    fidelity: str = AUTO,
) -> dict[str, Any]:
    """The pull-out force of ``obj`` (a preset name or a YAML spec) with ``locked`` proximal
    folds locked, at each pressure; ValueError naming a bad object, lock or pressure."""
    if parse_object_spec(obj) is None:
        raise ValueError(f"object {obj!r}: a pull-out needs an object")
    lock = Lock(model.geometry.n_folds, locked)  # ValueError naming the lock and its range
    cap = PAPER_TESTED_MAX_PRESSURE_PA / KPA
    bad = [p for p in pressures_kpa if not 0.0 < p <= cap]
    if bad or not pressures_kpa:
        raise ValueError(f"pressures {list(pressures_kpa)!r} kPa must be in (0, {cap:g}] kPa")
    check_fidelity(fidelity)
    cases = [(model, obj, locked, float(p), fidelity) for p in pressures_kpa]
    rows = parallel_map(_point, cases, jobs)
    return {
        "object": obj,
        "locked_folds": lock.locked_folds,
        "free_folds": lock.free_folds,
        "max_pull_n": PULL_MAX_N,
        "rows": rows,
    }


def plot_pull_out_curve(result: dict[str, Any], path: Path) -> None:
    fig, ax = figure(1, 1, figsize=(6, 4))
    rows = result["rows"]
    force = [PULL_MAX_N if r["pull_out_n"] is None else r["pull_out_n"] for r in rows]
    ax.plot([r["pressure_kpa"] for r in rows], force, "o-")
    ax.axhline(PULL_MAX_N, color="0.6", lw=0.8, ls=":")
    ax.set(
        xlabel="pressure (kPa)",
        ylabel=f"pull-out force (N; {PULL_MAX_N:.0f} N = held to the cap)",
        title=(
            f"{result['object']}: {result['free_folds']} free / {result['locked_folds']} "
            "locked folds (sim, placeholder finger)"
        ),
    )
    ax.grid(alpha=0.3)
    save(fig, path)
