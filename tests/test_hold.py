"""drake_pinch.hold: the hold metrics (object drop, tip slip, friction cone, settled sample)."""

import numpy as np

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
