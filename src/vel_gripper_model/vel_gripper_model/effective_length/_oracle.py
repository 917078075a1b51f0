"""The brute-force reference (the test oracle): every lock count x a pressure grid, one
:meth:`FingerModel.centerline` per point and per escape-path step."""

from __future__ import annotations

import math
from typing import Final

import numpy as np

from ..bending import FingerModel
from ._common import Candidate, FloatArray
from ._geometry import _Outline, _pull_resistance, _PullContact, _Segments

# -- the brute-force reference -----------------------------------------------------------
#: Pressure step of the brute-force reference (Pa): the "fine pressure grid".
BRUTE_FORCE_STEP_PA: Final = 500.0
#: Bisections of the touch pressure within its grid step: 500 Pa / 2^30, below 1 uPa.
BRUTE_FORCE_BISECTIONS: Final = 30
#: Uniform steps of the reference's escape path (s from 1 to 0), one solve each.
BRUTE_FORCE_PATH_STEPS: Final = 512


def _refine_touch(
    model: FingerModel,
    outline: _Outline,
    locked: int,
    inv_len2: FloatArray,
    pressures: FloatArray,
    first: int,
) -> tuple[float, FloatArray, _Segments]:
    """Bisect the touch pressure between the last clear grid pressure and the first touching
    one, so that the reference's contact shape is exact, not up to a step too far."""
    lo = float(pressures[first - 1]) if first > 0 else 0.0
    hi = float(pressures[first])
    for _ in range(BRUTE_FORCE_BISECTIONS):
        mid = 0.5 * (lo + hi)
        seg = _Segments.of(model.centerline(mid, locked)[None], inv_len2)
        lo, hi = (mid, hi) if outline.gap(seg)[0] > 0.0 else (lo, mid)
    pts = model.centerline(hi, locked)
    return hi, pts, _Segments.of(pts[None], inv_len2)


def _brute_evaluate(
    model: FingerModel,
    outline: _Outline,
    cap_pa: float,
    tolerance_m: float,
    friction: float,
    step_pa: float,
) -> list[Candidate]:
    """Every lock count x every pressure of a grid, through the model's public maps only.

    At each grid pressure the free shape is :meth:`FingerModel.centerline` (a solve per
    pressure). The first pressure whose shape touches the object brackets the contact
    pressure, which bisection then pins down. The escape path is BRUTE_FORCE_PATH_STEPS
    shapes, each ``centerline`` at the pressure that bends the free folds to s phi_c
    (:meth:`FingerModel.pressure_for_angle`). The criteria are evaluated at every grid
    pressure from the touch up to the cap, with :meth:`FingerModel.fold_moment`. It uses
    the same geometry primitives as the tables, but none of their search.
    """
    g = model.geometry
    lengths = np.full(g.n_folds + 1, g.fold_pitch)
    lengths[0], lengths[-1] = g.base_length, g.tip_length
    inv_len2 = lengths**-2
    pressures = np.append(np.arange(step_pa, cap_pa, step_pa), cap_pa)
    path = np.linspace(1.0, 0.0, BRUTE_FORCE_PATH_STEPS + 1)[:-1]
    out = []
    for k in range(g.n_folds):
        n_free = g.n_folds - k
        shapes = [model.centerline(float(p), k) for p in pressures]
        segs = [_Segments.of(pts[None], inv_len2) for pts in shapes]
        touch = np.array([outline.gap(seg)[0] <= 0.0 for seg in segs])
        if not touch.any():
            nan = math.nan
            out.append(Candidate(k, n_free, False, nan, nan, nan, nan, 0.0, 0.0))
            continue
        i = int(touch.argmax())
        p_c, pts, seg = _refine_touch(model, outline, k, inv_len2, pressures, i)
        phi_c = float(model.fold_angle(p_c))
        q, n, s_c = outline.contact(seg)
        rel = q[0] - pts[k + 1]
        lever = abs(rel[0] * n[0, 1] - rel[1] * n[0, 0])
        reached = pressures[i:]
        moment_c = np.asarray(model.fold_moment(reached, phi_c))
        squeeze = np.maximum(moment_c, 0.0) / lever
        at_touch = _PullContact(np.zeros(1), q[:, 0], q[:, 1], n[:, 0], n[:, 1], s_c)
        held, angle = _pull_resistance(at_touch, pts[None], np.array([k + 1]), moment_c, friction)
        p_path = [float(model.pressure_for_angle(n_free * s * phi_c, k)) for s in path]
        path_pts = np.stack([model.centerline(p, k) for p in p_path])
        phi_path = np.asarray(model.fold_angle(np.array(p_path)))
        contact = outline.pull_contact(_Segments.of(path_pts, inv_len2), path_pts)
        moment = np.asarray(model.fold_moment(reached[:, None], phi_path[None, :]))
        first_free = np.full(path.size, k + 1)
        pull, theta = _pull_resistance(contact, path_pts, first_free, moment, friction)
        # The touch contact is the path's first point (s = 1), the pull contacts the rest.
        pull = np.concatenate((held[:, None], pull), axis=1)
        theta = np.concatenate(
            (np.broadcast_to(angle, held.shape)[:, None], np.broadcast_to(theta, moment.shape)),
            axis=1,
        )
        hold = 2.0 * pull.max(axis=1)
        best = int(np.argmax(hold))
        length = float(outline.contact_length(seg, tolerance_m)[0])
        out.append(
            Candidate(
                k,
                n_free,
                True,
                float(reached[best]),
                phi_c,
                p_c,
                float(lever),
                float(hold[best]),
                length,
                float(squeeze[best]),
                float(theta[best, int(np.argmax(pull[best]))]),
            )
        )
    return out
