"""The hold report of Section 7's 3-D hand (drake_pinch.metrics.hold_report, from
drake_pinch.hold's metrics): the rest statistic it reports at the end sees the net motion of
the joints, not the encoder jitter; the object's drift is its COM speed at the end."""

import numpy as np
import pytest

from drake_pinch.settle import REST_WINDOW, rest_speed


def test_the_rest_statistic_sees_the_net_motion_not_the_encoder_jitter():
    """A joint whose true speed toggles by one encoder count per 1 ms sample (0.29 rad/s at
    0.0167°, the prototype's jitter) on top of a 0.004 rad/s drift: the instantaneous |q̇| is
    ~0.3 rad/s, the report's statistic (the mean over 0.1 s) is the drift within the 0.003 rad/s
    a sub-count oscillation can add (docs/section7.md)."""
    h, count = 1e-3, np.radians(0.0167)
    t = np.arange(0.0, 1.0, h)
    v = 0.004 + (count / h) * np.where(np.arange(len(t)) % 2 == 0, 1.0, -1.0)
    q = np.cumsum(v) * h  # the discrete plant: q_{n+1} = q_n + h v_{n+1}
    inst = rest_speed(t, q[:, None], v[:, None], 0.0)
    mean = rest_speed(t, q[:, None], v[:, None], REST_WINDOW)
    assert inst[-1] > 0.28
    assert mean[-1] == pytest.approx(0.004, abs=3e-3)
    # exactly the mean of the plant's velocities over the window's steps
    n = int(round(REST_WINDOW / h))
    assert mean[-1] == pytest.approx(abs(np.mean(v[-n:])), rel=1e-9)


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
