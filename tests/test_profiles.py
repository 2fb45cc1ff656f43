"""The object profiles: geometry, inertia and the signed-distance query."""

import numpy as np
import pytest

from drake_pinch import profiles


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
