"""The summary of a run and its JSON form (metrics owns both), and the relations of Section 4:
written once, read by the equilibrium report (last sample) and the settling time (whole run)."""

import json
import math

import numpy as np
import pytest

from drake_pinch import metrics
from drake_pinch.result import Result

pytestmark = pytest.mark.slow  # 5 s hydroelastic runs (shared with test_acceptance)


def _json(x):
    return json.loads(json.dumps(x, allow_nan=False))


def test_summary_save_load_round_trip(case, tmp_path):
    r = case("paper-parallel", gamma_deg=45.0)
    summary = metrics.save(r, tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.npz", "summary.json"]
    assert summary == metrics.summarize(r)
    back = metrics.load_summary(tmp_path)
    assert back == _json(summary)
    for key in ("scenario", "backend", "status", "status_time", "duration", "wall_time_s",
                "real_time_factor", "max_force_angle_deg", "equilibrium", "final"):
        assert key in back
    for key in ("contact_force", "normal_force", "tangential_force", "deformation", "alpha_deg",
                "phi0_deg", "relative_orientation_deg", "gamma_s_deg", "beta_deg",
                "parallelism_deg", "max_joint_speed", "max_object_speed"):
        assert key in back["final"]
    assert back["scenario"] == r.scenario.name and back["duration"] == pytest.approx(5.0)
    # Without summary.json, the summary is recomputed from result.npz: the same numbers.
    (tmp_path / "summary.json").unlink()
    assert _json(metrics.load_summary(tmp_path)) == back
    assert _json(metrics.summarize(Result.load(tmp_path))) == back


def test_summary_json_is_strict():
    """NaN and inf (an angle after a lost contact) are written as null, at any depth."""
    nan, inf = float("nan"), float("inf")
    out = metrics.finite({"a": nan, "b": [1.0, -inf, (2.0, nan)], "c": {"d": inf, "e": "x"}})
    assert out == {"a": None, "b": [1.0, None, [2.0, None]], "c": {"d": None, "e": "x"}}
    json.dumps(out, allow_nan=False)


def _check_relations(r):
    rels = metrics.relations(r)
    report = metrics.equilibrium_report(r)
    assert list(report) == [rel.name for rel in rels]
    for rel in rels:
        assert rel.residual.shape == r.t.shape
        entry = report[rel.name]
        assert entry["residual"] == rel.residual[-1] or (
            math.isnan(entry["residual"]) and math.isnan(rel.residual[-1]))
        assert entry["ok"] == (abs(rel.residual[-1]) <= rel.tolerance)
        assert entry["tolerance"] == rel.tolerance
    holds = np.all([rel.holds for rel in rels], axis=0)
    t_s = metrics.settling_time(r)
    # A settling time needs the report to pass (and more: drake_pinch.settle, test_settle),
    # and is the first time after which every relation of the report holds at every sample.
    assert t_s is None or all(v["ok"] for v in report.values())
    if t_s is not None:
        k = int(np.searchsorted(r.t, t_s))
        assert r.t[k] == t_s
        assert holds[k:].all()
        assert k == 0 or not holds[k - 1]
    summary = metrics.summarize(r)
    assert summary["settling_time"] == t_s
    assert summary["equilibrium"] == metrics.finite(report)
    return rels, t_s


def test_report_and_settling_time_agree_on_a_settled_run(case):
    r = case("paper-parallel", gamma_deg=45.0)
    rels, t_s = _check_relations(r)
    # The parallel object settles within ~1 s on the hydroelastic tips (measured 0.88 s).
    assert t_s is not None and 0.1 < t_s < 2.0
    names = [rel.name for rel in rels]
    assert names[0] == "t1t2 parallel to c1c2" and names[-1] == "joints at rest: max |qdot|"
    ser = metrics.series(r)
    np.testing.assert_array_equal(rels[1].residual, ser.f_c[:, 0] - r.scenario.controller.f_d)
    np.testing.assert_array_equal(rels[3].residual, np.degrees(ser.residual27[:, 0]))
    # The hydroelastic backend's tolerances: no (24) check (its Δx is a patch depth).
    assert not any("(24)" in n for n in names)
    assert rels[0].tolerance == 0.1 and rels[3].tolerance == 0.2


def test_report_and_settling_time_agree_on_an_unsettled_run(case):
    """The half-disk transition ends 0.58° off eq. (27) (see test_acceptance): the report
    fails that relation, and so there is no settling time."""
    r = case("paper-halfdisk", transition=True)
    rels, t_s = _check_relations(r)
    assert t_s is None
    failing = [rel.name for rel in rels if not rel.holds[-1]]
    assert any("(27)" in n for n in failing), failing


def test_the_first_sample_of_the_discrete_plant_has_no_contact(case):
    """Drake's discrete contact results are empty at t = 0: sample 0 has f = λ = 0 and no
    contact point. series marks it without contact (contact geometry NaN, and every quantity
    built on it); the relations do not hold there; the summary is finite where it should be."""
    r = case("paper-parallel", gamma_deg=45.0)
    ser = metrics.series(r)
    assert np.all(ser.f[0] == 0)
    for q in (ser.c[0], ser.n[0], ser.dx[0], ser.alpha[0], ser.phi0[0], ser.beta[0],
              ser.residual27[0], ser.parallelism[0], ser.force_angle[0]):
        assert np.all(np.isnan(q))
    assert np.all(np.isfinite(ser.alpha[1:])) and np.all(np.isfinite(ser.c[1:]))
    rels = metrics.relations(r, ser)
    assert not np.all([rel.holds[0] for rel in rels])
    sm = metrics.summarize(r)
    assert math.isfinite(sm["max_force_angle_deg"]) and math.isfinite(sm["final"]["alpha_deg"])


def test_after_a_lost_contact_the_values_that_no_longer_exist_are_null():
    """μ = 0.05 on the trapezoid: both tips are squeezed off (test_bad_input). At the last
    sample neither tip touches (f = 0): its deformation, β, force angle, and α, φ0 and the
    parallelism are null (not the −89.5° and −22 mm of a stale geometry), the relations built
    on them are null and FAIL, the forces are the zeros they are, and the verdict says the run
    stopped."""
    from drake_pinch.scenario import parse_scenario
    from drake_pinch.sim import simulate

    r = simulate(parse_scenario("name: slippery\nobject: {shape: trapezoid}\n"
                                "tips: {friction: 0.05}\n"
                                "simulation: {duration: 3, progress: false}\n"))
    assert r.status == "grasp_lost"
    sm = _json(metrics.summarize(r))
    f = sm["final"]
    assert f["contact_force"] == [0.0, 0.0]
    assert f["deformation"] == [None, None] and f["beta_deg"] == [None, None]
    assert f["force_angle_deg"] == [None, None]
    assert f["alpha_deg"] is None and f["phi0_deg"] is None and f["parallelism_deg"] is None
    assert f["relative_orientation_deg"] is not None  # the fingers still exist
    eq = sm["equilibrium"]
    assert eq["t1t2 parallel to c1c2"] == {**eq["t1t2 parallel to c1c2"], "residual": None,
                                           "ok": False}
    assert all(v["residual"] is None and not v["ok"] for k, v in eq.items() if "(2" in k)
    assert eq["f_c1 = f_d"]["residual"] == pytest.approx(-4.0)
    report = metrics.format_report(sm)
    assert "phi0 = n/a" in report and "dx = n/a, n/a mm" in report
    assert report.splitlines()[-1].startswith("verdict: the run stopped early: grasp_lost at t = ")
