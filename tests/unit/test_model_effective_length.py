"""Automatic effective length: the choice, its reach and statics, and what it refuses."""

import itertools
import math
from dataclasses import astuple

import numpy as np
import pytest

from vel_gripper_model import (
    BEST_DEPTH,
    CONTACT_LENGTH,
    FingerModel,
    choose_effective_length,
)
from vel_gripper_model.effective_length import (
    DEFAULT_FRICTION,
    PALM_CLEARANCE_M,
    PLACEMENT_ERROR_M,
    TABLE_TOP_INSET_M,
    BruteForceSearch,
    brute_force_choice,
    tables_for,
)
from vel_gripper_model.effective_length._geometry import (
    _Circle,
    _Polygon,
    _pull_resistance,
    _PullContact,
    _Segments,
)

MODEL = FingerModel()
N = MODEL.geometry.n_folds
LENGTH_M = MODEL.geometry.length
CAP_PA = 130e3
CLEARANCE_M = 0.5e-3  # each side, as in the sim's pull-out (opening = D + 1 mm)
TIP_LOCKED = N - 3  # the paper's tip mode


def choose(diameter_m, cap_pa=CAP_PA, **kw):
    return choose_effective_length(
        MODEL,
        width_m=diameter_m,
        opening_m=diameter_m + 2 * CLEARANCE_M,
        max_pressure_pa=cap_pa,
        **kw,
    )


def circle_contour(diameter_m, n_points=180):
    """The table-top cylinder of choose() as outline points in the finger's frame."""
    depth = LENGTH_M - diameter_m / 2 - TABLE_TOP_INSET_M
    a = np.linspace(0.0, 2 * np.pi, n_points, endpoint=False)
    centre_y = diameter_m / 2 + CLEARANCE_M
    return np.column_stack(
        (depth + diameter_m / 2 * np.cos(a), centre_y + diameter_m / 2 * np.sin(a))
    )


# -- the choice --------------------------------------------------------------------------
@pytest.mark.parametrize("diameter_mm", [20, 25, 30])
def test_small_cylinders_lock_folds_and_hold_harder_than_full(diameter_mm):
    c = choose(diameter_mm / 1e3)
    full = c.candidates[0]
    assert c.locked_folds > 0
    assert c.free_folds == N - c.locked_folds
    assert full.reached
    # The lever argument (physics-review.md §2) predicts several times full's squeeze.
    assert c.hold_n > 2.0 * full.hold_n
    assert c.value == c.hold_n and c.unit == "N"
    assert f"{c.locked_folds} locked" in c.why


@pytest.mark.parametrize("diameter_mm", [60, 70, 80])
def test_large_cylinders_the_tip_cannot_reach_choose_fewer_locks(diameter_mm):
    c = choose(diameter_mm / 1e3)
    tip = c.candidates[TIP_LOCKED]
    assert not tip.reached and tip.hold_n == 0.0  # table-top: the equator is above the tip
    assert c.locked_folds < TIP_LOCKED
    assert c.candidates[c.locked_folds].reached
    assert c.hold_n >= c.candidates[0].hold_n  # never worse than full, by construction
    assert "do not reach" in c.why


@pytest.mark.parametrize("cap_kpa", [40, 70, 100, 130])
def test_the_pressure_and_the_contact_pressure_are_within_the_cap(cap_kpa):
    cap = cap_kpa * 1e3
    for diameter_mm in (20, 40, 60, 80):
        try:
            c = choose(diameter_mm / 1e3, cap)
        except ValueError:
            continue  # nothing reaches it at this cap (checked below)
        assert 0.0 < c.contact_pressure_pa <= c.pressure_pa <= cap
        for k in c.candidates:
            assert not k.reached or k.contact_pressure_pa <= cap


