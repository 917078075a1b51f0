"""``solve_bending``: the FE finger under cavity pressure, with the tendon lock.

Load stepping in pressure (follower pressure on every cavity face), Newton at each
increment, checkpoint/restore and step halving when Newton fails. A failure is never a
silent number: the result says where it stopped (``status``, ``message``,
``last_converged_pressure_pa``) and leaves the unreached pressures NaN.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vel_gripper_model import NINJAFLEX, FingerGeometry, MooneyRivlin

from .lock import LOCK_KINDS, lock_boundaries
from .material import (
    DEFAULT_BULK_RATIO,
    MIN_BULK_RATIO,
    MPA_PER_PA,
    bulk_modulus_pa,
    felupe_material,
)
from .measure import block_rotations_rad, fold_angles_rad, gaps_m
from .mesh import FingerMesh, MeshOptions, finger_mesh
from .pressure import TetCavityPressure, cavity_faces
from .tetmesh import TetMeshOptions, finger_tet_mesh

FloatArray = NDArray[np.float64]

#: Pressures above this (Pa) are refused: the paper tested to 130 kPa, the model's domain
#: ends at 470 kPa on the placeholder geometry; beyond that the FE is not a reference.
MAX_PRESSURE_PA = 300e3
#: Newton: relative residual (free DOFs' force norm over the reactions') and iterations.
DEFAULT_NEWTON_TOL = 1e-6
DEFAULT_MAX_NEWTON_ITERATIONS = 16
#: Largest pressure increment (Pa) and how many times one increment may be halved.
DEFAULT_MAX_STEP_PA = 10e3
DEFAULT_MAX_CUTS = 5
#: After a converged increment the next may grow by this factor (up to the largest step).
STEP_GROWTH = 1.5
#: Fold walls closer than this (m) count as touching (self-contact is only detected).
DEFAULT_CONTACT_GAP_M = 0.0

#: Linear solvers: SciPy's SuperLU (always there) or MKL PARDISO through pypardiso (optional,
#: about 900 MB of Intel runtime wheels; 5-10x faster at 50k+ DOFs, README). "auto" takes
#: pypardiso when it imports.
LINEAR_SOLVERS = frozenset({"auto", "superlu", "pardiso"})

STATUS_COMPLETE = "complete"
STATUS_CONTACT = "contact"
STATUS_NOT_CONVERGED = "not converged"


class FEConvergenceError(RuntimeError):
    """Raised by :meth:`FEResult.check` when the solve stopped before the last pressure."""


@dataclass(frozen=True)
class SolverOptions:
    """How the load is stepped and when the solve stops (see the module constants)."""

    max_step_pa: float = DEFAULT_MAX_STEP_PA
    max_cuts: int = DEFAULT_MAX_CUTS
    newton_tol: float = DEFAULT_NEWTON_TOL
    max_newton_iterations: int = DEFAULT_MAX_NEWTON_ITERATIONS
    bulk_ratio: float = DEFAULT_BULK_RATIO
    contact_gap_m: float = DEFAULT_CONTACT_GAP_M
    stop_at_contact: bool = True
    lock: str = "tops"
    linear_solver: str = "auto"

    def __post_init__(self) -> None:
        _positive("max_step_pa", self.max_step_pa)
        _positive("newton_tol", self.newton_tol)
        for name, least in (("max_cuts", 0), ("max_newton_iterations", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < least:
                raise ValueError(f"{name} = {v!r} must be an int >= {least}")
        if not math.isfinite(self.bulk_ratio) or self.bulk_ratio < MIN_BULK_RATIO:
            raise ValueError(
                f"bulk_ratio = {self.bulk_ratio!r} must be finite and >= {MIN_BULK_RATIO}"
            )
        if not isinstance(self.contact_gap_m, int | float) or not math.isfinite(self.contact_gap_m):
            raise ValueError(f"contact_gap_m = {self.contact_gap_m!r} must be a finite number")
        if self.linear_solver not in LINEAR_SOLVERS:
            raise ValueError(
                f"linear_solver = {self.linear_solver!r}: expected one of {sorted(LINEAR_SOLVERS)}"
            )
        if self.lock not in LOCK_KINDS:
            raise ValueError(f"lock = {self.lock!r}: expected one of {sorted(LOCK_KINDS)}")


@dataclass(frozen=True)
class FEResult:
    """One FE curve. Angles in rad (model sense), gaps in m; NaN where not reached.

    ``fold_angles_rad[i, j]`` is fold j+1 (base to tip) at ``pressures_pa[i]``;
    ``min_gap_m[i, j]`` the smallest gap across its walls (4 mm unloaded on the default
    geometry). ``newton_iterations[i]`` counts every iteration spent since the previous
    pressure, failed attempts included.
    """

    geometry: FingerGeometry
    mesh: MeshOptions | TetMeshOptions
    locked_folds: int
    pressures_pa: FloatArray
    tip_angle_rad: FloatArray
    fold_angles_rad: FloatArray
    min_gap_m: FloatArray
    converged: NDArray[np.bool_]
    newton_iterations: NDArray[np.int_]
    dofs: int
    wall_s: float
    last_converged_pressure_pa: float
    status: str
    message: str
    contact_pressure_pa: float | None = None
    contact_fold: int | None = None
    options: SolverOptions = field(default_factory=SolverOptions)
    #: CPU time of this process (s): on a shared machine, wall time alone misleads.
    cpu_s: float = math.nan
    #: The linear solver that ran ("superlu" or "pardiso").
    linear_solver: str = ""

    @property
    def ok(self) -> bool:
        """Every requested pressure was reached."""
        return bool(np.all(self.converged))

    def check(self) -> FEResult:
        """Return self if every pressure was reached, else raise FEConvergenceError."""
        if not self.ok:
            raise FEConvergenceError(self.message)
        return self


def _positive(name: str, v: object) -> None:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
        raise ValueError(f"{name} = {v!r} must be a finite number > 0")


def check_pressures(pressures_pa: Sequence[float] | FloatArray) -> FloatArray:
    """The pressures as a 1-D array; ValueError unless finite, in [0, MAX], increasing."""
    if isinstance(pressures_pa, str | bytes) or np.ndim(pressures_pa) != 1:
        raise ValueError(f"pressures_pa = {pressures_pa!r} must be a 1-D sequence of numbers")
    for v in pressures_pa:
        if isinstance(v, bool) or not isinstance(v, int | float | np.floating | np.integer):
            raise ValueError(f"pressure {v!r} is not a number")
        if not math.isfinite(float(v)) or not 0.0 <= float(v) <= MAX_PRESSURE_PA:
            raise ValueError(f"pressure {v!r} Pa is outside [0, {MAX_PRESSURE_PA:g}] Pa")
    p = np.asarray(pressures_pa, dtype=float)
    if p.size == 0:
        raise ValueError("pressures_pa is empty")
    if np.any(np.diff(p) <= 0.0):
        raise ValueError(f"pressures_pa = {p.tolist()} must be strictly increasing")
    return p


def check_locked_folds(geometry: FingerGeometry, locked_folds: object) -> int:
    """locked_folds as an int in 0..n_folds-1; ValueError otherwise."""
    n = geometry.n_folds
    if isinstance(locked_folds, bool) or not isinstance(locked_folds, int | np.integer):
        raise ValueError(f"locked_folds = {locked_folds!r} must be an int in 0..{n - 1}")
    if not 0 <= int(locked_folds) <= n - 1:
        raise ValueError(f"locked_folds = {locked_folds} is outside 0..{n - 1} (n_folds = {n})")
    return int(locked_folds)


def linear_solver(name: str) -> tuple[str, Any]:
    """(name used, spsolve-like callable) for ``name`` in LINEAR_SOLVERS."""
    if name in {"auto", "pardiso"}:
        try:
            import pypardiso  # type: ignore[import-not-found,import-untyped,unused-ignore]  # noqa: PLC0415 - optional
        except ImportError:
            if name == "pardiso":
                raise ValueError(
                    "linear_solver = 'pardiso' needs pypardiso: pip install pypardiso==0.4.7"
                ) from None
        else:
            return "pardiso", pypardiso.spsolve
    from scipy.sparse.linalg import spsolve  # noqa: PLC0415

    return "superlu", spsolve


class _Problem:
    """The felupe objects of one finger: field, solid, cavity pressure, boundaries."""

    def __init__(
        self, mesh: FingerMesh, locked_folds: int, material: MooneyRivlin, opts: SolverOptions
    ) -> None:
        import felupe as fem  # noqa: PLC0415 - heavy, only when solving

        self.fem = fem
        self.opts = opts
        m = fem.Mesh(mesh.points_mm, mesh.cells, mesh.cell_type)
        tet = mesh.cell_type == "tetra10"
        region = fem.RegionQuadraticTetra(m) if tet else fem.RegionQuadraticHexahedron(m)
        self.field = fem.FieldContainer([fem.Field(region, dim=3)])
        bounds = lock_boundaries(self.field, mesh, locked_folds, opts.lock)
        self.dof0, self.dof1 = fem.dof.partition(self.field, bounds)
        self.ext0 = fem.dof.apply(self.field, bounds, self.dof0)
        bulk_mpa = bulk_modulus_pa(material, opts.bulk_ratio) * MPA_PER_PA
        self.solid = fem.SolidBodyNearlyIncompressible(
            felupe_material(material), self.field, bulk=bulk_mpa
        )
        self.pressure: Any
        if tet:
            faces = cavity_faces(mesh)
            self.pressure = TetCavityPressure(self.field, mesh.points_mm, faces)
        else:
            boundary = fem.RegionQuadraticHexahedronBoundary(m, mask=mesh.cavity)
            self.cavity_region = boundary
            self.pressure = fem.SolidBodyPressure(fem.FieldContainer([fem.Field(boundary, dim=3)]))
        self.solver_name, self._solver = linear_solver(opts.linear_solver)
        self.last_error = ""
        self.iterations = 0
        counter = self

        class _Count(fem.Plugin):  # type: ignore[misc]  # felupe ships no types
            def after_iteration(self, context: Any, state: Any) -> None:
                counter.iterations += 1

        self._plugins = [_Count()]

    def cavity_area_vector_mm2(self) -> FloatArray:
        """Sum of the cavity faces' undeformed area vectors (mm^2): (0, 0, section) if closed."""
        if isinstance(self.pressure, TetCavityPressure):
            return np.asarray(self.pressure.area_vectors_mm2().sum(axis=0), dtype=float)
        return np.asarray(self.cavity_region.dA.sum(axis=(1, 2)), dtype=float)

    def solve_at(self, pressure_pa: float) -> None:
        """Newton at ``pressure_pa`` from the current state; NewtonConvergenceError if not."""
        self.pressure.update(pressure_pa * MPA_PER_PA)
        self.fem.newtonraphson(
            self.field,
            items=[self.solid, self.pressure],
            dof1=self.dof1,
            dof0=self.dof0,
            ext0=self.ext0,
            tol=self.opts.newton_tol,
            maxiter=self.opts.max_newton_iterations,
            verbose=0,
            plugins=self._plugins,
            solver=self._solver,
        )

    def checkpoint(self) -> dict[str, Any]:
        return dict(self.solid.checkpoint())

    def restore(self, checkpoint: dict[str, Any]) -> None:
        self.solid.restore(checkpoint)

    @property
    def displacement_mm(self) -> FloatArray:
        return np.asarray(self.field[0].values, dtype=float)


