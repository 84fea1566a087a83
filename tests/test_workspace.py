"""Workspace: sampling, exact boundary and area, contains, closest reachable point.

References used here are independent of twolink.workspace: the foundation's
Arm.ik and Arm.fk with a limit check written out below, Monte Carlo areas,
closed-form areas of injective cases, and brute force over dense joint grids.
"""

import math

import numpy as np
import pytest

from twolink import Arm
from twolink import workspace as ws
from twolink.workspace import MINI_PROJECT, JointLimits

ARM = Arm(1.0, 0.7, 1.0, 1.0)
TWO_PI = 2.0 * math.pi
DEG = math.pi / 180.0


# --------------------------------------------------------------- references
def _range_margin(x, lo, hi):
    """Signed margin of angle x inside [lo, hi] modulo 2 pi (> 0 inside), or +inf for a free joint."""
    if hi - lo >= TWO_PI:
        return np.full(np.shape(x), np.inf)
    k = np.ceil((lo - x) / TWO_PI)            # smallest shift putting x at or above lo
    xr = x + TWO_PI * k
    inside = np.minimum(xr - lo, hi - xr)
    # just below lo: the shift one turn down is the nearer one
    below = lo - (xr - TWO_PI)
    return np.where(inside >= 0, inside, -np.minimum(-inside, below))


def _ref_contains(arm, lim, p):
    """(inside, margin) by Arm.ik (both branches) and an explicit box check.

    margin > 0 inside, < 0 outside; |margin| small means the point is within
    rounding of the boundary (in m or rad), where either answer is right.
    """
    p = np.asarray(p, float)
    d = p - np.array(arm.base)
    r = np.hypot(d[..., 0], d[..., 1])
    lo_r, hi_r = arm.reach
    m_reach = np.minimum(r - lo_r, hi_r - r)
    ok = m_reach > 0
    if lim is None:
        return ok, m_reach
    (a1, b1), (a2, b2) = lim.box()
    if lim.free[0]:
        b1 = a1 + 10.0
    if lim.free[1]:
        b2 = a2 + 10.0
    margin = np.where(ok, -np.inf, m_reach)
    for elbow in ("down", "up"):
        q = np.zeros(p.shape)
        q[ok] = arm.ik(p[ok], elbow=elbow)
        u2 = q[..., 0] + q[..., 1] if lim.absolute else q[..., 1]
        m = np.minimum(np.minimum(_range_margin(q[..., 0], a1, b1), _range_margin(u2, a2, b2)), m_reach)
        margin = np.where(ok, np.maximum(margin, m), margin)
    return margin >= 0, margin


def _random_limits(rng, convention, allow_free=True):
    a = rng.uniform(-4.0, 4.0, 2)
    s = rng.uniform(0.05, 7.0, 2)
    q1 = (a[0], a[0] + s[0])
    q2 = (a[1], a[1] + s[1])
    if allow_free:
        r = rng.uniform()
        if r < 0.1:
            q1 = None
        elif r < 0.2:
            q2 = None
    return JointLimits(q1, q2, convention)


def _random_arm(rng):
    l1, l2 = rng.uniform(0.3, 1.5, 2)
    if rng.uniform() < 0.2:
        l2 = l1                          # equal links: the base is reachable, folded
    return Arm(l1, l2, 1.0, 1.0, base=tuple(rng.uniform(-0.5, 0.5, 2)))


def _joint_grid(lim, n):
    (a1, b1), (a2, b2) = lim.box()
    if lim.free[0]:
        a1, b1 = -math.pi, math.pi
    if lim.free[1]:
        a2, b2 = -math.pi, math.pi
    u1, u2 = np.meshgrid(np.linspace(a1, b1, n), np.linspace(a2, b2, n), indexing="ij")
    u = np.stack([u1, u2], -1).reshape(-1, 2)
    h = max((b1 - a1), (b2 - a2)) / (n - 1)
    return lim.relative_from_native(u), h


