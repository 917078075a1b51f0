"""Free bending, sim against model: the paper's horizontal bending test."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vel_gripper_common.modes import DEFAULT_TIP_FREE_FOLDS, GripperMode
from vel_gripper_model import PAPER_TESTED_MAX_PRESSURE_PA, FingerModel
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.lab.common import KPA
from vel_gripper_sim.lab.plots import figure, save
from vel_gripper_sim.resolution import Resolution
from vel_gripper_sim.scenes import FREE_OPENING_M, SETTLE_TIMEOUT_S
from vel_gripper_sim.world import GripperWorld
from vel_gripper_sim.world_types import SceneConfig

#: The paper's bending test: 0-130 kPa in 10 kPa steps.
BENDING_STEP_PA = 10e3
BENDING_PRESSURES_PA = tuple(
    float(p)
    for p in np.arange(0.0, PAPER_TESTED_MAX_PRESSURE_PA + BENDING_STEP_PA / 2, BENDING_STEP_PA)
)


def bending_sweep(
    model: FingerModel,
    pressures_pa: Sequence[float] = BENDING_PRESSURES_PA,
    tip_free_folds: int = DEFAULT_TIP_FREE_FOLDS,
    resolution: Resolution | None = None,
    law: FoldLaw | None = None,
) -> dict[str, Any]:
    """Free bending, gravity off (the paper's horizontal test), sim against model."""
    law = law or FoldLaw(model)
    rows: list[dict[str, Any]] = []
    for mode in GripperMode:
        world = GripperWorld(
            model,
            SceneConfig(
                opening_m=FREE_OPENING_M,
                gravity_m_s2=0.0,
                tip_free_folds=tip_free_folds,
                resolution=resolution,
            ),
            law,
        )
        world.set_mode(mode)
        for p in pressures_pa:
            world.set_pressure(p)
            settled = world.settle(SETTLE_TIMEOUT_S)
            st = world.state(with_contacts=False)
            sim = 0.5 * (st.fingers[0].bend_angle_rad + st.fingers[1].bend_angle_rad)
            ref = float(model.angle(p, world.locked_folds))
            locked = st.fingers[0].fold_angle_rad[: world.locked_folds]
            rows.append(
                {
                    "mode": mode,
                    "pressure_kpa": p / KPA,
                    "model_angle_deg": math.degrees(ref),
                    "sim_angle_deg": math.degrees(sim),
                    "error_pct": 100.0 * (sim - ref) / ref if ref > 0 else 0.0,
                    "abs_error_deg": math.degrees(abs(sim - ref)),
                    "locked_max_abs_deg": math.degrees(float(np.max(np.abs(locked), initial=0.0))),
                    "settled": settled,
                }
            )
    errors = [abs(float(r["error_pct"])) for r in rows]
    return {
        "experiment": "bending",
        "tip_free_folds": tip_free_folds,
        "resolution": _res_dict(world.resolution),
        "rows": rows,
        "max_abs_error_pct": max(errors),
        "all_settled": all(r["settled"] for r in rows),
    }


def plot_bending(result: dict[str, Any], path: Path) -> None:
    fig, (ax, ax_err) = figure(1, 2, figsize=(10, 4))
    for mode, color in (("full", "tab:blue"), ("tip", "tab:orange")):
        rows = [r for r in result["rows"] if r["mode"] == mode]
        p = [r["pressure_kpa"] for r in rows]
        ax.plot(p, [r["model_angle_deg"] for r in rows], "-", color=color, label=f"model, {mode}")
        ax.plot(p, [r["sim_angle_deg"] for r in rows], "o", color=color, label=f"sim, {mode}")
        ax_err.plot(p, [r["error_pct"] for r in rows], "o-", color=color, label=mode)
    ax.set(xlabel="pressure (kPa)", ylabel="bending angle (deg)", title="Free bending")
    ax.legend()
    ax_err.axhspan(-1, 1, color="0.9", label="1 % target")
    ax_err.set(xlabel="pressure (kPa)", ylabel="sim - model (%)", title="Calibration error")
    ax_err.legend()
    save(fig, path)


def _res_dict(res: Resolution) -> dict[str, Any]:
    return {
        "segments_per_fold": res.segments_per_fold,
        "dt_s": res.dt_s,
        "iterations": res.iterations,
    }
