"""A Result is data only: its time series, scenario and status survive save/load unchanged."""

import numpy as np
import pytest

from drake_pinch.result import Result

pytestmark = pytest.mark.slow  # a 5 s hydroelastic run (shared with test_acceptance)


def test_result_save_load_round_trip(case, tmp_path):
    r = case("paper-parallel", gamma_deg=45.0)
    r.save(tmp_path)
    back = Result.load(tmp_path)
    for name in ("t", "finger_state", "object_state", "torque", "gamma", "f_d", "contacts",
                 "energy"):
        np.testing.assert_array_equal(getattr(back, name), getattr(r, name))
    assert back.scenario == r.scenario
    assert back.status == "ok" and back.initial_forces == r.initial_forces
    for name in ("status_time", "status_message", "wall_time_s", "gamma_ahead"):
        assert getattr(back, name) == getattr(r, name)
    # The summary is metrics' (metrics.save writes it): Result.save writes the data alone.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.npz"]
    assert not hasattr(back, "summary")


def test_a_result_saved_before_f_d_was_logged_loads(case, tmp_path):
    """A result.npz without the f_d array and gamma_ahead (written before they were logged)
    loads with the scenario's f_d and the look-ahead of its γ_s schedule, the only sources such
    a run had, and reports as the run it was: the same summary as the same run saved now."""
    import json

    from drake_pinch import metrics

    r = case("paper-parallel", gamma_deg=45.0)
    r.save(tmp_path / "now")
    with np.load(tmp_path / "now" / "result.npz") as z:
        arrays = {k: z[k] for k in z.files if k != "f_d"}
    meta = json.loads(str(arrays["meta"]))
    del meta["gamma_ahead"]
    arrays["meta"] = np.array(json.dumps(meta))
    (tmp_path / "old").mkdir()
    np.savez_compressed(tmp_path / "old" / "result.npz", **arrays)
    old = Result.load(tmp_path / "old")
    np.testing.assert_array_equal(old.f_d, r.scenario.controller.f_d)
    assert old.f_d.shape == r.t.shape and old.gamma_ahead == 0.0  # a constant γ_s
    assert metrics.summarize(old) == metrics.summarize(Result.load(tmp_path / "now"))
