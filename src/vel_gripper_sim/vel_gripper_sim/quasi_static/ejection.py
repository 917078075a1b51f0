"""The snapping release (issue 29 item 3): a release whose load-controlled path ends at
a limit point with the hand pushing the object up into it. Past the limit the fingers
let go and the object is shot into the palm (the dynamic world, every snapping row
looked at: the object ends against the palm, no finger touching it). Its pull-out then
starts from the palm and is found under displacement control.

The state the jump leaves: the object against the palm, the fingers closed to the
pressure around it (they curl under it and press on each other), solved as a closing
with the object there. The object is the polygon inscribed in the circle, because the
polygon contact has the fingers' contact with each other.

The descent: the object's centre is prescribed (the solver's support, ``released``
off; x and the turn held by the scene's mirror symmetry) and moved down from the palm,
each step the hand's equilibrium (committed: friction follows the path) with its
tangent positive definite, and the force the hand puts on the object read from the
released residual's rows. A load-controlled pull escapes past the largest upward
reaction met before the escape depth (ESCAPE_M below where the object started), so
that maximum is the pull-out force; the first drop after a rise is bisected down to
MIN_DESCENT_STEP_M (docs/quasi-static.md, "The snapping release").
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from vel_gripper_sim.objects import ObjectSpec
from vel_gripper_sim.quasi_static.grasp import ESCAPE_M, NoEquilibriumError, QuasiStaticGrasp
from vel_gripper_sim.quasi_static.solver import Solution, assemble
from vel_gripper_sim.quasi_static.stability import lowest_eigenvalue
from vel_gripper_sim.resolution import Resolution
from vel_gripper_sim.world import PALM_RADIUS_M

#: The descent's step (m) while the hand touches the object, and while nothing does.
DESCENT_STEP_M = 1e-4
FREE_STEP_M = 1e-3
#: A failed step, or the first drop after a rise, is bisected down to this (m).
MIN_DESCENT_STEP_M = 1e-6
#: How far (m) a point where the hand's Newton cycles is stepped over, tried in turn
#: (the polygon's side is 2 pi r / CIRCLE_VERTICES: 1.3 mm on the 20 mm cylinder).
SKIP_M = (1e-5, 3e-5, 1e-4, 3e-4)
#: A descent that needs more hand solves than this is given up (it would cost more than
#: the dynamic pull: the followed ones took 400-1700, 1-6 s at load 3).
MAX_DESCENT_SOLVES = 2500
#: Where the object starts the descent: this far (m) below touching the palm.
PALM_GAP_M = 1e-6
#: The closing at the palm (Pa): the scenes' 10 kPa steps fail where the fingertips
#: first meet (28 kPa, the 20 mm cylinder at the 62 mm opening); 2 kPa steps pass.
PALM_CLOSING_STEP_PA = 2e3
#: The circle's corners as a polygon (its sides 0.2 % of the radius inside it).
CIRCLE_VERTICES = 48
#: The highest pressure (Pa) an ejection is followed at. Measured against the saved
#: dynamic pull-outs (2026-12-25): full mode at 70-100 kPa -3.5 to +1.8 % (5 scenes);
#: at 130 kPa -2.1 to +19.8 % (4), and three of seven descents failed; the tip mode
#: +3.7 to +13.9 % (5).
EJECTION_MAX_PRESSURE_PA = 100e3
#: A failed release is an ejection when what the support still carried points down
#: (the hand pushes the object up) within this angle of the axis (rad).
EJECTION_MAX_ANGLE_RAD = 0.1


@dataclass
class Descent:
    """The descent's answer: the pull-out force (N; None: held to the ceiling), the
    centre's y (m) at the peak, the steps kept and the hand solves tried."""

    pull_out_n: float | None
    peak_y_m: float
    steps: int
    solves: int


def ejection_followed(grasp: QuasiStaticGrasp) -> bool:
    """An ejection (:func:`is_ejection`) this module follows: in full mode up to
    EJECTION_MAX_PRESSURE_PA, where its pull-outs were measured within the pull-out's
    expected 4 % of the dynamic world's (docs/quasi-static.md, "The snapping release")."""
    prob = grasp.prob
    return prob.locked == 0 and prob.pressure_pa <= EJECTION_MAX_PRESSURE_PA and is_ejection(grasp)


def is_ejection(grasp: QuasiStaticGrasp) -> bool:
    """The round object's release failed with the hand pushing it up into the hand."""
    hold = grasp.prob.hold
    return bool(
        grasp.polygon is None
        and grasp.prob.released
        and hold[1] < 0.0
        and abs(hold[0]) <= np.tan(EJECTION_MAX_ANGLE_RAD) * -hold[1]
    )


def at_palm(grasp: QuasiStaticGrasp) -> QuasiStaticGrasp:
    """A fresh grasp of ``grasp``'s scene with its object, as the inscribed polygon,
    against the palm, closed in PALM_CLOSING_STEP_PA steps to the same pressure at the
    round object's segments per fold."""
    spec = grasp.config.obj
    assert spec is not None
    r = grasp.prob.radius
    turn = np.linspace(0.0, 2.0 * np.pi, CIRCLE_VERTICES, endpoint=False)
    circle = tuple((r * float(np.cos(a)), r * float(np.sin(a))) for a in turn)
    depth = PALM_RADIUS_M + r + PALM_GAP_M
    polygon = ObjectSpec("polygon", spec.mass_kg, spec.friction, vertices_m=circle, depth_m=depth)
    resolution = grasp.config.resolution or Resolution(segments_per_fold=grasp.prob.k)
    palm = QuasiStaticGrasp(
        grasp.model, replace(grasp.config, obj=polygon, resolution=resolution), grasp.law
    )
    palm.set_mode(grasp.mode)
    palm.close_on(grasp.prob.pressure_pa, PALM_CLOSING_STEP_PA)
    return palm