@dataclass
class _Curve:
    """Per-pressure outputs, filled as the solve reaches each requested pressure."""

    pressures: FloatArray
    n_folds: int
    tip: FloatArray = field(init=False)
    folds: FloatArray = field(init=False)
    gaps: FloatArray = field(init=False)
    its: NDArray[np.int_] = field(init=False)
    done: NDArray[np.bool_] = field(init=False)

    def __post_init__(self) -> None:
        n_p = len(self.pressures)
        self.tip = np.full(n_p, np.nan)
        self.folds = np.full((n_p, self.n_folds), np.nan)
        self.gaps = np.full((n_p, self.n_folds), np.nan)
        self.its = np.zeros(n_p, dtype=int)
        self.done = np.zeros(n_p, dtype=bool)


@dataclass
class _Stop:
    status: str = STATUS_COMPLETE
    message: str = ""
    contact_pressure_pa: float | None = None
    contact_fold: int | None = None


def _state(mesh: FingerMesh, prob: _Problem) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(block rotations, fold angles, gaps) of the current state."""
    u = prob.displacement_mm
    rot = block_rotations_rad(mesh, u)
    return rot, fold_angles_rad(rot), gaps_m(mesh, u, rot)


def _contact(
    prev: tuple[float, FloatArray], now: tuple[float, FloatArray], limit_m: float
) -> tuple[float, int] | None:
    """(pressure, fold) where a gap first falls to ``limit_m``, interpolated; None if none."""
    (p0, g0), (p1, g1) = prev, now
    hit = np.flatnonzero(g1 <= limit_m)
    if not hit.size:
        return None
    t = np.clip((g0[hit] - limit_m) / np.maximum(g0[hit] - g1[hit], 1e-30), 0.0, 1.0)
    k = int(np.argmin(t))
    return float(p0 + t[k] * (p1 - p0)), int(hit[k]) + 1


def _increment(prob: _Problem, p_from: float, dp: float, opts: SolverOptions) -> float | None:
    """Reach p_from + dp, halving dp on failure up to max_cuts times; the dp taken or None.

    A failure is Newton's (NaN or too many iterations) or the linear solver's on a trial
    state that turned an element inside out (SuperLU raises RuntimeError on a NaN matrix);
    ``prob.last_error`` keeps the last one for the message.
    """
    errors = (prob.fem.NewtonConvergenceError, np.linalg.LinAlgError, RuntimeError, ValueError)
    ck = prob.checkpoint()
    for _ in range(opts.max_cuts + 1):
        try:
            with np.errstate(all="ignore"):
                prob.solve_at(p_from + dp)
        except errors as exc:
            prob.last_error = f"{type(exc).__name__}: {str(exc).strip().splitlines()[0]}"
            prob.restore(ck)
            dp /= 2.0
            continue
        return dp
    return None


def _march(
    prob: _Problem, mesh: FingerMesh, curve: _Curve, opts: SolverOptions
) -> tuple[float, _Stop]:
    """Step the pressure through every requested value; (last good pressure, why it stopped)."""
    p_done, step = 0.0, opts.max_step_pa
    prev = (0.0, _state(mesh, prob)[2])
    for i, target in enumerate(curve.pressures):
        its0 = prob.iterations
        while p_done < target:
            dp = _increment(prob, p_done, min(step, target - p_done), opts)
            curve.its[i] = prob.iterations - its0
            if dp is None:
                msg = (
                    f"Newton did not converge above {p_done:.6g} Pa (last converged) on the way "
                    f"to {target:.6g} Pa after {opts.max_cuts} step cuts ({prob.last_error})"
                )
                return p_done, _Stop(STATUS_NOT_CONVERGED, msg)
            p_done += dp
            step = min(opts.max_step_pa, dp * STEP_GROWTH)
            gaps = _state(mesh, prob)[2]
            hit = (
                _contact(prev, (p_done, gaps), opts.contact_gap_m) if opts.stop_at_contact else None
            )
            if hit is not None:
                msg = (
                    f"fold {hit[1]}'s walls touch at about {hit[0]:.6g} Pa (interpolated; "
                    f"self-contact is only detected), so the solve stopped; "
                    f"last contact-free pressure {prev[0]:.6g} Pa"
                )
                return prev[0], _Stop(STATUS_CONTACT, msg, hit[0], hit[1])
            prev = (p_done, gaps)
        rot, folds, gaps = _state(mesh, prob)
        curve.tip[i], curve.folds[i], curve.gaps[i], curve.done[i] = rot[-1], folds, gaps, True
    return p_done, _Stop(message=f"reached every pressure up to {p_done:.6g} Pa")


def solve_bending(
    geometry: FingerGeometry,
    pressures_pa: Sequence[float] | FloatArray,
    locked_folds: int = 0,
    *,
    mesh: MeshOptions | TetMeshOptions | None = None,
    material: MooneyRivlin = NINJAFLEX,
    options: SolverOptions | None = None,
) -> FEResult:
    """Bend the FE finger through increasing ``pressures_pa`` with ``locked_folds`` locked.

    Returns every figure per pressure; check ``status``/``converged`` (or call
    ``result.check()``): a solve that stops early (Newton failure, wall contact) says at
    which pressure, and the pressures it did not reach are NaN.
    """
    if not isinstance(geometry, FingerGeometry):
        raise TypeError(f"geometry = {geometry!r} must be a vel_gripper_model.FingerGeometry")
    if not isinstance(material, MooneyRivlin):
        raise TypeError(f"material = {material!r} must be a vel_gripper_model.MooneyRivlin")
    p = check_pressures(pressures_pa)
    locked = check_locked_folds(geometry, locked_folds)
    mesh_opts = mesh if mesh is not None else MeshOptions()
    if not isinstance(mesh_opts, MeshOptions | TetMeshOptions):
        raise TypeError(f"mesh = {mesh!r} must be a MeshOptions or a TetMeshOptions")
    opts = options if options is not None else SolverOptions()
    t0, c0 = time.perf_counter(), time.process_time()
    if isinstance(mesh_opts, TetMeshOptions):
        fm = finger_tet_mesh(geometry, mesh_opts)
    else:
        fm = finger_mesh(geometry, mesh_opts)
    prob = _Problem(fm, locked, material, opts)
    curve = _Curve(p, geometry.n_folds)
    last, stop = _march(prob, fm, curve, opts)
    return FEResult(
        geometry=geometry,
        mesh=mesh_opts,
        locked_folds=locked,
        pressures_pa=p,
        tip_angle_rad=curve.tip,
        fold_angles_rad=curve.folds,
        min_gap_m=curve.gaps,
        converged=curve.done,
        newton_iterations=curve.its,
        dofs=fm.dofs,
        wall_s=time.perf_counter() - t0,
        last_converged_pressure_pa=last,
        status=stop.status,
        message=stop.message,
        contact_pressure_pa=stop.contact_pressure_pa,
        contact_fold=stop.contact_fold,
        options=opts,
        cpu_s=time.process_time() - c0,
        linear_solver=prob.solver_name,
    )
