"""The closed-form planar-chain dynamics (drake_pinch.fingers.chain) against Drake's MultibodyPlant.

The energy balance of the rolling model cannot catch a wrong M(q) that is self-consistent, so M
and C(q, q̇)q̇ are compared with MultibodyPlant.CalcMassMatrix / CalcBiasTerm for the finger the
package ships (models/fingers/finger.sdf, Table I), at random joint states.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from drake_pinch.fingers.chain import chain_coefficients, finger_dynamics, tip_kinematics
from drake_pinch.initial import finger_models
from drake_pinch.scenario import Scenario

FINGER_SDF = Path(__file__).resolve().parents[1] / "models" / "fingers" / "finger.sdf"


@pytest.fixture(scope="module")
def finger_plant():
    plant = MultibodyPlant(0.0)
    (model,) = Parser(plant).AddModels(str(FINGER_SDF))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", model))
    plant.Finalize()
    joints = [plant.GetJointByName(f"joint{j}", model) for j in (1, 2, 3)]
    return plant, [j.position_start() for j in joints], [j.velocity_start() for j in joints]


def test_mass_matrix_and_bias_match_multibody_plant(finger_plant):
    plant, qi, vi = finger_plant
    s = Scenario()  # the shipped SDFormat is generated from the default scenario's fingers
    f = s.fingers
    mu = chain_coefficients(f.masses, f.lengths, f.inertias)
    L = tuple(f.lengths)
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(7)
    M_drake = np.zeros((3, 3))
    for _ in range(50):
        q, v = rng.uniform(-2.5, 2.5, 3), rng.uniform(-20.0, 20.0, 3)
        x = np.zeros(6)
        x[qi], x[[3 + k for k in vi]] = q, v
        plant.SetPositionsAndVelocities(context, x)
        M_drake = plant.CalcMassMatrix(context)[np.ix_(vi, vi)]
        C_drake = plant.CalcBiasTerm(context)[vi]
        fd = finger_dynamics(q, v, 0.0, L, mu)
        scale_M = np.abs(M_drake).max()
        np.testing.assert_allclose(np.array(fd.m), M_drake, rtol=0, atol=1e-12 * scale_M)
        np.testing.assert_allclose(np.array(fd.minv) @ M_drake, np.eye(3), rtol=0, atol=1e-9)
        scale_C = max(np.abs(C_drake).max(), 1e-12)
        np.testing.assert_allclose(np.array(fd.cqd), C_drake, rtol=0, atol=1e-11 * scale_C)


def test_tip_kinematics_match_finger_kinematics():
    """Tip position, J_v and J̇_v q̇ agree with kinematics.FingerKinematics (finite differences
    for J̇_v q̇)."""
    s = Scenario()
    f = s.fingers
    mu = chain_coefficients(f.masses, f.lengths, f.inertias)
    rng = np.random.default_rng(3)
    for fk in finger_models(s):
        for _ in range(20):
            q, v = rng.uniform(-2.0, 2.0, 3), rng.uniform(-5.0, 5.0, 3)
            d = finger_dynamics(q, v, fk.base[0], tuple(f.lengths), mu)
            p, phi = fk.tip(q)
            Jv, _ = fk.jacobian(q)
            np.testing.assert_allclose([d.px, d.py], p, rtol=0, atol=1e-15)
            np.testing.assert_allclose(np.array([d.jx, d.jy]), Jv, rtol=0, atol=1e-15)
            np.testing.assert_allclose([d.vx, d.vy], Jv @ v, rtol=0, atol=1e-14)
            assert d.phid == pytest.approx(v.sum(), abs=1e-14)
            h = 1e-6
            Jdot = (fk.jacobian(q + h * v)[0] - fk.jacobian(q - h * v)[0]) / (2 * h)
            np.testing.assert_allclose([d.bias_x, d.bias_y], Jdot @ v, rtol=1e-6, atol=1e-9)


def test_compiled_forward_kinematics_matches_finger_kinematics():
    """chain.tip_kinematics, the one compiled FK the plant's and the controller's kernels
    share, gives FingerKinematics' tip centre and link directions (any base, any lengths)."""
    from drake_pinch.fingers.kinematics import FingerKinematics

    rng = np.random.default_rng(9)
    for _ in range(50):
        base = tuple(rng.uniform(-0.05, 0.05, 2))
        L = tuple(rng.uniform(0.01, 0.05, 3))
        q = rng.uniform(-3.0, 3.0, 3)
        px, py, c1, s1, c2, s2, c3, s3 = tip_kinematics(*q, *base, *L)
        fk = FingerKinematics(base, L)
        p, phi = fk.tip(q)
        np.testing.assert_allclose([px, py], p, rtol=0, atol=1e-15)
        joints = fk.joint_positions(q)
        for j, (c, s_) in enumerate(((c1, s1), (c2, s2), (c3, s3))):
            np.testing.assert_allclose(L[j] * np.array([c, s_]), joints[j + 1] - joints[j],
                                       rtol=0, atol=1e-15)
