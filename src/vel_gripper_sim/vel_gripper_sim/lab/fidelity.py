"""Which fidelity answers a lab scene (issue 29 item 4): the resolution rule's choice
(:func:`~vel_gripper_sim.quasi_static.choose_fidelity`) screened for where the
quasi-static answer fails (:func:`~vel_gripper_sim.quasi_static.screen.screened_choice`)
by default, or the one asked for (``--fidelity``). A scene the screen flags, or the
quasi-static fidelity declines (``UnsupportedSceneError``) or cannot solve
(``NoEquilibriumError``), falls back to the dynamic world; every row records which
fidelity answered, why, and the error the choice expects. Under ``auto`` the
quasi-static answer comes before the screen (:func:`answered_then_screened`): a scene
it refuses costs no screen."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any, TypeVar

import numpy as np

from vel_gripper_common.lock import Lock
from vel_gripper_model import FingerModel
from vel_gripper_sim.chain import CONTACT_SAMPLE_M
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.objects import ROUND_SHAPES
from vel_gripper_sim.quasi_static import (
    FidelityChoice,
    NoEquilibriumError,
    QuasiStaticGrasp,
    UnsupportedSceneError,
    choose_fidelity,
)
from vel_gripper_sim.quasi_static.choice import DYNAMIC, QUASI_STATIC
from vel_gripper_sim.quasi_static.handoff import HandedOffError, HandOff
from vel_gripper_sim.quasi_static.screen import screened_choice
from vel_gripper_sim.world_types import SceneConfig

#: The lab's fidelity option: the rule's choice, or one fidelity for every scene.
AUTO = "auto"
FIDELITIES = (AUTO, QUASI_STATIC, DYNAMIC)
#: How a row that the quasi-static fidelity declined or could not solve says so, and
#: one whose dynamic world started from the quasi-static equilibrium.
FELL_BACK = "fell back to dynamic"
HANDED_OFF = "handed off: the dynamic world started from the closed quasi-static grasp"

T = TypeVar("T")


def check_fidelity(fidelity: str) -> str:
    """``fidelity`` itself, or ValueError naming it and the choices."""
    if fidelity not in FIDELITIES:
        raise ValueError(f"fidelity {fidelity!r} is not one of {', '.join(FIDELITIES)}")
    return fidelity


def pick(
    model: FingerModel,
    config: SceneConfig,
    lock: Lock,
    fidelity: str,
    law: FoldLaw | None = None,
    *,
    pull_out: bool = False,
    pressure_pa: float | None = None,
    release: bool = True,
) -> FidelityChoice:
    """The fidelity for one scene: the rule's choice under ``auto``, else the one asked
    for (a forced quasi-static scene still falls back if the fidelity declines it).
    With ``pressure_pa``, an ``auto`` scene the rule gives the quasi-static fidelity is
    screened (:func:`~vel_gripper_sim.quasi_static.screen.screened_choice`, closed to
    that pressure, released if ``release``): a flagged or declined one falls back."""
    check_fidelity(fidelity)
    if fidelity == DYNAMIC:
        return FidelityChoice(DYNAMIC, "asked for (fidelity dynamic)")
    choice = choose_fidelity(model, config, lock.mode, law, pull_out=pull_out)
    if fidelity == QUASI_STATIC and choice.fidelity == DYNAMIC:
        return FidelityChoice(QUASI_STATIC, f"asked for; the rule would not: {choice.reason}")
    if fidelity != AUTO or choice.fidelity == DYNAMIC or pressure_pa is None:
        return choice
    if lock.locked_folds:
        config = replace(config, tip_free_folds=lock.free_folds)
    screened, _ = screened_choice(
        model, config, lock.mode, pressure_pa, law, pull_out=pull_out, release=release
    )
    if screened.fidelity == DYNAMIC:
        return FidelityChoice(DYNAMIC, f"{FELL_BACK} (the stability screen): {screened.reason}")
    return screened


def record(choice: FidelityChoice, answered: str, why: str | None = None) -> dict[str, Any]:
    """The row's fidelity fields: which answered, the choice and its reason, and the
    error expected (None where the dynamic world answered: its own claims apply)."""
    qs = answered == QUASI_STATIC
    return {
        "fidelity": answered,
        "fidelity_chosen": choice.fidelity,
        "fidelity_reason": choice.reason if why is None else why,
        "expected_force_error_pct": choice.expected_force_error_pct if qs else None,
        "expected_position_error_mm": choice.expected_position_error_mm if qs else None,
    }


def routed(
    choice: FidelityChoice, quasi_static: Callable[[], T], dynamic: Callable[[], T]
) -> tuple[T, dict[str, Any]]:
    """The answer of the chosen fidelity and its :func:`record`; the dynamic one if the
    quasi-static fidelity declines the scene or finds no equilibrium on the way."""
    if choice.fidelity == DYNAMIC:
        return dynamic(), record(choice, DYNAMIC)
    try:
        return quasi_static(), record(choice, QUASI_STATIC)
    except (UnsupportedSceneError, NoEquilibriumError) as exc:
        return dynamic(), record(choice, DYNAMIC, _fell_back(exc))


def _fell_back(error: Exception) -> str:
    if isinstance(error, HandedOffError):  # its own error, not the wrapper
        error = error.error
    return f"{FELL_BACK}: {type(error).__name__}: {error}"


def answered_then_screened(
    model: FingerModel,
    config: SceneConfig,
    lock: Lock,
    law: FoldLaw | None,
    quasi_static: Callable[[], T],
    dynamic: Callable[[], T],
    *,
    pressure_pa: float,
    pull_out: bool = False,
    release: bool = True,
    handed: Callable[[HandOff], T] | None = None,
    fallback: Callable[[], T] | None = None,
    note: Callable[[T], str] | None = None,
) -> tuple[T, dict[str, Any]]:
    """The lab's routing under ``auto``: where the rule chooses quasi-static, the
    quasi-static answer is tried first and a refusal (``UnsupportedSceneError``,
    ``NoEquilibriumError``) is the row's, dynamic with the refusal as its reason,
    before the screen runs; an answer found is the row's only if the screen
    (:func:`pick` at ``pressure_pa``) then passes the scene, else the dynamic world's
    with the screen's reason. The rows answered are those of the screen first (an
    answer needs both), at less cost where the answer refuses: a pull-out with area
    friction whose release ejects the object (followed without it only), fingers
    touching, a release with no equilibrium, a sample not round. A refusal that carries
    its last equilibrium (:class:`~vel_gripper_sim.quasi_static.handoff.HandedOffError`) is
    answered by ``handed`` from that state, if given, not by ``dynamic`` from scratch.
    ``fallback``: how a row that falls back is answered from scratch (``dynamic`` if None;
    the lab's pull-outs ramp the pull cheaply there, docs/quasi-static.md). ``note``: what
    a row answered by ``handed`` or ``fallback`` adds to its reason ('': nothing)."""

    def fell_back(
        answer: T, choice: FidelityChoice, why: str | None = None
    ) -> tuple[T, dict[str, Any]]:
        row = record(choice, DYNAMIC, why)
        extra = note(answer) if note else ""
        if extra:
            row["fidelity_reason"] += f"; {extra}"
        return answer, row

    fallback = fallback or dynamic
    rule = pick(model, config, lock, AUTO, law, pull_out=pull_out)
    if rule.fidelity == DYNAMIC:
        return dynamic(), record(rule, DYNAMIC)
    try:
        answer = quasi_static()
    except HandedOffError as exc:
        if handed is None:
            return fell_back(fallback(), rule, _fell_back(exc))
        return fell_back(handed(exc.state), rule, f"{_fell_back(exc)}; {HANDED_OFF}")
    except (UnsupportedSceneError, NoEquilibriumError) as exc:
        return fell_back(fallback(), rule, _fell_back(exc))
    screened = pick(
        model, config, lock, AUTO, law, pull_out=pull_out, pressure_pa=pressure_pa, release=release
    )
    if screened.fidelity == DYNAMIC:
        return fell_back(fallback(), screened)
    return answer, record(screened, QUASI_STATIC)


def fidelity_count(rows: list[dict[str, Any]]) -> dict[str, int]:
    """How many rows each fidelity answered, and how many fell back to dynamic."""
    out = {QUASI_STATIC: 0, DYNAMIC: 0, "fell_back": 0}
    for r in rows:
        out[r["fidelity"]] += 1
        out["fell_back"] += r["fidelity_reason"].startswith(FELL_BACK)
    return out


def require_round(config: SceneConfig) -> None:
    """UnsupportedSceneError unless the object is round: :func:`face_length_near_m`
    measures against a circle only."""
    spec = config.obj
    if spec is None or spec.shape not in ROUND_SHAPES:
        raise UnsupportedSceneError(
            f"object {spec and spec.shape!r}: the lab measures the face length near round "
            "objects only quasi-statically"
        )


def face_length_near_m(
    grasp: QuasiStaticGrasp, gap_m: float, radius_m: float | None = None
) -> tuple[float, float]:
    """Each finger's inner-face length within ``gap_m`` of the round object (m), touching
    or not, sampled as the world's ``face_length_near_object_m`` samples it: points every
    CONTACT_SAMPLE_M along each segment's inner edge (its body frame's y = 0).
    ``radius_m``: measured against that circle about the object's centre instead (an
    ejected round object, solved as its inscribed polygon)."""
    if radius_m is None:
        require_round(grasp.config)
    prob = grasp.prob
    radius = prob.radius if radius_m is None else radius_m
    phi, pose = prob.split(grasp.q)
    lengths = []
    for f, finger in enumerate(prob.fingers):
        poses = finger.poses(phi[f])
        hits = 0
        for (x, y, angle), ln in zip(poses, finger.lengths, strict=True):
            s = np.arange(CONTACT_SAMPLE_M / 2.0, float(ln), CONTACT_SAMPLE_M)
            px, py = x + s * np.cos(angle), y + s * np.sin(angle)
            gap = np.hypot(px - pose[0], py - pose[1]) - radius
            hits += int(np.count_nonzero(gap < gap_m))
        lengths.append(hits * CONTACT_SAMPLE_M)
    return lengths[0], lengths[1]


def closed_grasp(
    model: FingerModel,
    config: SceneConfig,
    lock: Lock,
    pressure_pa: float,
    law: FoldLaw | None = None,
) -> QuasiStaticGrasp:
    """The quasi-static grasp of ``config`` with ``lock`` set (the rigid lock at its
    free folds), closed on in the scenes' steps up to ``pressure_pa``, still on its
    support."""
    if lock.locked_folds:
        config = replace(config, tip_free_folds=lock.free_folds)
    grasp = QuasiStaticGrasp(model, config, law)
    grasp.set_mode(lock.mode)
    grasp.close_on(pressure_pa)
    return grasp
