"""The object profiles: geometry, inertia, the signed-distance query, and the plain-float
query (FastProfile, the rolling plant's) agreeing with Profile.query."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drake_pinch import profiles
from drake_pinch.profiles import Arc, disk, half_disk, polygon, rectangle, trapezoid


def test_profile_geometry():
    hd = profiles.half_disk(0.02)
    # Centroid of a half-disk sits 4R/3π from the flat side; I = m(R²/2 - (4R/3π)²).
    lo, hi = hd.extent
    assert -lo[0] == pytest.approx(4 * 0.02 / (3 * np.pi), rel=1e-5)
    assert profiles.moment_of_inertia(hd, 0.04) == pytest.approx(
        0.04 * (0.02**2 / 2 - (4 * 0.02 / (3 * np.pi)) ** 2), rel=1e-5)
    rect = profiles.rectangle(0.02, 0.04)
    assert profiles.moment_of_inertia(rect, 0.04) == pytest.approx(0.04 * 0.002 / 12)
    q = rect.query([0.02, 0.0])
    assert q.distance == pytest.approx(0.01) and np.allclose(q.normal, [1, 0])
    q = hd.query([0.0, 0.0])
    assert q.distance < 0
    trap = profiles.trapezoid(0.02, 0.05, 15, 10)
    P = trap.polygon()
    bottom = P[P[:, 1] < P[:, 1].min() + 1e-9]
    assert np.ptp(bottom[:, 0]) == pytest.approx(0.02)  # the small base is at the bottom
    with pytest.raises(ValueError, match="non-convex or clockwise"):
        profiles.polygon([[0, 0], [0, 1], [1, 0]])


def test_profile_signed_distance_against_brute_force():
    """Sign, distance and normal of Profile.query on random points, vertices included."""
    from matplotlib.path import Path as MplPath

    rng = np.random.default_rng(3)
    for pr in (profiles.trapezoid(0.02, 0.05, 15, 10), profiles.half_disk(0.02),
               profiles.rectangle(0.02, 0.04), profiles.polygon([[0, 0], [0.03, 0.01],
                                                                  [0.01, 0.03]])):
        region = MplPath(pr.polygon(4096))
        for p in rng.uniform(-0.04, 0.04, (1500, 2)):
            q = pr.query(p)
            if abs(q.distance) > 1e-6:
                assert (q.distance < 0) == region.contains_point(p)
            assert np.linalg.norm(p - q.point) == pytest.approx(abs(q.distance), abs=1e-12)
            if q.distance > 0:  # outside: p lies along the outward normal from its nearest point
                np.testing.assert_allclose(q.point + q.distance * q.normal, p, atol=1e-12)


PROFILES = {
    "rectangle": rectangle(0.03, 0.05),
    "trapezoid": trapezoid(0.04, 0.03, 70.0, 80.0),
    "half_disk": half_disk(0.025),
    "disk": disk(0.02),
    "pentagon": polygon([(0.0, -0.02), (0.02, -0.01), (0.015, 0.02), (-0.015, 0.02),
                         (-0.02, -0.01)]),
}


def _points(profile, rng):
    """Points inside and outside, near every vertex, and on and near every arc."""
    lo, hi = profile.extent
    span = hi - lo
    pts = list(rng.uniform(lo - 0.5 * span, hi + 0.5 * span, (300, 2)))
    for e in profile.edges:
        v = np.asarray(e.center) + e.radius * np.array([math.cos(e.a0), math.sin(e.a0)]) \
            if isinstance(e, Arc) else np.asarray(e.p0)
        pts += list(v + rng.normal(0.0, 1e-4, (20, 2)))  # around a vertex, both sides
        pts.append(v.copy())  # on it
        if isinstance(e, Arc):
            for a in rng.uniform(e.a0, e.a1, 20):
                u = np.array([math.cos(a), math.sin(a)])
                for dr in (-2e-3, 0.0, 1e-6, 2e-3):  # inside, on, just outside, outside
                    pts.append(np.asarray(e.center) + (e.radius + dr) * u)
    return pts


@pytest.mark.parametrize("name", sorted(PROFILES))
def test_fast_query_agrees_with_profile_query(name):
    profile = PROFILES[name]
    fast = profile.fast()
    rng = np.random.default_rng(11)
    n_in = n_out = 0
    for p in _points(profile, rng):
        slow = profile.query(p)
        q = fast.query(float(p[0]), float(p[1]))
        assert q.d == pytest.approx(slow.distance, abs=1e-12), p
        np.testing.assert_allclose([q.cx, q.cy], slow.point, rtol=0, atol=1e-12)
        if abs(slow.distance) > 1e-9:  # the normal at a point on the boundary's vertex is moot
            np.testing.assert_allclose([q.nx, q.ny], slow.normal, rtol=0, atol=1e-9)
            if q.rho == math.inf:  # a straight edge
                assert slow.curvature == 0.0
            elif q.rho > 0.0:  # an arc
                assert q.rho == pytest.approx(1.0 / slow.curvature, rel=1e-12)
            else:  # a vertex: the point is outside, the normal points at it
                assert slow.distance > 0.0
        n_in += slow.distance < 0
        n_out += slow.distance > 0
    assert n_in > 20 and n_out > 20


def test_fast_query_of_a_non_finite_point_is_nan():
    q = rectangle(0.03, 0.05).fast().query(math.nan, 0.0)
    assert math.isnan(q.d) and q.rho == math.inf