def test_the_choice_falls_with_size_one_step_at_a_time():
    # What is asserted: from 20 to 80 mm in 5 mm steps the locked count never rises, it
    # drops by at most one fold per step, and 80 mm locks fewer folds than 20 mm.
    for cap in (70e3, 100e3, CAP_PA):
        locked = [choose(d / 1e3, cap).locked_folds for d in range(20, 81, 5)]
        steps = np.diff(locked)
        assert np.all(steps <= 0), (cap, locked)
        assert np.all(steps >= -1), (cap, locked)
        assert locked[-1] < locked[0], (cap, locked)


def test_the_hold_rises_with_the_cap():
    holds = [choose(0.03, cap).hold_n for cap in (40e3, 70e3, 100e3, CAP_PA)]
    assert np.all(np.diff(holds) > 0.0)


# -- the statics and the reach it rests on ---------------------------------------------
def test_the_contact_pressure_bends_the_free_finger_onto_the_cylinder():
    d = 0.03
    c = choose(d, placement_error_m=0.0)  # the statics at the one placement checked here
    depth = LENGTH_M - d / 2 - TABLE_TOP_INSET_M
    centre = np.array([depth, d / 2 + CLEARANCE_M])
    for k in c.candidates:
        if not k.reached:
            continue

        def gap(p, k=k):
            pts = MODEL.centerline(p, k.locked_folds)
            dense = np.concatenate([np.linspace(a, b, 400) for a, b in itertools.pairwise(pts)])
            return np.min(np.hypot(*(dense - centre).T)) - d / 2

        assert abs(gap(k.contact_pressure_pa)) < 20e-6  # touching, within 20 um
        assert gap(0.98 * k.contact_pressure_pa) > 0.0  # clear just before
        assert k.contact_angle_rad == pytest.approx(
            MODEL.fold_angle(k.contact_pressure_pa), rel=1e-9
        )
        # The squeeze is the proximal free fold's net moment over the contact lever.
        moment = MODEL.fold_moment(CAP_PA, k.contact_angle_rad)
        assert k.squeeze_n == pytest.approx(moment / k.lever_m, rel=1e-9)
        assert 0.0 < k.lever_m <= LENGTH_M
        # The hold (two fingers) is at least the touch's friction-aware limit, which
        # for a lateral contact is 2 mu M / (a + mu b), a little below 2 mu x the squeeze.
        assert k.hold_n >= 2.0 * DEFAULT_FRICTION * k.squeeze_n * 0.9


@pytest.mark.parametrize("criterion", ["hold", CONTACT_LENGTH])
@pytest.mark.parametrize("diameter_mm", [20, 45, 80])
def test_the_tables_agree_with_the_brute_force_grid(diameter_mm, criterion):
    d = diameter_mm / 1e3
    kw = {"width_m": d, "opening_m": d + 2 * CLEARANCE_M, "max_pressure_pa": CAP_PA}
    fast = choose_effective_length(MODEL, criterion=criterion, **kw)
    slow = brute_force_choice(MODEL, criterion=criterion, pressure_step_pa=10e3, **kw)
    assert fast.locked_folds == slow.locked_folds
    assert fast.pressure_pa == slow.pressure_pa == CAP_PA
    assert fast.value == pytest.approx(slow.value, rel=1e-3)


def test_the_search_is_passed_in_and_the_brute_force_alias_is_that_search():
    kw = {"width_m": 0.03, "opening_m": 0.031, "max_pressure_pa": CAP_PA}
    by_search = choose_effective_length(MODEL, search=BruteForceSearch(20e3), **kw)
    assert by_search == brute_force_choice(MODEL, pressure_step_pa=20e3, **kw)
    with pytest.raises(ValueError, match=r"pressure_step_pa = 0 Pa must be finite and > 0"):
        BruteForceSearch(0)