# -------------------------------------------------------------- JointLimits
def test_limits_validation_names_parameter_and_value():
    with pytest.raises(ValueError, match=r"q1 must have min <= max, got \(2, 1\) rad"):
        JointLimits((2.0, 1.0))
    with pytest.raises(ValueError, match=r"q2 max must be a finite number.*nan"):
        JointLimits(None, (0.0, float("nan")))
    with pytest.raises(ValueError, match=r"q1 must be a pair \(min, max\)"):
        JointLimits(3.0)
    with pytest.raises(ValueError, match=r"convention must be 'relative' or 'absolute', got 'abs'"):
        JointLimits((0, 1), (0, 1), "abs")
    with pytest.raises(ValueError, match="limits must be a JointLimits or None"):
        ws.area(ARM, ((0, 1), (0, 1)))


def test_limits_wrap_and_parallelogram():
    lim = JointLimits((3.0, 4.0), (-0.5, 0.5))          # a range across pi is fine
    assert lim.contains_q([3.5 - TWO_PI, 0.0])
    assert lim.contains_q([3.5 + 4 * TWO_PI, 0.5 - TWO_PI])
    assert not lim.contains_q([2.9, 0.0])
    ab = JointLimits((0.0, 1.0), (0.5, 2.0), "absolute")
    v = ab.relative_vertices()
    # corners (th1, th2) -> (q1, q2 = th2 - th1): a parallelogram in relative angles
    np.testing.assert_allclose(v, [[0, 0.5], [1, -0.5], [1, 1.0], [0, 2.0]])
    lo, hi = ab.q2_range(0.25)
    assert (lo, hi) == (0.25, 1.75)
    assert ab.contains_q([0.25, 1.7]) and not ab.contains_q([0.25, 1.8])
    assert JointLimits((0, 7), None).free == (True, True)
    assert MINI_PROJECT == JointLimits.mini_project()
    np.testing.assert_allclose(MINI_PROJECT.q1, [35 * DEG, 145 * DEG])


# -------------------------------------------------------------- area
@pytest.mark.parametrize("l1, l2", [(1.0, 0.7), (0.5, 1.3), (0.8, 0.8)])
def test_full_rotation_area_is_4_pi_l1_l2(l1, l2):
    arm = Arm(l1, l2, 1.0, 1.0, base=(0.3, -2.0))
    expected = 4.0 * math.pi * l1 * l2
    for lim in (None, JointLimits((0.0, 7.0), (-4.0, 4.0)), JointLimits(None, (1.0, 1.0 + TWO_PI), "absolute")):
        assert ws.area(arm, lim) == pytest.approx(expected, rel=1e-9, abs=1e-12)


def _mc_area(arm, lim, box, n, rng):
    (x0, x1), (y0, y1) = box
    p = rng.uniform([x0, y0], [x1, y1], (n, 2))
    inside, _ = _ref_contains(arm, lim, p)
    return inside.mean() * (x1 - x0) * (y1 - y0)


@pytest.mark.parametrize("convention, box", [
    ("absolute", ((-1.7, 1.7), (0.9, 1.75))),   # the whole workspace has y >= 1.7 sin 35 deg > 0.97
    ("relative", ((-1.7, 1.2), (-0.3, 1.7))),
])
def test_mini_project_area_matches_monte_carlo(convention, box):
    rng = np.random.default_rng(4)
    lim = JointLimits(MINI_PROJECT.q1, MINI_PROJECT.q2, convention)
    exact = ws.area(ARM, lim)
    mc = _mc_area(ARM, lim, box, 2_000_000, rng)   # standard error <= 0.1 %
    assert exact == pytest.approx(mc, rel=5e-3)
    # the exact area must also lie inside the sampled box
    b = ws.boundary(ARM, lim).bounds
    assert box[0][0] <= b[0][0] and b[0][1] <= box[0][1] and box[1][0] <= b[1][0] and b[1][1] <= box[1][1]


