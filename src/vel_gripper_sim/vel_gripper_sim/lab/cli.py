"""The lab's command line: ``python -m vel_gripper_sim.lab NAME --out DIR [--jobs N]``
runs an experiment and writes ``sim_<name>.json`` and ``sim_<name>.png``."""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from vel_gripper_model import FingerModel
from vel_gripper_sim.lab import auto, findings
from vel_gripper_sim.lab.bending import bending_sweep, plot_bending
from vel_gripper_sim.lab.common import default_model
from vel_gripper_sim.lab.conformity import conformity, plot_conformity
from vel_gripper_sim.lab.fidelity import AUTO, FIDELITIES, check_fidelity
from vel_gripper_sim.lab.grasp import grasp_all, plot_grasp
from vel_gripper_sim.lab.pull_out import (
    diameter_trend,
    plot_diameter_trend,
    plot_pull_out,
    pull_out,
)
from vel_gripper_sim.lab.pull_out_curve import (
    DEFAULT_PRESSURES_KPA,
    plot_pull_out_curve,
    pull_out_curve,
)
from vel_gripper_sim.lab.stability import (
    contact_stability_map,
    plot_contact_stability,
    plot_stability,
    stability_map,
)

Experiment = Callable[[FingerModel, int], dict[str, Any]]
Plot = Callable[[dict[str, Any], Path], None]


def experiments(curve: argparse.Namespace | None = None) -> dict[str, tuple[Experiment, Plot]]:
    """The CLI's experiments: each takes the model and the worker count (``curve``: the
    object, lock and pressures of ``pullout-curve``, and the pull-outs' ``fidelity``)."""
    obj, locked, pressures = (
        ("block_202g", 0, DEFAULT_PRESSURES_KPA)
        if curve is None
        else (curve.object, curve.locked, curve.pressures)
    )
    fid = AUTO if curve is None else check_fidelity(curve.fidelity)
    return {
        "pullout-curve": (
            lambda m, jobs: pull_out_curve(m, obj, locked, pressures, jobs, fid),
            plot_pull_out_curve,
        ),
        "bending": (lambda m, _jobs: bending_sweep(m), plot_bending),
        "conformity": (lambda m, jobs: conformity(m, jobs=jobs, fidelity=fid), plot_conformity),
        "grasp": (lambda m, jobs: grasp_all(m, jobs=jobs), plot_grasp),
        "pullout": (lambda m, jobs: pull_out(m, jobs=jobs, fidelity=fid), plot_pull_out),
        "trend": (
            lambda m, jobs: diameter_trend(m, jobs=jobs, fidelity=fid),
            plot_diameter_trend,
        ),
        "stability": (lambda m, _jobs: stability_map(m), plot_stability),
        "contact_stability": (lambda m, _jobs: contact_stability_map(m), plot_contact_stability),
        "paper": (
            lambda m, jobs: findings.paper(m, jobs=jobs, fidelity=fid),
            findings.plot_paper,
        ),
        "auto": (
            lambda m, jobs: auto.auto_validation(m, jobs=jobs, fidelity=fid),
            auto.plot_auto,
        ),
    }


#: The experiment names, in the order ``all`` runs them.
EXPERIMENT_NAMES = (
    "bending",
    "conformity",
    "grasp",
    "pullout",
    "trend",
    "stability",
    "contact_stability",
    "paper",
    "auto",
)


def run(
    name: str,
    out_dir: Path,
    model: FingerModel | None = None,
    jobs: int = 1,
    curve: argparse.Namespace | None = None,
) -> dict[str, Any]:
    """Run one experiment and write ``sim_<name>.json`` and ``sim_<name>.png``."""
    table = experiments(curve)
    if name not in table:
        raise ValueError(f"experiment {name!r} is not one of {', '.join(table)}")
    model = model or default_model()
    out_dir.mkdir(parents=True, exist_ok=True)
    func, plot = table[name]
    start = time.perf_counter()
    result = func(model, jobs)
    result["wall_time_s"] = time.perf_counter() - start
    (out_dir / f"sim_{name}.json").write_text(json.dumps(result, indent=1))
    plot(result, out_dir / f"sim_{name}.png")
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m vel_gripper_sim.lab")
    parser.add_argument("experiment", choices=[*EXPERIMENT_NAMES, "pullout-curve", "all"])
    parser.add_argument("--out", type=Path, default=Path("out"), help="output directory")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes for the sweeps")
    curve = parser.add_argument_group("pullout-curve: pull-out force against pressure")
    curve.add_argument("--object", default="block_202g", help="a preset name or a YAML spec")
    curve.add_argument("--locked", type=int, default=0, help="proximal folds locked (0: full)")
    parser.add_argument(
        "--fidelity",
        choices=FIDELITIES,
        default=AUTO,
        help="the pull-outs' fidelity: auto (the resolution rule's choice per scene, "
        "falling back to dynamic where quasi-static declines), quasi_static or dynamic",
    )
    curve.add_argument(
        "--pressures",
        type=lambda text: tuple(float(v) for v in text.split(",")),
        default=DEFAULT_PRESSURES_KPA,
        metavar="KPA,KPA,...",
        help="pressures, kPa",
    )
    args = parser.parse_args(argv)
    names = list(EXPERIMENT_NAMES) if args.experiment == "all" else [args.experiment]
    model = default_model()
    for name in names:
        try:
            result = run(name, args.out, model, args.jobs, args)
        except ValueError as exc:
            parser.error(str(exc))
        print(f"{name}: wrote {args.out / f'sim_{name}.json'} ({result['wall_time_s']:.1f} s)")
    return 0