# -- the pull-out statics ----------------------------------------------------------------
def _one_joint_contact(qx, qy, nx, ny):
    """A finger whose only free joint is at the origin (pts index 1), contact at q."""
    pts = np.array([[-0.01, 0.0], [0.0, 0.0], [0.03, 0.0]])
    c = _PullContact(*(np.array([v]) for v in (0.0, qx, qy, nx, ny)), np.array([1]))
    return c, pts


def test_a_lateral_contact_holds_by_friction_with_the_friction_aware_lever():
    # Normal across the pull (theta = 0): N (n + mu t) has the moment N (a + mu b) about
    # the joint, so the fold gives way at N = M / (a + mu b) and the pull is mu N.
    a, b, mu, m = 0.02, 0.002, 0.8, 0.25
    c, pts = _one_joint_contact(a, b, 0.0, 1.0)
    pull, theta = _pull_resistance(c, pts, np.array([1]), np.array([m]), mu)
    assert pull[0] == pytest.approx(mu * m / (a + mu * b), rel=1e-12)
    assert theta[0] == pytest.approx(0.0)
    zero, _ = _pull_resistance(c, pts, np.array([1]), np.array([m]), 0.0)
    assert zero[0] == 0.0  # frictionless, nothing opposes a pull along the face


def test_a_wedge_holds_m_sin_plus_mu_cos_over_the_arm_and_a_hook_interlocks():
    a, b, mu, m = 0.02, 0.001, 0.8, 0.25
    th = math.radians(30.0)
    c, pts = _one_joint_contact(a, b, -math.sin(th), math.cos(th))
    pull, theta = _pull_resistance(c, pts, np.array([1]), np.array([m]), mu)
    fac = math.sin(th) + mu * math.cos(th)
    arm = a * (math.cos(th) - mu * math.sin(th)) + b * fac
    assert pull[0] == pytest.approx(m * fac / arm, rel=1e-12)
    assert theta[0] == pytest.approx(th)
    # Beyond the friction cone's edge (tan theta > 1 / mu) with the contact on the joint's
    # line, the reaction closes the fold: an interlock, which no fold moment releases.
    th = math.radians(80.0)
    c, pts = _one_joint_contact(a, 0.0, -math.sin(th), math.cos(th))
    pull, _ = _pull_resistance(c, pts, np.array([1]), np.array([m]), mu)
    assert pull[0] == math.inf


def test_the_circle_pulled_out_meets_the_face_exactly_where_it_first_touches():
    # The 20 mm table-top cylinder, and the tip-mode finger a little short of touching it.
    circle = _Circle(np.array([0.085, 0.0105]), 0.01)
    pts = MODEL.centerline(0.9 * choose(0.02).candidates[TIP_LOCKED].contact_pressure_pa, 7)
    g = MODEL.geometry
    lengths = np.full(N + 1, g.fold_pitch)
    lengths[0] = lengths[-1] = g.base_length
    seg = _Segments.of(pts[None], lengths**-2)
    c = circle.pull_contact(seg, pts[None])
    delta = float(c.delta[0])
    assert 0.0 <= delta < 0.02

    def gap(shift):
        moved = _Circle(np.array([0.085 + shift, 0.0105]), 0.01)
        return float(moved.gap(seg)[0])

    assert gap(delta) == pytest.approx(0.0, abs=1e-9)
    assert gap(0.999 * delta) > 0.0
    q = np.array([c.qx[0], c.qy[0]])
    assert np.hypot(*(q - [0.085 + delta, 0.0105])) == pytest.approx(0.01, rel=1e-9)
    assert c.nx[0] < 0.0  # the face opposes the pull


def test_the_hold_is_pull_out_aware_where_the_squeeze_was_not():
    # The sim (benchmarks/results/sim_auto.json) holds the 40 mm cylinder harder in tip
    # mode (7 locked) than with 6; the squeeze at first touch rated 6 higher.
    c = choose(0.04, placement_error_m=0.0)
    six, tip = c.candidates[6], c.candidates[TIP_LOCKED]
    assert six.squeeze_n > tip.squeeze_n
    assert c.locked_folds == TIP_LOCKED and tip.hold_n > six.hold_n
    # More friction never holds less.
    grippy = choose(0.04, friction=1.2, placement_error_m=0.0)
    assert grippy.hold_n > c.hold_n
    assert DEFAULT_FRICTION == 0.8