def test_injective_boxes_have_the_closed_form_area():
    # q2 in (0, pi) and a q1 span below 2 pi: one configuration per point, so
    # area = integral of |det J| = span1 * l1 l2 (cos a2 - cos b2).
    rng = np.random.default_rng(5)
    for _ in range(25):
        arm = _random_arm(rng)
        a1 = rng.uniform(-5, 5)
        s1 = rng.uniform(0.01, TWO_PI - 0.01)
        a2, b2 = np.sort(rng.uniform(0.001, math.pi - 0.001, 2))
        if rng.uniform() < 0.5:                  # mirror image: q2 in (-pi, 0)
            a2, b2 = -b2, -a2
        lim = JointLimits((a1, a1 + s1), (a2, b2))
        expected = s1 * arm.l1 * arm.l2 * abs(math.cos(a2) - math.cos(b2))
        assert ws.area(arm, lim) == pytest.approx(expected, rel=1e-9)
    # free shoulder: an annulus between the radii at the two elbow limits
    lim = JointLimits(None, (0.4, 2.5))
    assert ws.area(ARM, lim) == pytest.approx(TWO_PI * ARM.l1 * ARM.l2 * (math.cos(0.4) - math.cos(2.5)), rel=1e-9)


@pytest.mark.parametrize("convention", ["relative", "absolute"])
def test_random_limit_areas_match_monte_carlo(convention):
    rng = np.random.default_rng(6 if convention == "relative" else 7)
    n = 200_000
    for _ in range(10):
        arm = _random_arm(rng)
        lim = _random_limits(rng, convention)
        R = arm.l1 + arm.l2
        bx, by = arm.base
        box = ((bx - R, bx + R), (by - R, by + R))
        mc = _mc_area(arm, lim, box, n, rng)
        f = mc / (4 * R * R)
        se = math.sqrt(max(f * (1 - f), 1e-6) / n) * 4 * R * R
        assert abs(ws.area(arm, lim) - mc) < 5 * se, (arm, lim)


# -------------------------------------------------------------- boundary
def test_boundary_arcs_are_continuous_closed_and_separate_inside_from_outside():
    rng = np.random.default_rng(8)
    cases = [(ARM, MINI_PROJECT), (ARM, JointLimits(MINI_PROJECT.q1, MINI_PROJECT.q2)), (ARM, None)]
    cases += [(_random_arm(rng), _random_limits(rng, c)) for c in ("relative", "absolute") * 10]
    for arm, lim in cases:
        b = ws.boundary(arm, lim)
        scale = arm.l1 + arm.l2
        assert b.closed and b.arcs
        for loop in b.arc_loops:
            for a, nxt in zip(loop, loop[1:] + loop[:1]):
                assert np.hypot(*(a.p_end - nxt.p_start)) < 1e-6 * scale
        # each arc has the workspace on its left and the outside on its right
        for a in b.arcs:
            t = 0.5 * (a.start + a.end)
            m = a.point(t)
            radial = (m - np.array(a.centre)) / a.radius
            left = radial * (-1.0 if a.end > a.start else 1.0)   # ccw: the centre side is on the left
            eps = 1e-5 * scale
            inside, margin = _ref_contains(arm, lim, np.stack([m + eps * left, m - eps * left]))
            assert inside.tolist() == [True, False], (arm, lim, a)
        # the drawing polylines enclose the same area (shoelace on 1-degree chords)
        shoelace = sum(0.5 * np.sum(p[:-1, 0] * p[1:, 1] - p[1:, 0] * p[:-1, 1]) for p in b.loops)
        assert shoelace == pytest.approx(b.area, rel=2e-4, abs=1e-9)


