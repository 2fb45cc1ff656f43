"""Finger kinematics: the Jacobian is the derivative of the forward kinematics, and the inverse
kinematics round-trips."""

import numpy as np
import pytest

from drake_pinch.fingers.kinematics import finger_models
from drake_pinch.scenario import Scenario

RNG = np.random.default_rng(7)


def test_jacobian_matches_finite_differences():
    for finger in finger_models(Scenario()):
        for _ in range(5):
            q = RNG.uniform(-1.5, 1.5, 3)
            p, phi = finger.tip(q)
            Jv, Jw = finger.jacobian(q)
            h = 1e-7
            for k in range(3):
                dq = np.zeros(3)
                dq[k] = h
                p1, phi1 = finger.tip(q + dq)
                p0, phi0 = finger.tip(q - dq)
                np.testing.assert_allclose(Jv[:, k], (p1 - p0) / (2 * h), atol=1e-8)
                assert Jw[0, k] == pytest.approx((phi1 - phi0) / (2 * h), abs=1e-8)


def test_inverse_kinematics_round_trip():
    finger = finger_models(Scenario())[1]
    for _ in range(10):
        q = RNG.uniform(-1.2, 1.2, 3)
        p, phi = finger.tip(q)
        q2 = finger.inverse(p, phi, elbow=int(np.sign(q[1])))
        np.testing.assert_allclose(finger.tip(q2)[0], p, atol=1e-12)
        assert finger.tip(q2)[1] == pytest.approx(phi, abs=1e-12)
    with pytest.raises(ValueError, match="reach"):
        finger.inverse(np.array([0.5, 0.5]), 0.0, 1)
