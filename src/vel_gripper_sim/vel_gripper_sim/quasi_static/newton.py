"""The damped Newton iteration of one quasi-static equilibrium, compiled with its
evaluations (:func:`.kernel.evaluate`): one call a load step, no Python between the
iterations (the numpy loop cost ~0.2 ms an evaluation beside the kernel's ~0.02 ms).
The damping and its reasons are in :func:`.solver.solve`'s docstring.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

from vel_gripper_sim.quasi_static.kernel import evaluate

#: Convergence: joint moments (N m), object forces (N) and torque (N m); 1e-5 N against
#: the 3-16 N contact forces of the scenes (the answers move by under 1e-5 N from the
#: 10x tighter tolerances, measured).
TOL_MOMENT_NM = 1e-6
TOL_FORCE_N = 1e-5
#: A load step not converged in this many iterations is split by the caller (fewer
#: iterations on a step that will fail cost less than the split's smaller steps).
MAX_ITERATIONS = 12
#: A Newton run whose residual has not fallen below STALL_RATIO of what it was
#: STALL_ITERATIONS iterations before gives up (the caller splits the load step).
STALL_ITERATIONS = 5
STALL_RATIO = 0.9
#: A load step whose Newton step has not halved in SLOW_ITERATIONS iterations is given
#: up for the caller to split (measured: full-mode hold 276 -> 207 evaluations), unless
#: the run is ``patient`` (the pull-out search's confirming run).
SLOW_ITERATIONS = 6
SLOW_RATIO = 0.5
#: With ``stall``, a Newton step that would move the object further than this (m) means
#: the tangent has (nearly) no stiffness against the load left: past a limit point.
RUNAWAY_M = 0.05
#: Largest Newton move per iteration: joint (rad), object (m), object turn (rad).
MAX_JOINT_STEP_RAD = 0.05
MAX_OBJECT_STEP_M = 1e-3
#: Damping: a step is halved at most MAX_HALVINGS times, down to MIN_DAMPING of it.
MAX_HALVINGS = 5
#: In the pull-out search, where a failing step is expected, fewer.
STALL_HALVINGS = 2
MIN_DAMPING = 0.1


@numba.njit(cache=True)
def converged(res: Any, nf: int, released: bool) -> bool:
    """Every joint moment and object force within its tolerance."""
    for i in range(2 * nf):
        if abs(res[i]) > TOL_MOMENT_NM:
            return False
    if released:
        return bool(
            abs(res[2 * nf]) <= TOL_FORCE_N
            and abs(res[2 * nf + 1]) <= TOL_FORCE_N
            and abs(res[2 * nf + 2]) <= TOL_MOMENT_NM
        )
    return True


@numba.njit(cache=True)
def _norm(v: Any, nf: int, released: bool, joint: float, obj: float) -> float:
    """Euclidean norm of ``v`` with the joints' and the torque's entries over ``joint``
    and the object's forces or moves over ``obj``."""
    acc = 0.0
    for i in range(len(v)):
        scale = obj if released and 2 * nf <= i < 2 * nf + 2 else joint
        acc += (v[i] * (1.0 / scale)) ** 2  # as the numpy form scaled it
    return math.sqrt(acc)


@numba.njit(cache=True)
def scaled_norm(res: Any, nf: int, released: bool) -> float:
    """The residual's size in units of its tolerances."""
    return _norm(res, nf, released, TOL_MOMENT_NM, TOL_FORCE_N)


@numba.njit(cache=True)
def step_norm(dq: Any, nf: int, released: bool) -> float:
    """A Newton step's size, the object's moves in units of MAX_OBJECT_STEP_M against
    the joints' in MAX_JOINT_STEP_RAD."""
    return _norm(dq, nf, released, MAX_JOINT_STEP_RAD, MAX_OBJECT_STEP_M)