@pytest.mark.parametrize("arm, lim", [
    # thin absolute boxes across the folded pose of nearly equal links: features of ~1e-7 m
    (Arm(1.3633291095116316, 1.3699235278365378, 1, 1, base=(-0.283, 0.351)),
     JointLimits((-6.566565297178517, -6.565565297178517), (-6.261140212404026, -2.0951187066247154), "absolute")),
    (Arm(1.2993973170308877, 1.342464044312804, 1, 1, base=(-0.751, 0.262)),
     JointLimits((6.377936090028644, 6.378036090028644), (6.535693645466232, 11.6548593429601), "absolute")),
])
def test_thin_strips_close_and_have_the_strip_area(arm, lim):
    # a strip of width w in th1 covers w * integral of |det J| = l1 l2 |sin(th2 - th1)|
    # over th2, up to its O(w^2) self-overlap near the fold
    b = ws.boundary(arm, lim)
    assert b.closed
    (a1, b1), (a2, b2) = lim.box()
    th2 = np.linspace(a2, b2, 200001)
    f = arm.l1 * arm.l2 * np.abs(np.sin(th2 - 0.5 * (a1 + b1)))
    strip = (b1 - a1) * np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(th2))
    assert b.area == pytest.approx(strip, rel=2 * (b1 - a1) + 1e-6)


def test_mini_project_boundary_pieces():
    b = ws.boundary(ARM, MINI_PROJECT)
    # outer stretched arc, two shoulder-limit arcs (link 2 about the elbow at 35 and 145 deg),
    # and two elbow-limit arcs (radius l1 about base + l2 e(th2)), with cusps at the notch
    assert sorted(a.kind for a in b.arcs) == ["q1", "q1", "q2", "q2", "singular"]
    outer = [a for a in b.arcs if a.kind == "singular"][0]
    assert outer.radius == pytest.approx(1.7) and outer.end > outer.start
    assert abs(outer.sweep) == pytest.approx(110 * DEG)
    (x0, x1), (y0, y1) = b.bounds
    assert (x1, y1) == pytest.approx((1.7 * math.cos(35 * DEG), 1.7))
    assert x0 == pytest.approx(-x1)
    # the lowest points are the two extreme poses with both links at 35 or at 145 deg
    assert y0 == pytest.approx(1.7 * math.sin(35 * DEG))


def test_degenerate_box_has_no_area():
    lim = JointLimits((0.3, 0.3), (0.0, 1.0))
    b = ws.boundary(ARM, lim)
    assert b.area == 0.0 and b.arcs == ()
    # but its points are still reachable, and the closest point is exact
    p = ARM.fk([0.3, 0.5])
    r = ws.closest_reachable(ARM, p, lim)
    assert r.reachable and r.distance == 0.0


# -------------------------------------------------------------- contains
@pytest.mark.parametrize("convention", ["relative", "absolute"])
def test_contains_matches_ik_and_limit_check(convention):
    rng = np.random.default_rng(9)
    for _ in range(15):
        arm = _random_arm(rng)
        lim = _random_limits(rng, convention)
        R = arm.l1 + arm.l2
        p = np.array(arm.base) + rng.uniform(-1.1 * R, 1.1 * R, (2000, 2))
        ref, margin = _ref_contains(arm, lim, p)
        got = ws.contains(arm, p, lim)
        clear = np.abs(margin) > 1e-7
        np.testing.assert_array_equal(got[clear], ref[clear])
    # points produced by in-box configurations are inside, also on the box edges
    lim = JointLimits((0.2, 1.4), (-0.3, 2.0), convention)
    q, _ = _joint_grid(lim, 25)
    assert ws.contains(ARM, ARM.fk(q), lim).all()


def test_contains_at_the_base():
    assert not ws.contains(ARM, ARM.base)                    # l1 != l2: the base is in the hole
    eq = Arm(0.8, 0.8, 1.0, 1.0)
    assert ws.contains(eq, [0.0, 0.0])
    assert ws.contains(eq, [0.0, 0.0], JointLimits((0.0, 0.1), (3.0, 3.2)))
    assert not ws.contains(eq, [0.0, 0.0], JointLimits((0.0, 0.1), (0.0, 3.0)))
    # absolute: th2 = th1 + pi must fit in both ranges
    assert ws.contains(eq, [0.0, 0.0], JointLimits((0.0, 0.5), (3.5, 4.0), "absolute"))
    assert not ws.contains(eq, [0.0, 0.0], JointLimits((0.0, 0.2), (3.5, 4.0), "absolute"))


