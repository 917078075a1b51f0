"""Why a solve stops: the tangent's softest modes along the load path.

``probe_path`` steps the pressure as ``solve_bending`` does (same problem, same cutbacks)
and, at each requested pressure, reads the state: fold angles and gaps, the smallest
volume ratio det F, and the lowest eigenvalues of the free-DOF tangent with where each
mode lives (its share on each block and on the hinges between them, and its largest
point). Under pressure control Newton cannot pass a limit point: there the lowest
eigenvalue falls to zero. A solve that stops with a healthy lowest eigenvalue stopped
for another reason (an element turning inside out, a step too long).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vel_gripper_model import NINJAFLEX, FingerGeometry

from .mesh import FingerMesh, MeshOptions, finger_mesh
from .solve import STEP_GROWTH, SolverOptions, _increment, _Problem, _state, check_pressures

FloatArray = NDArray[np.float64]

#: Eigenpairs taken nearest zero (shift-invert about 0 on the symmetric part).
DEFAULT_MODES = 4


@dataclass(frozen=True)
class StateProbe:
    """One converged state. Eigenvalues of the free-DOF tangent in N/mm (felupe's units:
    mm, MPa); ``mode_share[k]`` is mode k's squared amplitude on each block (base first),
    then on the hinge points between blocks (last entry); ``mode_peak_mm[k]`` the rest
    position of its largest displacement."""

    pressure_pa: float
    newton_iterations: int
    step_cuts: int
    fold_angles_rad: FloatArray
    min_gap_m: FloatArray
    min_volume_ratio: float
    eigenvalues: FloatArray
    mode_share: FloatArray
    mode_peak_mm: FloatArray
    cpu_s: float


@dataclass(frozen=True)
class PathProbe:
    """The probes up to where the path stopped; ``failed_residuals`` are the relative
    residual norms of the last failed Newton attempt (empty if every pressure was reached)."""

    dofs: int
    rest_eigenvalues: FloatArray
    states: tuple[StateProbe, ...]
    stopped_above_pa: float | None
    failed_residuals: tuple[float, ...]


def _tangent(prob: _Problem) -> Any:
    from felupe.tools._newton import jac_items  # noqa: PLC0415 - felupe's own assembly

    k = jac_items([prob.solid, prob.pressure], prob.field).tocsr()
    return k[prob.dof1][:, prob.dof1]


def lowest_modes(prob: _Problem, n_modes: int) -> tuple[FloatArray, FloatArray]:
    """(eigenvalues, eigenvectors over dof1) of the tangent's symmetric part nearest 0."""
    from scipy.sparse.linalg import eigsh  # noqa: PLC0415

    k = _tangent(prob)
    sym = 0.5 * (k + k.T)
    vals, vecs = eigsh(sym.tocsc(), k=n_modes, sigma=0.0, which="LM")
    order = np.argsort(vals)
    return np.asarray(vals[order]), np.asarray(vecs[:, order])


def mode_location(
    mesh: FingerMesh, dof1: NDArray[np.int_], vecs: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """(share per block + hinges, rest position of the peak point) of each mode."""
    n_pts = len(mesh.points_mm)
    in_block = np.zeros(n_pts, dtype=bool)
    for ids in mesh.blocks:
        in_block[ids] = True
    shares, peaks = [], []
    for v in vecs.T:
        u = np.zeros(3 * n_pts)
        u[dof1] = v
        amp = (u.reshape(-1, 3) ** 2).sum(axis=1)
        total = amp.sum()
        share = [amp[ids].sum() / total for ids in mesh.blocks]
        share.append(amp[~in_block].sum() / total)
        shares.append(share)
        peaks.append(mesh.points_mm[int(np.argmax(amp))])
    return np.asarray(shares), np.asarray(peaks)


def min_volume_ratio(prob: _Problem) -> float:
    """Smallest det F over the quadrature points (<= 0: an element turned inside out)."""
    f = np.asarray(prob.field.extract()[0])  # (3, 3, points, cells)
    return float(np.linalg.det(np.moveaxis(f, (0, 1), (-2, -1))).min())


class _Residuals:
    """Collects the relative residual norm of every Newton iteration (a felupe plugin)."""

    def __init__(self, fem: Any) -> None:
        log: list[float] = []
        self.log = log

        class _Plugin(fem.Plugin):  # type: ignore[misc]  # felupe ships no types
            def after_iteration(self, context: Any, state: Any) -> None:
                log.append(float(state.fnorm))

        self.plugin = _Plugin()


def _probe(
    prob: _Problem, mesh: FingerMesh, p: float, its: int, cuts: int, n_modes: int, c0: float
) -> StateProbe:
    _, folds, gaps = _state(mesh, prob)
    vals, vecs = lowest_modes(prob, n_modes)
    share, peak = mode_location(mesh, prob.dof1, vecs)
    return StateProbe(
        p, its, cuts, folds, gaps, min_volume_ratio(prob), vals, share, peak,
        time.process_time() - c0,
    )  # fmt: skip


def probe_path(
    geometry: FingerGeometry,
    pressures_pa: Sequence[float],
    locked_folds: int = 0,
    *,
    mesh: MeshOptions | None = None,
    options: SolverOptions | None = None,
    n_modes: int = DEFAULT_MODES,
) -> PathProbe:
    """Step to each pressure (``solve_bending``'s stepping and cutbacks, no contact stop)
    and probe the state there; stop at the first pressure Newton cannot reach."""
    p_req = check_pressures(pressures_pa)
    opts = options if options is not None else SolverOptions()
    fm = finger_mesh(geometry, mesh if mesh is not None else MeshOptions())
    prob = _Problem(fm, locked_folds, NINJAFLEX, opts)
    res = _Residuals(prob.fem)
    prob._plugins.append(res.plugin)
    c0 = time.process_time()
    rest = lowest_modes(prob, n_modes)[0]
    states: list[StateProbe] = []
    p_done, step = 0.0, opts.max_step_pa
    for target in p_req:
        its0, cuts = prob.iterations, 0
        while p_done < target:
            want = min(step, target - p_done)
            res.log.clear()
            dp = _increment(prob, p_done, want, opts)
            if dp is None:
                return PathProbe(fm.dofs, rest, tuple(states), p_done, tuple(res.log))
            cuts += round(math.log2(want / dp))
            p_done += dp
            step = min(opts.max_step_pa, dp * STEP_GROWTH)
        its = prob.iterations - its0
        states.append(_probe(prob, fm, p_done, its, cuts, n_modes, c0))
    return PathProbe(fm.dofs, rest, tuple(states), None, ())
