"""How finely to resolve a scene: segments per fold, time step, solver iterations.

"Model no more than a scene needs". The rule, derived here and measured in
``benchmarks/sim.py``:

* **Segments per fold.** A fold concentrates its bending in one place, so in
  free bending one rigid segment per fold reproduces the model's fold angles
  exactly: ``segments_per_fold = 1``. Against an object of radius of curvature
  ``r`` a chain of chords of length ``L`` leaves a gap (sagitta) ``L^2/(8 r)``;
  keeping it below ``gap_tol_m`` needs ``L <= sqrt(8 r gap_tol_m)``, so
  ``segments_per_fold = ceil(pitch / sqrt(8 r gap_tol_m))``, capped at
  :data:`MAX_SEGMENTS_PER_FOLD`. Flat faces and corners need one.
* **Time step.** pymunk integrates a joint spring explicitly and the
  velocity damping implicitly (exact exponential decay). With
  mass-proportional damping of rate ``alpha = 2 zeta_1 omega_1`` mode ``i``
  has damping ratio ``zeta_i = zeta_1 omega_1 / omega_i``, and symplectic Euler
  with implicit damping is stable while
  ``omega_i dt < 2 zeta_i + 2 sqrt(zeta_i^2 + 1)`` (about 2 for the stiff
  high modes). The modes come
  from the linearised chain (:func:`chain_modes`); ``dt`` is
  :data:`DT_SAFETY` times the smallest bound, and at most
  ``DT_ACCURACY / omega_1`` so the first bending mode is resolved, and at most
  :data:`MAX_DT_S`.
* **Inertia scale (quasi-static mass scaling).** The finger never sees a
  faster input than the pressure regulator delivers: a first-order lag of
  :data:`INPUT_TAU_S` (0.15 s, the default lag of the driver's mock regulator). A chain
  whose first bending mode sits well above that bandwidth follows its input
  quasi-statically, so its stiff high modes (which alone set the explicit
  step) carry no information and can be slowed down, as Abaqus/Explicit does
  with mass scaling. Only the segments' *rotational* inertia is scaled: their
  mass, hence gravity, weight and every static force, stays physical. In a
  scene without an object and with the automatic resolution,
  :func:`quasi_static_inertia_scale` picks the largest scale of
  :data:`QS_SCALES` whose first mode stays at least :data:`QS_MODE_RATIO`
  times the input corner ``1/tau`` and whose predicted trajectory error
  (:func:`predicted_trajectory_error_pct`: RMS difference of the first-mode
  response to a regulator-filtered 0 -> 130 -> 50 kPa protocol from the
  physical chain's, in % of its peak) is at most :data:`QS_ERROR_MARGIN`
  times :data:`QS_TRAJECTORY_TARGET_PCT`. With an object the scale is 1:
  contact and impact dynamics are not quasi-static.
* **Solver iterations.** Pivot joints alone converge in few iterations; stacked
  contacts need more: :data:`FREE_ITERATIONS` (5) without an object,
  :data:`CONTACT_ITERATIONS` with one.

This module imports no ROS and no pymunk.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.signal

from vel_gripper_sim.fold_law import FingerDims, FoldLaw

MAX_SEGMENTS_PER_FOLD = 4
#: Allowed gap between a straight segment and a curved object (m).
GAP_TOL_M = 0.5e-3
#: Fraction of the stability bound used as the time step.
DT_SAFETY = 0.6
#: omega_1 * dt at most this, so the first bending mode is well resolved.
DT_ACCURACY = 0.1
#: Largest time step (s), whatever the stability bound allows: contacts need at
#: least 500 Hz to stay resolved (the state topics run at 100 Hz, far coarser).
MAX_DT_S = 2e-3
#: Without an object the solver only holds pivots (and finger-on-finger
#: contact): 5 iterations keep them within 0.04 mm (1 mm is a blow-up).
FREE_ITERATIONS = 5
#: Time constant of the pressure regulator the finger is driven through (s): the
#: sim's assumption about its input bandwidth, equal to the default lag of the
#: driver's mock regulator. The sim may not import the driver; the README says
#: why this stays a sim constant.
INPUT_TAU_S = 0.15
#: The scaled first bending mode must stay this many times above ``1/tau``.
QS_MODE_RATIO = 10.0
#: Trajectory error allowed for mass scaling (RMS, % of peak) ...
QS_TRAJECTORY_TARGET_PCT = 1.0
#: ... of which the single-mode prediction may use this fraction (margin for
#: the higher modes and the integration error, measured in benchmarks/sim.py).
QS_ERROR_MARGIN = 0.5
#: Candidate inertia scales.
QS_SCALES = (1.0, 2.0, 4.0, 8.0, 16.0, 24.0, 32.0, 48.0, 64.0)
#: The protocol of the prediction: (pressure fraction of the maximum, hold s).
QS_PROTOCOL = ((1.0, 1.3), (50.0 / 130.0, 1.3))
CONTACT_ITERATIONS = 20
#: Adaptive contact fidelity (``choose_contact_fidelity``): while a free object moves
#: (falls, strikes, slips), the step is this fraction of the physical chain's step and
#: the solver runs DYNAMIC_ITERATIONS; a third measured against a half and a quarter
#: on every contact scene (package README, "Adaptive contact fidelity").
DYNAMIC_DT_FRACTION = 1.0 / 3.0
DYNAMIC_ITERATIONS = 30
DYNAMIC_INERTIA_SCALE = 1.0
#: ... and while an external force (a pull) acts on the free object, this fraction and
#: LOADED_ITERATIONS: a pulled object's contacts slip, and slipping contact converges with
#: the step, not the iterations (the pull-out ramp: 1.23 % at a third and 30 iterations,
#: 0.79 % loaded; package README, "Adaptive contact fidelity").
LOADED_DT_FRACTION = 1.0 / 4.0
LOADED_ITERATIONS = 20
#: Damping ratio of the first bending mode (NinjaFlex is strongly viscoelastic).
DEFAULT_DAMPING_RATIO = 0.7


@dataclass(frozen=True)
class Resolution:
    """Discretisation of a scene.

    segments_per_fold: rigid segments (joints) per fold; dt_s: time step (s);
    iterations: pymunk solver iterations.
    """

    segments_per_fold: int = 1
    dt_s: float = 1e-3
    iterations: int = FREE_ITERATIONS

    def __post_init__(self) -> None:
        if not 1 <= self.segments_per_fold <= MAX_SEGMENTS_PER_FOLD:
            raise ValueError(
                f"segments_per_fold = {self.segments_per_fold} must be in "
                f"[1, {MAX_SEGMENTS_PER_FOLD}]"
            )
        if not (math.isfinite(self.dt_s) and 0.0 < self.dt_s <= 0.01):
            raise ValueError(f"dt_s = {self.dt_s!r} s must be in (0, 0.01] s")
        if not 1 <= self.iterations <= 200:
            raise ValueError(f"iterations = {self.iterations} must be in [1, 200]")


@dataclass(frozen=True)
class ChainLayout:
    """One finger chain: joint arc positions and segment lengths along the finger (m)."""

    joint_s_m: np.ndarray  # arc position of every joint, proximal first
    segment_lengths_m: np.ndarray  # length of the body distal to each joint
    segments_per_fold: int


def chain_layout(dims: FingerDims, segments_per_fold: int) -> ChainLayout:
    """Place ``segments_per_fold`` joints evenly across each fold's pitch.

    Fold ``i`` sits at ``s_i = base_length + i pitch``; its joints at
    ``s_i + (j - (k-1)/2) pitch/k``, so ``k = 1`` puts one joint on the fold.
    """
    k = segments_per_fold
    pitch = dims.fold_pitch_m
    offsets = (np.arange(k) - (k - 1) / 2.0) * pitch / k
    folds = dims.base_length_m + pitch * np.arange(dims.n_folds)
    joint_s = (folds[:, None] + offsets[None, :]).ravel()
    if joint_s[0] <= 0.0 or joint_s[-1] >= dims.length_m:
        raise ValueError(
            f"segments_per_fold = {k}: the joints of the first or last fold would leave "
            f"the finger (base {dims.base_length_m} m, tip {dims.tip_length_m} m)"
        )
    ends = np.append(joint_s[1:], dims.length_m)
    return ChainLayout(joint_s_m=joint_s, segment_lengths_m=ends - joint_s, segments_per_fold=k)


def segment_inertia(
    dims: FingerDims, length_m: np.ndarray, inertia_scale: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Mass (kg) and moment about the centre of mass (kg m^2) of box segments.

    ``inertia_scale`` multiplies the moment only (rotational inertia
    augmentation, see the package README); 1 is the physical finger.
    """
    mass = dims.mass_per_length_kg_m * length_m
    moment = inertia_scale * mass * (length_m**2 + dims.height_m**2) / 12.0
    return mass, moment


