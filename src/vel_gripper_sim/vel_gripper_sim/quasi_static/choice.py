"""Which fidelity a scene needs (issue 29 item 4, a first criterion): quasi-static where
the inputs are slow against the chain's first mode and the scene is one the quasi-static
fidelity models, dynamic otherwise; with the error the choice expects.

The criterion (package README, "Quasi-static fidelity"): the chain follows an input
quasi-statically when its first bending mode, at physical inertia and the scene's
segments per fold, is at least ``QS_MODE_RATIO`` (10) times faster than the input's
corner ``1/tau`` (the regulator lag, ``resolution.INPUT_TAU_S``, 0.15 s; a pull ramp is
slower still: the lab's 5 N/s adds 1 N in 0.2 s). The default finger has ``omega_1 tau``
= 15. Declined outright: no object, the ``tension_only`` lock, and the pull-out of an
object that is not round (not yet validated against the dynamic pull). Fingers touching
each other beside a round object are found only while solving
(``UnsupportedSceneError``), and so is a load path past a limit point
(``NoEquilibriumError``): the caller falls back then (the lab:
``vel_gripper_sim.lab.fidelity``).
"""

from __future__ import annotations

from dataclasses import dataclass

from vel_gripper_common.modes import GripperMode
from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw, finger_dims
from vel_gripper_sim.objects import ROUND_SHAPES
from vel_gripper_sim.resolution import (
    INPUT_TAU_S,
    QS_MODE_RATIO,
    first_mode_rad_s,
    segments_for_curvature,
)
from vel_gripper_sim.world_types import SceneConfig

QUASI_STATIC = "quasi_static"
DYNAMIC = "dynamic"
#: Expected errors against the dynamic fine reference, measured (benchmarks/quasi_static.py,
#: 2026-12-25): a full-mode or frictionless grasp agrees within 0.39 % and 0.23 mm; a
#: friction-held tip-mode grasp reads 2.5 % below pymunk (0.32 % from MuJoCo's reference).
EXPECTED_ERROR_FULL = (0.4, 0.25)
EXPECTED_ERROR_TIP_FRICTION = (2.5, 0.01)
#: A box or polygon object's hold, measured on the same benchmark (block, plate and knife
#: holds: +0.7 to +1.3 % a finger, 0.01-0.62 mm).
EXPECTED_ERROR_BOX = (1.3, 0.65)
#: A pull-out's limit load against the lab's dynamic pull (5 N/s, escape at 10 mm),
#: measured on the same benchmark: -3.4 to +3.8 % (tip 20/30 mm, full 30 mm, 100 kPa);
#: the escape is a limit load, so no position error applies.
EXPECTED_ERROR_PULL_OUT_PCT = 4.0
#: ... plus a force (N) a row, as its answer is known (:func:`pull_out_error_pct`): the
#: envelope of the 174 pulling quasi-static rows of the paper run against their dynamic
#: rows (docs/quasi-static.md, "Every quasi-static answer against its dynamic row"; every
#: miss low): the dynamic reading adds the 10 mm escape's travel (0.45 N measured at
#: 4 N) and some friction-held grasps hold past the quasi-static limit (up to 1.45 N
#: beyond 4 % with the folds free, 3.05 N with folds locked). In sample, not validated
#: on other scenes.
EXPECTED_ERROR_PULL_OUT_N = 1.5
EXPECTED_ERROR_PULL_OUT_LOCKED_N = 3.1


@dataclass(frozen=True)
class FidelityChoice:
    """The fidelity chosen, why, and the errors it expects (%, mm; None for dynamic:
    the adaptive rule's own claims apply)."""

    fidelity: str
    reason: str
    expected_force_error_pct: float | None = None
    expected_position_error_mm: float | None = None


def choose_fidelity(
    model: FingerModel,
    config: SceneConfig,
    mode: GripperMode | str,
    law: FoldLaw | None = None,
    input_tau_s: float = INPUT_TAU_S,
    *,
    pull_out: bool = False,
) -> FidelityChoice:
    """Quasi-static or dynamic for ``config`` in ``mode`` (module doc); ``pull_out``: the
    scene is a pull-out (the lab's 5 N/s pull, slower than the regulator lag it is
    judged against), so the error expected is the limit load's."""
    spec = config.obj
    if spec is None:
        return FidelityChoice(DYNAMIC, "no object: only a held object is modelled")
    round_object = spec.shape in ROUND_SHAPES
    if pull_out and not round_object:
        return FidelityChoice(
            DYNAMIC,
            f"object {spec.shape!r}: pull-outs are validated for round objects only",
        )
    if config.lock_law != "rigid":
        return FidelityChoice(DYNAMIC, f"lock_law {config.lock_law!r}: only the rigid lock")
    law = law or FoldLaw(model)
    dims = finger_dims(model)
    k = (
        config.resolution.segments_per_fold
        if config.resolution is not None
        else segments_for_curvature(dims, spec.min_radius_m)
    )
    omega_1 = first_mode_rad_s(law, dims, k, 1.0)
    ratio = omega_1 * input_tau_s
    if ratio < QS_MODE_RATIO:
        return FidelityChoice(
            DYNAMIC,
            f"inputs too fast: first mode {omega_1:.0f} rad/s x tau {input_tau_s:.3g} s = "
            f"{ratio:.1f} < {QS_MODE_RATIO:g}",
        )
    tip = GripperMode(mode) == GripperMode.TIP and spec.friction > 0.0
    force, position_mm = EXPECTED_ERROR_TIP_FRICTION if tip else EXPECTED_ERROR_FULL
    if not round_object:
        force, position_mm = EXPECTED_ERROR_BOX
    position: float | None = position_mm
    if pull_out:
        force, position = EXPECTED_ERROR_PULL_OUT_PCT, None
    return FidelityChoice(
        QUASI_STATIC,
        f"first mode {omega_1:.0f} rad/s x tau {input_tau_s:.3g} s = {ratio:.1f} >= "
        f"{QS_MODE_RATIO:g}: the chain follows its inputs quasi-statically",
        force,
        position,
    )


def pull_out_error_pct(force_n: float | None, locked_folds: int, max_pull_n: float) -> float:
    """The error (%) a quasi-static pull-out of ``force_n`` expects against the lab's
    dynamic pull: EXPECTED_ERROR_PULL_OUT_PCT plus its class's force over the answer
    (held to ``max_pull_n``: None counts as that; 0, not touching: no pull ran, the
    relative part alone)."""
    if force_n == 0.0:
        return EXPECTED_ERROR_PULL_OUT_PCT
    extra_n = EXPECTED_ERROR_PULL_OUT_LOCKED_N if locked_folds else EXPECTED_ERROR_PULL_OUT_N
    force = max_pull_n if force_n is None else force_n
    return EXPECTED_ERROR_PULL_OUT_PCT + 100.0 * extra_n / force
