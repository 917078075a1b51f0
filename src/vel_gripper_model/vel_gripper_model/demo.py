"""Print the model's pressure-to-angle table for full and tip mode and chart the VEL maps.

Run: ``python -m vel_gripper_model.demo --out out``. (``make demo`` runs the
closed-loop bring-up demo instead.) The chart needs matplotlib, an optional
dependency: ``pip install 'vel_gripper_model[demo]'``; without it the table is
still printed.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from .bending import PAPER_TESTED_MAX_PRESSURE_PA, FingerModel
from .geometry import PAPER_TIP_FREE_FOLDS

TIP_FREE_FOLDS = PAPER_TIP_FREE_FOLDS
#: The paper's operating range and step.
TABLE_STEP_PA = 10e3
TABLE_PRESSURES_PA = np.arange(0.0, PAPER_TESTED_MAX_PRESSURE_PA + 1.0, TABLE_STEP_PA)
#: Points of the chart's pressure axis.
CHART_POINTS = 261
MATPLOTLIB_HINT = "pip install 'vel_gripper_model[demo]'"


def table(model: FingerModel, tip_free_folds: int = TIP_FREE_FOLDS) -> str:
    """The pressure -> angle table as aligned text (angles in degrees)."""
    locked_tip = model.geometry.n_folds - tip_free_folds
    stretch = np.asarray(model.stretch(TABLE_PRESSURES_PA))
    full = np.degrees(model.angle(TABLE_PRESSURES_PA, 0))
    tip = np.degrees(model.angle(TABLE_PRESSURES_PA, locked_tip))
    lines = [
        f"{'P [kPa]':>8} {'stretch':>8} {'full [deg]':>11} {'tip [deg]':>10}",
        *(
            f"{p / 1e3:8.0f} {s:8.4f} {f:11.2f} {t:10.2f}"
            for p, s, f, t in zip(TABLE_PRESSURES_PA, stretch, full, tip, strict=True)
        ),
    ]
    return "\n".join(lines)


def chart(model: FingerModel, path: Path, tip_free_folds: int = TIP_FREE_FOLDS) -> None:
    """Two panels: theta(P) for every locked-fold count, and the shapes in both modes.

    ImportError (with the install hint) if matplotlib is missing.
    """
    try:
        import matplotlib.pyplot as plt  # noqa: PLC0415 (optional dependency, demo extra)
    except ImportError as exc:
        raise ImportError(f"the chart needs matplotlib: {MATPLOTLIB_HINT}") from exc
    n = model.geometry.n_folds
    pressures = np.linspace(0.0, PAPER_TESTED_MAX_PRESSURE_PA, CHART_POINTS)
    theta = model.angle_map(pressures)
    fig, (ax_map, ax_shape) = plt.subplots(1, 2, figsize=(11, 4.5))
    for locked in range(n + 1):
        style = "-" if locked in (0, n - tip_free_folds) else ":"
        ax_map.plot(pressures / 1e3, np.degrees(theta[locked]), style, label=f"{n - locked} free")
    ax_map.set(
        xlabel="pressure [kPa]",
        ylabel="finger angle theta [deg]",
        title="VEL maps (model, placeholder geometry)",
    )
    ax_map.legend(fontsize=7, ncol=2)
    ax_map.grid(alpha=0.3)
    for p_kpa, color in zip((0, 40, 80, 130), ("0.6", "C0", "C1", "C3"), strict=True):
        for locked, style in ((0, "-"), (n - tip_free_folds, "--")):
            xy = model.centerline(p_kpa * 1e3, locked) * 1e3
            ax_shape.plot(xy[:, 0], xy[:, 1], style, color=color, marker=".", ms=3)
        ax_shape.plot([], [], color=color, label=f"{p_kpa} kPa")
    ax_shape.plot([], [], "k-", label="full")
    ax_shape.plot([], [], "k--", label=f"tip ({tip_free_folds} free)")
    ax_shape.set(xlabel="x [mm]", ylabel="y [mm]", title="finger centreline", aspect="equal")
    ax_shape.legend(fontsize=7)
    ax_shape.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("out"), help="folder for the chart")
    args = parser.parse_args(argv)
    model = FingerModel()
    g = model.geometry
    print(f"vel_gripper_model: {model!r}")
    length_mm = g.length * 1e3
    print(f"geometry (PLACEHOLDER until calibrated): {g.n_folds} folds, {length_mm:.0f} mm long")
    print(f"domain: {model.domain}")
    print(f"tip mode: {TIP_FREE_FOLDS} free folds ({g.n_folds - TIP_FREE_FOLDS} locked)\n")
    print(table(model))
    p_max = PAPER_TESTED_MAX_PRESSURE_PA
    full_max = float(model.angle(p_max))
    print(f"\nfull finger at {p_max / 1e3:.0f} kPa: {math.degrees(full_max):.1f} deg")
    path = args.out / "model_map.png"
    try:
        chart(model, path)
    except ImportError as exc:
        print(f"chart skipped: {exc}")
        return 0
    print(f"chart: {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