@numba.njit(cache=True)
def limit(dq: Any, nf: int, released: bool) -> Any:
    """``dq`` shrunk so no joint turns, and the object neither moves nor turns, more
    than the per-iteration limits."""
    worst = 0.0
    for i in range(2 * nf):
        worst = max(worst, abs(dq[i]) / MAX_JOINT_STEP_RAD)
    if released:
        moved = max(abs(dq[2 * nf]), abs(dq[2 * nf + 1])) / MAX_OBJECT_STEP_M
        worst = max(worst, moved, abs(dq[2 * nf + 2]) / MAX_JOINT_STEP_RAD)
    return dq / max(1.0, worst)


@numba.njit(cache=True)
def _acceptable(
    tan: Any, size: float, alpha: float, res: Any, new: Any, before: Any, nf: int, rel: bool
) -> bool:
    """Keep a damped step: its scaled residual falls, or the old tangent's correction
    at the trial is below ``(1 - alpha / 2)`` of the step (only while the trial keeps
    every contact it had); never a trial that lets a held object float free."""
    after = new[7]
    if rel and before.any() and not after.any():
        return False  # a free-floating object has no stiffness: never a useful iterate
    if scaled_norm(new[0], nf, rel) < scaled_norm(res, nf, rel):
        return True
    if np.any(before & ~after):
        return False  # the old tangent's stiffness from a lost contact no longer exists
    correction = np.linalg.solve(tan, new[0])
    return step_norm(correction, nf, rel) <= (1.0 - 0.5 * alpha) * size


@numba.njit(cache=True)
def evaluate_at(q: Any, inputs: Any) -> Any:
    """:func:`.kernel.evaluate` at ``q`` (``inputs``: :func:`.solver.kernel_inputs`).
    Python calls this, not the kernel itself: with both loaded from numba's cache, the
    kernel called from Python after :func:`newton` had run failed to box its result
    (numba 0.68: "NRT_adapt_ndarray_to_python: descr is NULL", seen here)."""
    return evaluate(q, *inputs)


@numba.njit(cache=True)
def newton(q0: Any, inputs: Any, stall: bool, patient: bool) -> Any:
    """Damped Newton from ``q0`` (``inputs``: :func:`.solver.kernel_inputs`): the end
    state, whether it converged, its iterations and evaluations, and its evaluation."""
    nf, rel = int(inputs[0][1]), inputs[0][2] > 0.0
    q = q0.copy()
    ev = evaluate(q, *inputs)
    evals = 1
    history = np.zeros(MAX_ITERATIONS)
    for it in range(MAX_ITERATIONS):
        res, tan, before = ev[0], ev[1], ev[7]
        if converged(res, nf, rel):
            return q, True, it, evals, ev
        try:
            full = np.linalg.solve(tan, res)
        except Exception:  # a singular tangent: the caller splits the step
            return q, False, it, evals, ev
        if stall and rel and math.sqrt(full[2 * nf] ** 2 + full[2 * nf + 1] ** 2) > RUNAWAY_M:
            return q, False, it, evals, ev  # no stiffness left: runs away
        dq = limit(full, nf, rel)
        size = step_norm(dq, nf, rel)
        history[it] = size
        if stall and it >= STALL_ITERATIONS and size > STALL_RATIO * history[it - STALL_ITERATIONS]:
            return q, False, it, evals, ev  # stalled: give the step up
        slow = it >= SLOW_ITERATIONS and size > SLOW_RATIO * history[it - SLOW_ITERATIONS]
        if slow and not (stall or patient):
            return q, False, it, evals, ev  # not converging: split
        alpha, trial, new = 1.0, q, ev
        for _ in range(STALL_HALVINGS if stall else MAX_HALVINGS):
            trial = q + alpha * dq
            new = evaluate(trial, *inputs)
            evals += 1
            if alpha <= MIN_DAMPING or _acceptable(tan, size, alpha, res, new, before, nf, rel):
                break
            alpha *= 0.5
        q, ev = trial, new
    return q, converged(ev[0], nf, rel), MAX_ITERATIONS, evals, ev