def upward_reaction_n(grasp: QuasiStaticGrasp, joints: np.ndarray) -> float:
    """The hand's force on the object (N, +y: into the hand) with the object at the
    support and the hand at ``joints`` (the released residual's y row, no support)."""
    prob = grasp.prob
    saved = (prob.released, prob.hold)
    prob.released, prob.hold = True, np.zeros(3)
    run = grasp.polygon.assemble if grasp.polygon else assemble
    try:
        res, _, _, _ = run(prob, np.concatenate([joints, prob.support]), grasp.mem)
    finally:
        prob.released, prob.hold = saved
    return float(res[2 * prob.n_free + 1])


def descend(grasp: QuasiStaticGrasp, escape_y_m: float, max_pull_n: float) -> Descent:
    """The descent (module doc) of ``grasp`` (on its support, not released) down to
    ``escape_y_m``; the grasp is left at the peak. NoEquilibriumError if a hand
    equilibrium fails or is not stable on the way."""
    prob = grasp.prob
    if prob.released:
        raise ValueError("the descent prescribes the object: use a grasp on its support")
    best = (upward_reaction_n(grasp, grasp.q), float(prob.support[1]))
    peak = (grasp.q.copy(), prob.support.copy(), grasp._memory())
    last, rising, step, steps, solves = best[0], False, FREE_STEP_M, 0, 0
    while prob.support[1] > escape_y_m and best[0] < max_pull_n:
        if solves >= MAX_DESCENT_SOLVES:
            raise NoEquilibriumError(f"the descent took over {MAX_DESCENT_SOLVES} hand solves")
        saved = (grasp.q.copy(), prob.support.copy(), grasp._memory())
        prob.support = prob.support - np.array([0.0, min(step, prob.support[1] - escape_y_m), 0.0])
        sol = grasp._solve(grasp.q, patient=True)
        solves += 1
        if not sol.converged and step <= MIN_DESCENT_STEP_M:
            sol = _skip(grasp, saved[1], sol)  # no equilibrium here: step over the point
        grasp.evaluations += sol.evaluations
        ok = sol.converged and lowest_eigenvalue(sol.tangent)[0] > 0.0
        force = upward_reaction_n(grasp, sol.q) if ok else -np.inf
        if (not ok or (rising and force < last)) and step > MIN_DESCENT_STEP_M:
            grasp.q, prob.support, grasp.mem = saved
            step /= 2.0
            continue
        if not ok:
            raise NoEquilibriumError(
                f"the descent's hand equilibrium failed at y = {1e3 * prob.support[1]:.2f} mm"
            )
        grasp.q = np.asarray(sol.q, dtype=float)
        grasp._contacts = grasp._commit(sol)
        steps, rising, last = steps + 1, force > last, force
        # A step that had to be split grows back by doubling (not at once: the next
        # full step would fail again).
        step = min(2.0 * step, DESCENT_STEP_M if len(sol.contacts.candidate) else FREE_STEP_M)
        if force > best[0]:
            best = (force, float(prob.support[1]))
            peak = (grasp.q.copy(), prob.support.copy(), grasp._memory())
    grasp.q, prob.support, grasp.mem = peak
    held = best[0] >= max_pull_n
    return Descent(None if held else max(best[0], 0.0), best[1], steps, solves)


def _skip(grasp: QuasiStaticGrasp, before: np.ndarray, failed: Solution) -> Solution:
    """Where Newton cycles (a contact crossing one of the polygon's corners: its normal
    turns at once), the prescribed centre moved on by each of SKIP_M from ``before``
    until a hand equilibrium converges; ``failed`` if none does."""
    prob = grasp.prob
    for skip in SKIP_M:
        prob.support = before - np.array([0.0, skip, 0.0])
        sol = grasp._solve(grasp.q, patient=True)
        if sol.converged:
            return sol
    return failed


def ejected_pull_out(
    grasp: QuasiStaticGrasp, error: NoEquilibriumError, max_pull_n: float
) -> tuple[QuasiStaticGrasp, Descent]:
    """After ``error`` in ``grasp``'s release: if it is an ejection this module follows,
    the palm grasp (left at the descent's peak) and its descent to ESCAPE_M below the
    original support; else ``error`` again. The last few answers are kept: the stability
    screen and the lab ask for the same scene one after the other."""
    if not ejection_followed(grasp):
        raise error
    key = (grasp.config, str(grasp.mode), grasp.prob.pressure_pa, max_pull_n, id(grasp.law))
    found = _ANSWERS.get(key)
    if isinstance(found, NoEquilibriumError):
        raise found
    if found is None:
        start_y = float(grasp.prob.support[1])
        try:
            palm = at_palm(grasp)
            found = (palm, descend(palm, start_y - ESCAPE_M, max_pull_n))
        except NoEquilibriumError as exc:
            found = NoEquilibriumError(f"{error}; the ejection's descent: {exc}")
        _remember(key, found)
        if isinstance(found, NoEquilibriumError):
            raise found
    return found


#: The last ANSWERS_KEPT answers (or failures) of :func:`ejected_pull_out` by scene.
ANSWERS_KEPT = 4
_ANSWERS: dict[tuple[Any, ...], tuple[QuasiStaticGrasp, Descent] | NoEquilibriumError] = {}


def _remember(
    key: tuple[Any, ...], found: tuple[QuasiStaticGrasp, Descent] | NoEquilibriumError
) -> None:
    _ANSWERS[key] = found
    while len(_ANSWERS) > ANSWERS_KEPT:
        del _ANSWERS[next(iter(_ANSWERS))]
