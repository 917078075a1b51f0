"""The stability screen (issue 29 item 5): a scene solved quasi-statically twice, in its
closing steps and in steps FINER_STEP_DIVISOR times finer, with every detector of
:mod:`.stability` run on the way; :func:`screened_choice` sends a flagged scene to the
dynamic world with the flags in its reason.

A few ms of CPU a scene (two closings, releases and, for a pull-out, two searches).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vel_gripper_common.modes import GripperMode
from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.objects import ROUND_SHAPES
from vel_gripper_sim.quasi_static.choice import (
    DYNAMIC,
    QUASI_STATIC,
    FidelityChoice,
    choose_fidelity,
)
from vel_gripper_sim.quasi_static.ejection import ejected_pull_out, ejection_followed
from vel_gripper_sim.quasi_static.grasp import (
    NoEquilibriumError,
    QuasiStaticGrasp,
    UnsupportedSceneError,
)
from vel_gripper_sim.quasi_static.stability import (
    PATH_DEPENDENT,
    Flag,
    interlocking,
    nearest_pivot_m,
    no_equilibrium,
    path_dependent,
    snap_through,
)
from vel_gripper_sim.scenes import RAMP_STEP_PA
from vel_gripper_sim.world_types import SceneConfig

#: The finer closing the scene's answer is compared with: its step / 4.
FINER_STEP_DIVISOR = 4.0
#: The pull-out search's ceiling (N), the lab's PULL_MAX_N.
MAX_PULL_N = 40.0


@dataclass
class Run:
    """One quasi-static answer of a scene: the fingers' mean normal force (N) at the end
    of the closing and release, the pull-out limit (N, None: held to the ceiling) and
    its type, the flags, the halvings its load steps took."""

    force_n: float | None = None
    pull_out_n: float | None = None
    pull_limit: tuple[str, str] | None = None
    flags: list[Flag] = field(default_factory=list)
    halvings: int = 0
    declined: str | None = None
    #: The lower finger's normal force (N) at the end of the closing (the lab's touch
    #: test) and a box object's nearest contact to a hinge pivot (m; inf: no contact).
    lowest_finger_n: float | None = None
    nearest_pivot_m: float | None = None
    #: The release ejected the object into the palm (:mod:`.ejection`).
    ejected: bool = False


@dataclass
class Assessment:
    """A scene's screen: the run in its steps, the run in finer ones, and every flag."""

    scene_step: Run
    finer_step: Run
    flags: list[Flag]

    @property
    def unique(self) -> bool:
        """No flag and not declined."""
        return not self.flags and self.scene_step.declined is None


def run_once(
    model: FingerModel,
    config: SceneConfig,
    mode: GripperMode | str,
    pressure_pa: float,
    law: FoldLaw | None,
    step_pa: float,
    pull_out: bool,
    *,
    release: bool = True,
    descend: bool = True,
) -> Run:
    """Close in ``step_pa`` steps, release (unless not ``release``: a scene that keeps
    its object on the support), pull out if ``pull_out``; the flags on the way
    (snap-through over the closing and release, interlocking at the end of them). A
    pull-out's release that ejects the object (:mod:`.ejection`) is followed, its
    descent found only if ``descend`` (it starts afresh at the palm: the closing's step
    does not enter it)."""
    out = Run()
    phase = "pressure"
    try:
        grasp = QuasiStaticGrasp(model, config, law)
        grasp.set_mode(mode)
    except UnsupportedSceneError as exc:
        out.declined = str(exc)
        return out
    try:
        grasp.close_on(pressure_pa, step_pa)
        out.lowest_finger_n = float(min(grasp.state().normal_force_n))
        phase = "release"
        if release:
            grasp.release_object()
    except UnsupportedSceneError as exc:
        out.declined = str(exc)
        return out
    except NoEquilibriumError as exc:
        out.halvings = sum(r.halvings for r in grasp.history)
        if pull_out and phase == "release" and ejection_followed(grasp):
            return _ejected(out, grasp, exc, descend)
        out.flags.append(no_equilibrium(exc, phase, grasp.history))
        return out
    out.force_n = float(np.mean(grasp.state().normal_force_n))
    snap = snap_through(grasp.history)
    out.flags += [snap] if snap is not None else []
    out.halvings = sum(r.halvings for r in grasp.history)
    assert config.obj is not None
    if config.obj.shape not in ROUND_SHAPES:
        points, pivots = contact_points_and_pivots(grasp)
        out.nearest_pivot_m = nearest_pivot_m(points, pivots)
        lock = interlocking(points, pivots)
        out.flags += [lock] if lock is not None else []
    if pull_out and release:
        out.pull_out_n = grasp.pull_out_force(MAX_PULL_N)
        out.pull_limit = grasp.pull_limit
    return out