def chain_modes(
    dims: FingerDims,
    layout: ChainLayout,
    joint_stiffness: np.ndarray,
    inertia_scale: float = 1.0,
) -> np.ndarray:
    """Natural frequencies (rad/s, ascending) of the straight chain on joint springs.

    The mass matrix is built in joint coordinates from each segment's Jacobian;
    segments hang on their inner (strain-limiting) edge, so the centre of mass
    sits ``H_1/2`` off the joint line.
    """
    s = layout.joint_s_m
    lengths = layout.segment_lengths_m
    mass, moment = segment_inertia(dims, lengths, inertia_scale)
    n = len(s)
    com_x = s + lengths / 2.0
    com_y = -dims.height_m / 2.0
    m_mat = np.zeros((n, n))
    for b in range(n):
        # d(com_b)/dq_j for every joint j <= b: perpendicular of (com_b - p_j).
        jac = np.zeros((n, 2))
        jac[: b + 1, 0] = -com_y
        jac[: b + 1, 1] = com_x[b] - s[: b + 1]
        rot = np.zeros(n)
        rot[: b + 1] = 1.0
        m_mat += mass[b] * jac @ jac.T + moment[b] * np.outer(rot, rot)
    omega2 = scipy.linalg.eigh(np.diag(joint_stiffness), m_mat, eigvals_only=True)
    return np.sqrt(np.clip(omega2, 0.0, None))