def test_contour_of_a_circle_agrees_with_its_width():
    d = 0.03
    by_width = choose(d)
    by_contour = choose_effective_length(
        MODEL, contour_m=circle_contour(d), opening_m=d + 2 * CLEARANCE_M, max_pressure_pa=CAP_PA
    )
    assert by_contour.locked_folds == by_width.locked_folds
    assert by_contour.depth_m is None
    # A polygon's contact normal is the touching segment's, not the radius: a few percent
    # on a short lever.
    assert by_contour.hold_n == pytest.approx(by_width.hold_n, rel=0.08)
    for a, b in zip(by_contour.candidates, by_width.candidates, strict=True):
        assert a.reached == b.reached
        if a.reached:
            assert a.contact_pressure_pa == pytest.approx(b.contact_pressure_pa, rel=0.02)


def _scalar_gap(samples, poly):
    """The signed gap of _Polygon, point by point: each sample's distance to its nearest
    segment (the first of equal ones), negative when behind that segment's interior."""
    best = math.inf
    for px, py in samples:
        nearest = (math.inf, 0.0)
        for (ax, ay), (bx, by) in itertools.pairwise(poly):
            dx, dy = bx - ax, by - ay
            t = ((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy)
            tc = min(max(t, 0.0), 1.0)
            dist = math.hypot(px - ax - tc * dx, py - ay - tc * dy)
            if dist < nearest[0]:
                behind = 0.0 < t < 1.0 and dx * (py - ay) - dy * (px - ax) < 0.0
                nearest = (dist, -dist if behind else dist)
        best = min(best, nearest[1])
    return best


def _scalar_pull_delta(contour, poly):
    """How far the contour moves along +x before it meets the polyline (inf: never), by
    every vertex-edge pair: a contour point onto a face side facing against the pull, or a
    face vertex onto a contour edge whose inward normal faces against it."""
    area2 = sum(
        x0 * y1 - x1 * y0
        for (x0, y0), (x1, y1) in zip(contour, np.roll(contour, -1, 0), strict=True)
    )
    best = math.inf

    def run_onto(vx, vy, ax, ay, dx, dy, faces_pull):
        nonlocal best
        if not faces_pull or dy == 0.0:
            return
        t = (vy - ay) / dy
        d = ax + t * dx - vx
        if 0.0 <= t <= 1.0 and d >= -1e-6:
            best = min(best, d)

    for (ax, ay), (bx, by) in itertools.pairwise(poly):
        for vx, vy in contour:
            run_onto(vx, vy, ax, ay, bx - ax, by - ay, -(by - ay) < 0.0)
    for (ax, ay), (bx, by) in zip(contour, np.roll(contour, -1, 0), strict=True):
        inward_x = -math.copysign(1.0, area2) * (by - ay)
        for px, py in poly:
            # The face vertex meets the edge when the edge, moved by d, reaches it.
            if inward_x < 0.0 and by != ay:
                u = (py - ay) / (by - ay)
                d = px - (ax + u * (bx - ax))
                if 0.0 <= u <= 1.0 and d >= -1e-6:
                    best = min(best, d)
    return best


@pytest.mark.parametrize("contour_kind", ["circle", "box", "thin plate"])
def test_the_contour_kernels_match_a_point_by_point_reference(contour_kind):
    """The polygon's gap and its pull-out contact, evaluated over many face shapes at
    once, match the same definitions evaluated one point and one segment at a time."""
    tables = tables_for(MODEL)
    contour = {
        "circle": circle_contour(0.03, 40),
        "box": np.array([(0.085, 0.0055), (0.105, 0.0055), (0.105, 0.0455), (0.085, 0.0455)]),
        "thin plate": np.array([(0.02, 0.003), (0.12, 0.003), (0.12, 0.008), (0.02, 0.008)]),
    }[contour_kind]
    poly = _Polygon(contour)
    rng = np.random.default_rng(7)
    phi = rng.uniform(0.0, 0.6, size=(N, 3))  # every lock count, 3 fold angles each
    pts = tables.shapes(phi)
    seg = _Segments.of(pts, tables.inv_len2)
    gap = poly.gap(seg)
    pull = poly.pull_contact(seg, pts)
    samples = np.column_stack((poly.sx, poly.sy))
    for k, j in itertools.product(range(N), range(3)):
        assert gap[k, j] == pytest.approx(_scalar_gap(samples, pts[k, j]), abs=1e-12)
        assert pull.delta[k, j] == pytest.approx(_scalar_pull_delta(contour, pts[k, j]), abs=1e-12)
    assert (gap <= 0.0).any() and (gap > 0.0).any()  # the shapes both touch and miss
    assert np.isfinite(pull.delta).any()


def test_a_circle_contact_length_is_exact():
    # The closed form against dense sampling, on a finger bent onto a circle.
    circle = _Circle(np.array([0.08, 0.02]), 0.018)
    pts = MODEL.centerline(110e3, 4)[None]
    g = MODEL.geometry
    lengths = np.full(N + 1, g.fold_pitch)
    lengths[0] = lengths[-1] = g.base_length
    seg = _Segments.of(pts, lengths**-2)
    tol = 2e-3
    t = (np.arange(20000) + 0.5) / 20000
    fx = seg.ax[0][:, None] + t * seg.dx[0][:, None]
    fy = seg.ay[0][:, None] + t * seg.dy[0][:, None]
    near = np.abs(np.hypot(fx - 0.08, fy - 0.02) - 0.018) <= tol
    sampled = float((near.mean(axis=1) * lengths).sum())
    assert sampled > 0.0
    assert circle.contact_length(seg, tol)[0] == pytest.approx(sampled, abs=1e-5)


def test_contact_length_criterion_picks_the_longest_contact():
    c = choose(0.06, criterion=CONTACT_LENGTH)
    assert c.unit == "m" and c.value == c.contact_length_m > 0.0
    assert c.value >= max(k.contact_length_m for k in c.candidates) * (1 - 1e-6)


def test_a_lock_count_is_rated_at_its_worst_placement():
    """8 locked reaches a 20 mm cylinder at the table-top placement (and holds it best)
    but misses it 1 mm higher, as the sim does (sim_auto_dynamic.json: 52 N there, 0 N 1 mm
    higher); within the default 1 mm placement error the choice is tip. Each candidate is
    the lowest of the three placements, each an exact choice of its own."""
    d = 0.02
    nominal = choose(d, placement_error_m=0.0)
    assert nominal.locked_folds == 8 and nominal.candidates[8].reached
    robust = choose(d)
    assert PLACEMENT_ERROR_M == 1e-3 and robust.locked_folds == TIP_LOCKED
    assert not robust.candidates[8].reached
    assert (
        "8-9 locked do not reach it within the cap 130 kPa at every placement within +-1 mm"
        in robust.why
    )

    def by_contour(pts, **kw):
        return choose_effective_length(
            MODEL, contour_m=pts, opening_m=d + 2 * CLEARANCE_M, max_pressure_pa=CAP_PA, **kw
        )

    def moved(pts, dx_m):
        return pts + np.array([dx_m, 0.0])

    circle = circle_contour(d)
    shifted = [by_contour(moved(circle, dx), placement_error_m=0.0) for dx in (-1e-3, 0.0, 1e-3)]

    def same(a, b):  # an unreached candidate's angles are NaN, which assert_equal matches
        np.testing.assert_equal([astuple(c) for c in a], [astuple(c) for c in b])

    worst = [
        min(per_lock, key=lambda c: c.hold_n)
        for per_lock in zip(*(s.candidates for s in shifted), strict=True)
    ]
    same(by_contour(circle).candidates, worst)
    # Toward the palm the object stops at the palm's clearance: no move up from there.
    top = moved(circle, PALM_CLEARANCE_M - circle[:, 0].min())
    here, lower = (by_contour(moved(top, dx), placement_error_m=0.0) for dx in (0.0, 1e-3))
    pairs = zip(here.candidates, lower.candidates, strict=True)
    same(by_contour(top).candidates, [min(p, key=lambda c: c.hold_n) for p in pairs])


def test_best_depth_is_never_worse_than_the_table_top():
    for d in (0.03, 0.06):
        table_top, best = choose(d), choose(d, placement=BEST_DEPTH)
        assert best.hold_n >= table_top.hold_n * (1 - 1e-6)
        assert best.depth_m is not None and d / 2 < best.depth_m <= table_top.depth_m + 1e-12


# -- refusals ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"width_m": math.nan}, r"width_m = nan m must be finite and > 0"),
        ({"width_m": -0.01}, r"width_m = -0.01 m must be finite and > 0"),
        ({"width_m": 0.05, "opening_m": 0.04}, r"width_m = 0.05 m .* below opening_m = 0.04"),
        ({"width_m": 0.095, "opening_m": 0.1}, r"too large .*\(limit 0.093 m\)"),
        ({"width_m": 0.005, "opening_m": 0.2}, r"no lock count 0..9 reaches it .* 130 kPa"),
        ({"width_m": 0.03, "max_pressure_pa": 1e9}, r"above the model's domain limit"),
        ({"width_m": 0.03, "max_pressure_pa": math.inf}, r"max_pressure_pa = inf Pa"),
        ({"width_m": 0.03, "opening_m": math.nan}, r"opening_m = nan m"),
        ({"width_m": 0.03, "criterion": "grip"}, r"criterion 'grip' must be one of"),
        ({"width_m": 0.03, "placement": "air"}, r"placement 'air' must be one of"),
        ({"width_m": 0.03, "friction": -0.1}, r"friction = -0.1 must be finite and in \[0, 2\]"),
        ({"width_m": 0.03, "friction": math.nan}, r"friction = nan must be finite"),
        (
            {"width_m": 0.03, "placement_error_m": -1e-3},
            r"placement_error_m = -0.001 m .*\[0, 0.005\)",
        ),
        (
            {"width_m": 0.03, "placement_error_m": 5e-3},
            r"placement_error_m = 0.005 m must be finite",
        ),
        ({"width_m": 0.03, "placement_error_m": math.inf}, r"placement_error_m = inf m"),
        (
            {"width_m": 0.03, "placement_error_m": "1mm"},
            r"placement_error_m = '1mm' must be a number",
        ),
        ({}, r"exactly one of width_m"),
        ({"width_m": 0.03, "contour_m": [[0.05, 0.01]] * 3}, r"exactly one of width_m"),
        ({"contour_m": []}, r"at least 3 points"),
        ({"contour_m": [[0.05, 0.01], [0.06, math.nan], [0.07, 0.01]]}, r"non-finite"),
        ({"contour_m": [[-0.01, 0.01], [0.06, 0.02], [0.07, 0.01]]}, r"above the palm"),
        ({"contour_m": [[0.05, 0.01], [0.06, 0.05], [0.07, 0.01]]}, r"y must be in \(0, "),
    ],
)
def test_bad_requests_are_refused_with_the_value_and_the_limit(kwargs, match):
    args = {"opening_m": 0.031, "max_pressure_pa": CAP_PA, **kwargs}
    with pytest.raises(ValueError, match=match):
        choose_effective_length(MODEL, **args)
