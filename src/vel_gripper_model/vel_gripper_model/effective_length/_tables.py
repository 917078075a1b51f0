"""The shape tables of one model (:class:`EffectiveLengthTables`, cached by
:func:`tables_for`): the face per lock count and fold angle, the touch angle bracketed on
them and the escape path in PATH_COARSE + PATH_FINE steps."""

from __future__ import annotations

import math
import weakref

import numpy as np

from ..bending import FingerModel
from ._common import (
    COARSE_STRIDE,
    FINE_STEPS,
    PATH_COARSE,
    PATH_FINE,
    Candidate,
    FloatArray,
    IntArray,
)
from ._geometry import _Outline, _pull_resistance, _PullContact, _Segments


# -- the tables ---------------------------------------------------------------------------
class EffectiveLengthTables:
    """What every choice for one model reuses: the face shapes per lock count and angle.

    Built once per model by :func:`tables_for` (0.015-0.1 s measured), then cached. Shapes are
    :meth:`FingerModel.centerline` for a given fold angle rather than a given pressure.
    """

    def __init__(self, model: FingerModel) -> None:
        g = model.geometry
        self.model = model
        self.n_folds = g.n_folds
        self.locks: IntArray = np.arange(g.n_folds)  # 0..n-1: at least one fold bends
        self.free = g.n_folds - self.locks
        lengths = np.full(g.n_folds + 1, g.fold_pitch)
        lengths[0], lengths[-1] = g.base_length, g.tip_length
        self.seg_len = lengths
        self.inv_len2: FloatArray = lengths**-2
        # Joint j (1..n; 0 is the base, which never turns) is free when j > locked.
        joints = np.arange(g.n_folds + 1)
        self.free_mask = (joints[None, :] > self.locks[:, None]).astype(float)
        self.proximal_joint = self.locks + 1  # index into [base, fold_1..n, tip]
        self.blocked_moment_per_pa = g.A * g.d  # eq 8: P A d, per pascal (m^3)
        self.wall_moment_per_rate = g.V_tt / model.kinematic_ratio  # eq 18: V_tt W'(l) / k
        phi_top = float(model.fold_angle(model.domain.max_pressure_pa))
        self.phi_grid: FloatArray = np.linspace(0.0, phi_top, FINE_STEPS + 1)
        grid = np.broadcast_to(self.phi_grid, (self.locks.size, FINE_STEPS + 1))
        self.table = _Segments.of(self.shapes(grid), self.inv_len2)  # (K, FINE_STEPS + 1, S)
        self._phi_cap: dict[float, float] = {}

    def shapes(self, phi: FloatArray, rows: IntArray | None = None) -> FloatArray:
        """Face polylines [base, fold_1..n, tip] (K, ..., V, 2) for fold angles phi (K, ...),
        K the lock counts ``rows`` (default: every one)."""
        mask = self.free_mask if rows is None else self.free_mask[rows]
        turns = phi[..., None] * mask.reshape((mask.shape[0],) + (1,) * (phi.ndim - 1) + (-1,))
        heading = np.cumsum(turns, axis=-1)
        steps = self.seg_len[:, None] * np.stack((np.cos(heading), np.sin(heading)), axis=-1)
        pts = np.cumsum(steps, axis=-2)
        zero = np.zeros((*pts.shape[:-2], 1, 2))
        out: FloatArray = np.concatenate((zero, pts), axis=-2)
        return out

    def phi_at(self, pressure_pa: float) -> float:
        """phi(P) of one free fold (rad), memoised per pressure (a cap repeats)."""
        phi = self._phi_cap.get(pressure_pa)
        if phi is None:
            phi = self._phi_cap[pressure_pa] = float(self.model.fold_angle(pressure_pa))
        return phi

    def first_contact(self, outline: _Outline, phi_cap: float) -> FloatArray:
        """phi_c per lock count (rad), NaN where the face does not touch by phi_cap."""
        phi_c = np.full(self.locks.size, np.nan)
        # Only the coarse angles up to the first one past the cap can matter.
        step = self.phi_grid[1] * COARSE_STRIDE
        n_coarse = min(math.ceil(phi_cap / step) + 1, FINE_STEPS // COARSE_STRIDE) + 1
        coarse = np.arange(n_coarse) * COARSE_STRIDE  # their fine indices
        first = np.full(self.locks.size, -1)  # the first coarse angle that touches
        active = np.arange(self.locks.size)
        # A chunk of angles at a time; a lock count that has touched is done.
        for start in range(0, n_coarse, outline.coarse_chunk):
            cols = coarse[start : start + outline.coarse_chunk]
            hit = outline.gap(self.table.take((active[:, None], cols[None, :]))) <= 0.0
            found = hit.any(axis=1)
            first[active[found]] = start + hit[found].argmax(axis=1)
            active = active[~found]
            if not active.size:
                break
        rows = np.flatnonzero(first > 0)  # 0 would touch while straight: validation refuses
        if not rows.size:
            return phi_c
        idx = ((first[rows] - 1) * COARSE_STRIDE)[:, None] + np.arange(COARSE_STRIDE + 1)
        gap_f = outline.gap(self.table.take((rows[:, None], idx)))
        i = (gap_f <= 0.0).argmax(axis=1)  # >= 1, since the bracket starts clear
        r = np.arange(rows.size)
        g0, g1 = gap_f[r, i - 1], gap_f[r, i]
        p0, p1 = self.phi_grid[idx[r, i - 1]], self.phi_grid[idx[r, i]]
        phi_c[rows] = p0 + (p1 - p0) * g0 / (g0 - g1)  # linear in the last fine step
        phi_c[phi_c > phi_cap] = np.nan
        return phi_c

    def evaluate(
        self, outline: _Outline, phi_cap: float, cap_pa: float, tolerance_m: float, friction: float
    ) -> list[Candidate]:
        """Every lock count's reach and criteria for one outline in one finger's frame."""
        phi_c = self.first_contact(outline, phi_cap)
        reached = np.isfinite(phi_c)
        rows = np.flatnonzero(reached)
        nan = np.full(self.locks.size, np.nan)
        squeeze, hold, length = (np.zeros(self.locks.size) for _ in range(3))
        lever, p_c, theta = nan.copy(), nan.copy(), nan.copy()
        if rows.size:
            pts = self.shapes(np.where(reached, phi_c, 0.0))[rows]
            seg = _Segments.of(pts, self.inv_len2)
            q, n, s = outline.contact(seg)
            rel = q - pts[np.arange(rows.size), self.proximal_joint[rows]]
            lever[rows] = np.abs(rel[:, 0] * n[:, 1] - rel[:, 1] * n[:, 0])
            # FingerModel.fold_moment (eqs 8, 18) and pressure_for_angle (eqs 10, 16-19)
            # share W'(l) at l = 1 + phi_c / k: one evaluation gives both, without their
            # per-call validation (phi_c is in the domain by construction).
            rate = self.model.energy.rate(1.0 + phi_c[rows] / self.model.kinematic_ratio)
            moment = self._moment(cap_pa, rate)
            squeeze[rows] = np.maximum(moment, 0.0) / lever[rows]
            p_c[rows] = rate / self.model.load_per_pa
            length[rows] = outline.contact_length(seg, tolerance_m)
            touch = _PullContact(np.zeros(rows.size), q[:, 0], q[:, 1], n[:, 0], n[:, 1], s)
            held, angle = _pull_resistance(touch, pts, self.proximal_joint[rows], moment, friction)
            path, path_angle = self.escape(outline, rows, phi_c[rows], cap_pa, friction)
            first = 2.0 * held >= path
            hold[rows] = np.where(first, 2.0 * held, path)
            theta[rows] = np.where(first, angle, path_angle)
        cols = zip(
            self.locks.tolist(), self.free.tolist(), reached.tolist(), [cap_pa] * reached.size,
            phi_c.tolist(), p_c.tolist(), lever.tolist(), hold.tolist(), length.tolist(),
            squeeze.tolist(), theta.tolist(), strict=True,
        )  # fmt: skip
        return [Candidate(*c) for c in cols]

    def _moment(self, pressure_pa: float | FloatArray, rate: FloatArray) -> FloatArray:
        """M(P, phi) = P A d - V_tt W'(l) / k (eqs 8, 18), from W'(l) at l = 1 + phi / k."""
        out: FloatArray = (
            pressure_pa * self.blocked_moment_per_pa - self.wall_moment_per_rate * rate
        )
        return out

    def escape(
        self, outline: _Outline, rows: IntArray, phi_c: FloatArray, cap_pa: float, friction: float
    ) -> tuple[FloatArray, FloatArray]:
        """The escape path of the lock counts ``rows``: its peak pull (N, two fingers), theta.

        The free folds open from phi_c to straight, phi = s phi_c, in PATH_COARSE steps of
        s, then PATH_FINE steps across the coarse peak's neighbouring intervals.
        """
        coarse = np.linspace(1.0, 0.0, PATH_COARSE + 1)[:-1]
        pull, theta = self._path(outline, rows, phi_c[:, None] * coarse, cap_pa, friction)
        top = np.argmax(pull, axis=1)
        hi = coarse[np.maximum(top - 1, 0)]
        lo = coarse[np.minimum(top + 1, PATH_COARSE - 1)]
        fine = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, PATH_FINE + 1)
        pull_f, theta_f = self._path(outline, rows, phi_c[:, None] * fine, cap_pa, friction)
        both = np.concatenate((pull, pull_f), axis=1)
        best = np.argmax(both, axis=1)
        r = np.arange(rows.size)
        return 2.0 * both[r, best], np.concatenate((theta, theta_f), axis=1)[r, best]

    def _path(
        self, outline: _Outline, rows: IntArray, phi: FloatArray, cap_pa: float, friction: float
    ) -> tuple[FloatArray, FloatArray]:
        """One finger's pull resistance (N) and theta at fold angles phi (R, S) of ``rows``."""
        pts = self.shapes(phi, rows)
        contact = outline.pull_contact(_Segments.of(pts, self.inv_len2), pts)
        rate = self.model.energy.rate(1.0 + phi / self.model.kinematic_ratio)
        first_free = np.broadcast_to(self.proximal_joint[rows][:, None], phi.shape)
        return _pull_resistance(contact, pts, first_free, self._moment(cap_pa, rate), friction)


_TABLES: weakref.WeakKeyDictionary[FingerModel, EffectiveLengthTables] = weakref.WeakKeyDictionary()


def tables_for(model: FingerModel) -> EffectiveLengthTables:
    """The cached tables of ``model``; call it at start-up so the first choice is fast."""
    tables = _TABLES.get(model)
    if tables is None:
        tables = _TABLES[model] = EffectiveLengthTables(model)
    return tables