# -------------------------------------------------------------- closest reachable
def _check_closest(arm, lim, p, n_grid):
    res = ws.closest_reachable(arm, p, lim)
    q, h = _joint_grid(lim if lim is not None else JointLimits(), n_grid)
    pts = arm.fk(q)
    d = np.sqrt(((p[:, None, :] - pts[None, :, :]) ** 2).sum(-1))
    brute = d.min(axis=1)
    # never worse than brute force, and within the grid's resolution of it:
    # the nearest grid node to the optimum is at most h/2 away in each native angle
    resolution = (arm.l1 + 2 * arm.l2) * h / 2
    assert np.all(res.distance <= brute + 1e-12)
    assert np.all(brute - res.distance <= resolution)
    # the answer is reached by its joint angles, inside the limits
    np.testing.assert_allclose(arm.fk(res.q), res.point, atol=1e-12)
    check = lim if lim is not None else JointLimits()
    assert check.contains_q(res.q).all()
    np.testing.assert_allclose(np.hypot(*(res.point - p).T), res.distance, atol=1e-12)
    inside, margin = _ref_contains(arm, lim, p)
    clear = np.abs(margin) > 1e-7
    np.testing.assert_array_equal(res.reachable[clear], inside[clear])
    assert np.all(res.distance[res.reachable] == 0.0)
    return res


@pytest.mark.parametrize("convention", ["relative", "absolute"])
def test_closest_reachable_matches_brute_force(convention):
    rng = np.random.default_rng(10 if convention == "relative" else 11)
    for _ in range(8):
        arm = _random_arm(rng)
        lim = _random_limits(rng, convention)
        R = arm.l1 + arm.l2
        p = np.array(arm.base) + rng.uniform(-1.5 * R, 1.5 * R, (60, 2))
        p[0] = arm.base                                  # at the base
        _check_closest(arm, lim, p, 301)


def test_closest_reachable_awkward_cases():
    # non-convex: targets in the notch under the mini-project workspace, at the base, beside and above it
    p = np.array([[0.0, 1.1], [0.0, 0.0], [0.24, 0.9], [-1.5, 0.9], [0.0, 2.5], [0.6, 1.2], [1.0, 1.0]])
    res = _check_closest(ARM, MINI_PROJECT, p, 401)
    b = ws.boundary(ARM, MINI_PROJECT)
    for k in np.flatnonzero(~res.reachable):          # the answers lie on the exact boundary
        assert min(_dist_to_arc(res.point[k], a) for a in b.arcs) < 1e-9
    # p on the boundary: reachable, returned as itself
    for a in b.arcs:
        pt = a.point(0.3 * a.start + 0.7 * a.end)
        r = ws.closest_reachable(ARM, pt, MINI_PROJECT)
        assert r.reachable and r.distance == 0.0
        np.testing.assert_allclose(r.point, pt)
        np.testing.assert_allclose(ARM.fk(r.q), pt, atol=1e-12)


def _dist_to_arc(p, a):
    """Exact distance from p to an arc (projection if inside the angular span, else the ends)."""
    c = np.array(a.centre)
    t = math.atan2(p[1] - c[1], p[0] - c[0])
    lo, hi = min(a.start, a.end), max(a.start, a.end)
    if (t - lo) % TWO_PI <= hi - lo:
        return abs(math.hypot(*(p - c)) - a.radius)
    return min(math.hypot(*(p - a.p_start)), math.hypot(*(p - a.p_end)))