def stable_dt_s(omega: np.ndarray, damping_ratio: float) -> float:
    """Largest stable step (s): explicit springs, implicit mass-proportional damping."""
    zeta = damping_ratio * omega[0] / omega
    return float(np.min((2.0 * zeta + 2.0 * np.sqrt(zeta**2 + 1.0)) / omega))


def max_joint_stiffness(law: FoldLaw, segments_per_fold: int) -> float:
    """Largest joint stiffness (N m/rad): k joints in series share one fold's angle."""
    return segments_per_fold * law.max_stiffness()


def segments_for_curvature(dims: FingerDims, radius_m: float, gap_tol_m: float = GAP_TOL_M) -> int:
    """Segments per fold so chords on a radius ``radius_m`` leave a gap below ``gap_tol_m``."""
    if not math.isfinite(radius_m):
        return 1
    chord_m = math.sqrt(8.0 * radius_m * gap_tol_m)
    return int(min(MAX_SEGMENTS_PER_FOLD, max(1, math.ceil(dims.fold_pitch_m / chord_m))))


def choose_resolution(
    law: FoldLaw,
    dims: FingerDims,
    object_radius_m: float | None,
    damping_ratio: float = DEFAULT_DAMPING_RATIO,
    gap_tol_m: float = GAP_TOL_M,
    inertia_scale: float = 1.0,
) -> Resolution:
    """Apply the rule in the module docstring.

    object_radius_m: the object's smallest radius of curvature (m), ``inf``
    for flat faces, None for free bending.
    """
    k = 1 if object_radius_m is None else segments_for_curvature(dims, object_radius_m, gap_tol_m)
    layout = chain_layout(dims, k)
    stiff = np.full(len(layout.joint_s_m), max_joint_stiffness(law, k))
    omega = chain_modes(dims, layout, stiff, inertia_scale)
    dt = min(DT_SAFETY * stable_dt_s(omega, damping_ratio), DT_ACCURACY / omega[0], MAX_DT_S)
    iterations = FREE_ITERATIONS if object_radius_m is None else CONTACT_ITERATIONS
    return Resolution(segments_per_fold=k, dt_s=float(dt), iterations=iterations)


@dataclass(frozen=True)
class ContactFidelity:
    """The adaptive rule's choice for a scene with an object (package README,
    "Adaptive contact fidelity"): the base ``Resolution`` is the quasi-static one.

    quasi_static_scale: rotational-inertia scale while no free object moves (the
    object absent, on its support, relaxing or at rest); dynamic_substeps: the base
    step is split this many times, at physical inertia, while a free object moves;
    dynamic_iterations: solver iterations then; loaded_substeps, loaded_iterations: the
    same while an external force acts on the free object; expected_*: the measured
    worst case of the contact scenes against the fine reference (``benchmarks/sim.py``).
    """

    quasi_static_scale: float
    dynamic_scale: float
    dynamic_substeps: int
    dynamic_iterations: int
    loaded_substeps: int
    loaded_iterations: int
    expected_force_error_pct: float
    expected_position_error_mm: float


#: Worst errors of the adaptive rule over the contact scenes of benchmarks/sim.py
#: (five grasp plans held under gravity, the pull-out ramp), against the fine
#: reference of the same run, rounded up to the goal: the ramp's force (0.79 %; 1.23 %
#: before a pulled object ran loaded) and the knife's position (0.25 mm).
EXPECTED_FORCE_ERROR_PCT = 1.0
EXPECTED_POSITION_ERROR_MM = 0.3


