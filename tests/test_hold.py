"""drake_pinch.hold: the hold metrics (object drop, tip slip, the object's drift, the settled
sample) and the hold report of Section 7's 3-D hand."""

import numpy as np
import pytest

from drake_pinch.scenario import load_scenario


def test_tip_slip_is_the_tangential_sliding_distance():
    """Fingers at rest and the object sliding 2 mm/s along the contact tangent for 1 s: 2 mm
    of slip at each tip; the object at rest: none."""
    from drake_pinch.hold import tip_slip
    from drake_pinch.result import Result

    s = load_scenario("proto-cube")
    t = np.linspace(0.0, 1.0, 101)
    N = len(t)
    X = np.zeros((N, 12))
    O = np.zeros((N, 6))
    O[:, 4] = 0.002  # ẏ_o: along both faces' tangents (normals ±x)
    C = np.zeros((N, 14))
    for i, nx in enumerate((1.0, -1.0)):
        C[:, 7 * i: 7 * i + 7] = [1.0, 0.0, 0.02 * (i * 2 - 1), 0.1, nx, 0.0, 1e-3]
    r = Result(scenario=s, t=t, finger_state=X, object_state=O, torque=np.zeros((N, 6)),
               gamma=np.zeros(N), contacts=C, f_d=np.full(N, s.controller.f_d))
    np.testing.assert_allclose(tip_slip(r, 0), [0.002, 0.002], rtol=1e-9)
    O[:, 4] = 0.0
    np.testing.assert_allclose(tip_slip(r, 0), [0.0, 0.0], atol=1e-15)


def test_object_drift_speed_is_the_com_speed_over_the_last_second():
    """The object's COM sliding at 0.4 mm/s (docs/section7.md's drift under gravity) for the
    last second after 1 s at rest: the drift speed is 0.4 mm/s over the last 1 s and half of it
    over the last 2 s; a planar run (no 3-D logs) has none."""
    from drake_pinch.hold import object_drift_speed
    from drake_pinch.result import Result
    from drake_pinch.scenario import load_scenario

    s = load_scenario("proto-cube")
    t = np.linspace(0.0, 2.0, 201)
    N = len(t)
    pose = np.zeros((N, 13))
    pose[:, 3] = 1.0  # the identity quaternion
    v = np.array([0.0, 3e-4, -np.sqrt(0.4e-3**2 - 3e-4**2)])  # 0.4 mm/s, down and sideways
    pose[:, :3] = np.outer(np.clip(t - 1.0, 0.0, None), v)
    r = Result(scenario=s, t=t, finger_state=np.zeros((N, 12)), object_state=np.zeros((N, 6)),
               torque=np.zeros((N, 6)), gamma=np.zeros(N), contacts=np.zeros((N, 14)),
               f_d=np.full(N, s.controller.f_d), extras={"object_pose_3d": pose})
    assert object_drift_speed(r) == pytest.approx(0.4e-3, rel=1e-9)
    assert object_drift_speed(r, window=2.0) == pytest.approx(0.2e-3, rel=1e-9)
    r.extras = {}
    assert object_drift_speed(r) is None