def test_closest_reachable_without_limits_projects_onto_the_annulus():
    rng = np.random.default_rng(12)
    for arm in (ARM, Arm(0.5, 1.2, 1, 1, base=(1.0, -1.0)), Arm(1.0, 1.0, 1, 1)):
        lo, hi = arm.reach
        p = np.array(arm.base) + rng.uniform(-3, 3, (500, 2))
        d = p - np.array(arm.base)
        r = np.hypot(*d.T)
        expected = np.array(arm.base) + d * (np.clip(r, lo, hi) / r)[:, None]
        res = ws.closest_reachable(arm, p)
        np.testing.assert_allclose(res.point, expected, atol=1e-12)
        np.testing.assert_allclose(res.distance, np.abs(np.clip(r, lo, hi) - r), atol=1e-12)
        np.testing.assert_allclose(arm.fk(res.q), res.point, atol=1e-12)
    # at the base of an arm with l1 != l2 every point of the inner circle is closest
    r = ws.closest_reachable(ARM, [0.0, 0.0])
    assert not r.reachable and r.distance == pytest.approx(0.3)
    assert r.q[1] == pytest.approx(math.pi, abs=1e-12) or r.q[1] == pytest.approx(-math.pi, abs=1e-12)
    r = ws.closest_reachable(Arm(1.0, 1.0, 1, 1), [0.0, 0.0])
    assert r.reachable and r.distance == 0.0