def _ejected(out: Run, grasp: QuasiStaticGrasp, error: NoEquilibriumError, descend: bool) -> Run:
    """``out`` for a release that ejects the object: its descent's pull-out if
    ``descend``; a descent that fails is the no-equilibrium flag."""
    out.ejected = True
    if not descend:
        return out
    try:
        _, found = ejected_pull_out(grasp, error, MAX_PULL_N)
    except NoEquilibriumError as exc:
        out.flags.append(no_equilibrium(exc, "release", grasp.history))
        return out
    out.pull_out_n = found.pull_out_n
    return out


def contact_points_and_pivots(grasp: QuasiStaticGrasp) -> tuple[np.ndarray, np.ndarray]:
    """The finger-object contact points (m) and every hinge pivot of both fingers (m)."""
    points = [c["point_m"] for c in grasp.state().contacts if c["body"] in ("left", "right")]
    phi, _ = grasp.prob.split(grasp.q)
    pivots = [f.poses(phi[i])[:, :2] for i, f in enumerate(grasp.prob.fingers)]
    return np.array(points, dtype=float).reshape(-1, 2), np.vstack(pivots)


def assess(
    model: FingerModel,
    config: SceneConfig,
    mode: GripperMode | str,
    pressure_pa: float,
    law: FoldLaw | None = None,
    *,
    threshold_pct: float,
    pull_threshold_pct: float | None = None,
    step_pa: float = RAMP_STEP_PA,
    pull_out: bool = False,
    release: bool = True,
) -> Assessment:
    """Both runs and the flags: each run's own, and path dependence when their forces
    differ by more than ``threshold_pct`` or their pull-out limits by more than
    ``pull_threshold_pct`` (default: ``threshold_pct``), or one release ejects the
    object and the other not. ``release``: :func:`run_once`'s."""
    law = law or FoldLaw(model)
    coarse = run_once(model, config, mode, pressure_pa, law, step_pa, pull_out, release=release)
    finer = step_pa / FINER_STEP_DIVISOR
    fine = run_once(
        model, config, mode, pressure_pa, law, finer, pull_out, release=release, descend=False
    )
    if coarse.ejected:
        fine.pull_out_n = coarse.pull_out_n  # the descent starts afresh: the same
    flags = list(coarse.flags) + [f for f in fine.flags if f.kind not in _kinds(coarse.flags)]
    if coarse.ejected != fine.ejected:
        flags.append(
            Flag(PATH_DEPENDENT, "the release ejects the object after one closing only", 1.0, 0.0)
        )
    pull_pct = threshold_pct if pull_threshold_pct is None else pull_threshold_pct
    pairs = [
        (coarse.force_n, fine.force_n, threshold_pct),
        (coarse.pull_out_n, fine.pull_out_n, pull_pct),
    ]
    spreads = [path_dependent(a, b, pct) for a, b, pct in pairs if a and b]
    worst = max((f for f in spreads if f is not None), key=lambda f: f.value, default=None)
    flags += [worst] if worst is not None else []
    return Assessment(coarse, fine, flags)


def _kinds(flags: list[Flag]) -> set[str]:
    return {f.kind for f in flags}


def screened_choice(
    model: FingerModel,
    config: SceneConfig,
    mode: GripperMode | str,
    pressure_pa: float,
    law: FoldLaw | None = None,
    *,
    pull_out: bool = False,
    release: bool = True,
) -> tuple[FidelityChoice, Assessment | None]:
    """:func:`.choice.choose_fidelity`, then the screen where it chose quasi-static: a
    flagged or declined scene goes to the dynamic world, its reason naming every flag
    (the thresholds for path dependence: the hold's and the pull-out's expected force
    errors)."""
    choice = choose_fidelity(model, config, mode, law, pull_out=pull_out)
    if choice.fidelity != QUASI_STATIC:
        return choice, None
    hold = choose_fidelity(model, config, mode, law).expected_force_error_pct or 0.0
    found = assess(
        model,
        config,
        mode,
        pressure_pa,
        law,
        threshold_pct=hold,
        pull_threshold_pct=choice.expected_force_error_pct,
        pull_out=pull_out,
        release=release,
    )
    if found.scene_step.declined is not None:
        why = f"declined by the quasi-static fidelity: {found.scene_step.declined}"
        return FidelityChoice(DYNAMIC, why), found
    if not found.flags:
        return choice, found
    reasons = "; ".join(f"{f.kind}: {f.reason}" for f in found.flags)
    return FidelityChoice(DYNAMIC, f"quasi-static answer flagged ({reasons})"), found
