"""A Result is data only: its time series, scenario and status survive save/load unchanged."""

import numpy as np
import pytest

from drake_pinch.result import Result

pytestmark = pytest.mark.slow  # a 5 s hydroelastic run (shared with test_acceptance)


def test_result_save_load_round_trip(case, tmp_path):
    r = case("paper-parallel", gamma_deg=45.0)
    r.save(tmp_path)
    back = Result.load(tmp_path)
    for name in ("t", "finger_state", "object_state", "torque", "gamma", "contacts", "energy"):
        np.testing.assert_array_equal(getattr(back, name), getattr(r, name))
    assert back.scenario == r.scenario
    assert back.status == "ok" and back.initial_forces == r.initial_forces
    for name in ("status_time", "status_message", "wall_time_s"):
        assert getattr(back, name) == getattr(r, name)
    # The summary is metrics' (metrics.save writes it): Result.save writes the data alone.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.npz"]
    assert not hasattr(back, "summary")