def test_closest_reachable_batches_like_single_calls():
    rng = np.random.default_rng(13)
    lim = _random_limits(rng, "absolute", allow_free=False)
    p = rng.uniform(-2.5, 2.5, (3, 4, 2))
    res = ws.closest_reachable(ARM, p, lim)
    assert res.point.shape == (3, 4, 2) and res.q.shape == (3, 4, 2) and res.distance.shape == (3, 4)
    for idx in np.ndindex(3, 4):
        one = ws.closest_reachable(ARM, p[idx], lim)
        assert one.point.shape == (2,) and one.distance.shape == ()
        np.testing.assert_allclose(one.point, res.point[idx], atol=1e-12)
        np.testing.assert_allclose(one.q, res.q[idx], atol=1e-12)
        assert bool(one.reachable) == bool(res.reachable[idx])
    flat = ws.closest_reachable(ARM, p.reshape(-1, 2), lim)
    np.testing.assert_allclose(flat.point, res.point.reshape(-1, 2))
    point, q = ws.closest_reachable(ARM, [3.0, 0.0])           # unpacks as (point, q)
    np.testing.assert_allclose(point, [1.7, 0.0])
    with pytest.raises(ValueError, match=r"p must have shape \(\.\.\., 2\)"):
        ws.closest_reachable(ARM, [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="p must contain finite"):
        ws.closest_reachable(ARM, [np.nan, 0.0])


# -------------------------------------------------------------- sampling
def _seed_loops(arm, lo_deg, hi_deg, d1_deg, d2_deg, absolute):
    """The mini-project's nested loops, written out: outer q1, inner q2, np.arange in degrees."""
    out = []
    for a1 in np.arange(lo_deg, hi_deg, d1_deg):
        for a2 in np.arange(lo_deg, hi_deg, d2_deg):
            u1, u2 = math.radians(a1), math.radians(a2)
            th2 = u2 if absolute else u1 + u2
            out.append((arm.base[0] + arm.l1 * math.cos(u1) + arm.l2 * math.cos(th2),
                        arm.base[1] + arm.l1 * math.sin(u1) + arm.l2 * math.sin(th2)))
    return np.array(out)


@pytest.mark.parametrize("convention", ["relative", "absolute"])
def test_sample_matches_the_seed_loops(convention):
    arm = Arm(1.0, 0.7, 1.0, 1.0, base=(0.2, -0.1))
    lim = JointLimits(MINI_PROJECT.q1, MINI_PROJECT.q2, convention)
    for d1, d2 in ((3.0, 2.5), (1.0, 1.0)):
        got = ws.sample(arm, lim, d1 * DEG, d2 * DEG, endpoint=False)
        np.testing.assert_allclose(got, _seed_loops(arm, 35, 145, d1, d2, lim.absolute), atol=1e-12)
    pts, q = ws.sample(arm, lim, 2 * DEG, 2 * DEG, return_q=True)
    assert pts.shape == (56 * 56, 2)                   # 35, 37, ..., 145 inclusive
    np.testing.assert_allclose(arm.fk(q), pts, atol=1e-12)
    assert lim.contains_q(q).all()


def test_sample_counts_and_errors():
    assert ws.sample(ARM, MINI_PROJECT).shape == (111 * 111, 2)
    assert ws.sample(ARM, MINI_PROJECT, endpoint=False).shape == (110 * 110, 2)
    assert ws.sample(ARM, None, 10 * DEG, 10 * DEG).shape == (36 * 36, 2)   # one turn, end excluded
    assert ws.sample(ARM, JointLimits((0.5, 0.5), (0, 1)), 0.1, 0.5).shape == (3, 2)
    with pytest.raises(ValueError, match=r"dq1 must be in \(0, inf\), got -0.1"):
        ws.sample(ARM, MINI_PROJECT, -0.1)
    with pytest.raises(ValueError, match=r"dq2 must be <= the range 1.91986 rad, got 2 rad"):
        ws.sample(ARM, MINI_PROJECT, 0.1, 2.0)
    with pytest.raises(ValueError, match=r"62832 x 62832 = 3\.95e\+09 configurations, more than the cap of 5e\+07"):
        ws.sample(ARM, None, 1e-4, 1e-4)


def test_manipulability_map_is_abs_det_jacobian():
    pts, w = ws.manipulability_map(ARM, MINI_PROJECT, 5 * DEG, 5 * DEG)
    _, q = ws.sample(ARM, MINI_PROJECT, 5 * DEG, 5 * DEG, return_q=True)
    np.testing.assert_allclose(w, np.abs(np.linalg.det(ARM.jacobian(q))), atol=1e-14)
    assert pts.shape == (23 * 23, 2) and w.max() == pytest.approx(ARM.l1 * ARM.l2)


def test_estimate_area_is_close_to_exact():
    pts = ws.sample(ARM, MINI_PROJECT)
    est = ws.estimate_area(pts, 0.5 * ARM.l1 * DEG, close=2)
    assert est == pytest.approx(ws.area(ARM, MINI_PROJECT), rel=0.01)
    # a random cloud filling a unit square
    cloud = np.random.default_rng(14).uniform(0, 1, (200_000, 2))
    assert ws.estimate_area(cloud, 0.01) == pytest.approx(1.0, rel=0.02)
    assert ws.estimate_area(cloud, 0.002, close=3) == pytest.approx(1.0, rel=0.02)


# ------------------------------------------------ accuracy beside the boundaries
@pytest.mark.parametrize("arm", [Arm(1.0, 1.0, 1.0, 1.0), Arm(1.0, 0.7, 1.0, 1.0),
                                 Arm(0.6, 1.1, 1.0, 1.0, base=(0.3, -0.2))])
@pytest.mark.parametrize("limits", [None, JointLimits((-4.0, 4.0), (-3.5, 3.5))])
def test_closest_reachable_is_exact_next_to_both_boundaries(arm, limits):
    # A reachable target must come back with joint angles whose forward kinematics is the target
    # itself, to rounding, also 1e-12 ... 1e-4 m from the folded and stretched boundaries (for equal
    # links the inner boundary is the base). Forming cos q2 from r^2 - l1^2 - l2^2 put the tip
    # 1e-8 m off the target 1e-8 m from the base of the equal-link arm.
    lo, hi = arm.reach
    deltas = np.logspace(-12, -4, 17)
    angles = np.linspace(-np.pi, np.pi, 13, endpoint=False) + 0.1
    r, a = np.meshgrid(np.concatenate([lo + deltas, hi - deltas]), angles)
    p = np.stack([arm.base[0] + r * np.cos(a), arm.base[1] + r * np.sin(a)], axis=-1).reshape(-1, 2)
    # Moving q1 into a box by a whole turn rounds it by up to half an ulp of 2 pi (4.4e-16 rad).
    tol = 1e-15 if limits is None else 1e-15 + 0.5 * np.spacing(TWO_PI) * hi
    batch = ws.closest_reachable(arm, p, limits)
    assert np.all(batch.reachable)
    np.testing.assert_array_equal(batch.point, p)
    assert np.max(np.linalg.norm(arm.fk(batch.q) - p, axis=-1)) <= tol
    worst = max(float(np.linalg.norm(arm.fk(ws.closest_reachable(arm, x, limits).q) - x)) for x in p)
    assert worst <= tol