def choose_contact_fidelity(
    law: FoldLaw,
    dims: FingerDims,
    object_radius_m: float,
    damping_ratio: float = DEFAULT_DAMPING_RATIO,
) -> tuple[Resolution, ContactFidelity]:
    """The base resolution (quasi-static inertia) and the adaptive rule for an object scene."""
    scale = quasi_static_inertia_scale(law, dims, damping_ratio)
    base = choose_resolution(law, dims, object_radius_m, damping_ratio, inertia_scale=scale)
    physical = choose_resolution(
        law, dims, object_radius_m, damping_ratio, inertia_scale=DYNAMIC_INERTIA_SCALE
    )

    def substeps(fraction: float) -> int:
        return math.ceil(base.dt_s / (fraction * physical.dt_s) - 1e-9)

    return base, ContactFidelity(
        quasi_static_scale=scale,
        dynamic_scale=DYNAMIC_INERTIA_SCALE,
        dynamic_substeps=substeps(DYNAMIC_DT_FRACTION),
        dynamic_iterations=DYNAMIC_ITERATIONS,
        loaded_substeps=substeps(LOADED_DT_FRACTION),
        loaded_iterations=LOADED_ITERATIONS,
        expected_force_error_pct=EXPECTED_FORCE_ERROR_PCT,
        expected_position_error_mm=EXPECTED_POSITION_ERROR_MM,
    )


def first_mode_rad_s(
    law: FoldLaw, dims: FingerDims, segments_per_fold: int = 1, inertia_scale: float = 1.0
) -> float:
    """First bending mode (rad/s) of the straight chain at the softest fold stiffness."""
    layout = chain_layout(dims, segments_per_fold)
    k_min = segments_per_fold * float(law.stiffness(0.0))
    return float(chain_modes(dims, layout, np.full(len(layout.joint_s_m), k_min), inertia_scale)[0])


@functools.lru_cache(maxsize=256)
def predicted_trajectory_error_pct(
    omega_physical: float,
    omega_scaled: float,
    damping_ratio: float = DEFAULT_DAMPING_RATIO,
    input_tau_s: float = INPUT_TAU_S,
) -> float:
    """RMS difference (% of peak) of two first-mode responses to the regulated protocol.

    Each is ``omega^2 / ((tau s + 1)(s^2 + 2 zeta omega s + omega^2))`` driven by
    the :data:`QS_PROTOCOL` steps: the finger's first bending mode behind the
    regulator's lag, physical against scaled.
    """
    h = 1e-3
    t = np.arange(0.0, sum(hold for _, hold in QS_PROTOCOL), h)
    u = np.zeros_like(t)
    t0 = 0.0
    for level, hold in QS_PROTOCOL:
        u[t >= t0] = level
        t0 += hold

    def response(omega: float) -> np.ndarray:
        den = np.polymul([input_tau_s, 1.0], [1.0, 2.0 * damping_ratio * omega, omega**2])
        return scipy.signal.lsim((np.array([omega**2]), den), u, t)[1]

    ref = response(omega_physical)
    err = response(omega_scaled) - ref
    return float(100.0 * np.sqrt(np.mean(err**2)) / np.max(np.abs(ref)))


def quasi_static_inertia_scale(
    law: FoldLaw,
    dims: FingerDims,
    damping_ratio: float = DEFAULT_DAMPING_RATIO,
    input_tau_s: float = INPUT_TAU_S,
) -> float:
    """The largest scale of :data:`QS_SCALES` the quasi-static rule allows (module docstring)."""
    omega_1 = first_mode_rad_s(law, dims)
    omegas = tuple(first_mode_rad_s(law, dims, 1, s) for s in QS_SCALES)
    return _largest_quasi_static_scale(omega_1, omegas, damping_ratio, input_tau_s)


@functools.lru_cache(maxsize=64)
def _largest_quasi_static_scale(
    omega_1: float, omegas: tuple[float, ...], damping_ratio: float, input_tau_s: float
) -> float:
    best = 1.0
    for scale, omega_s in zip(QS_SCALES, omegas, strict=True):
        if omega_s * input_tau_s < QS_MODE_RATIO:
            break
        predicted = predicted_trajectory_error_pct(omega_1, omega_s, damping_ratio, input_tau_s)
        if predicted > QS_ERROR_MARGIN * QS_TRAJECTORY_TARGET_PCT:
            break
        best = scale
    return best
