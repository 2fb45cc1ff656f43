"""Section 7's reproduction told by one rule: the report's verdict and reasons in summary.json,
`run --check`, reproduce --section 7's summary rows (drake_pinch.reproduce.section7) and the
quick look; the start of `run proto-* --gamma-deg G` is reproduce's; --only; the 3-D friction
cone of each tip."""

import json

import numpy as np
import pytest

from drake_pinch.cli import main
from drake_pinch.settle import REST_WINDOW


@pytest.mark.slow  # one 3 s prototype run (~10 s CPU)
def test_run_proto_cube_tells_one_verdict_and_the_3d_cone(tmp_path, capsys):
    from drake_pinch.figures.quicklook import quicklook_figure
    from drake_pinch.hold import hold_report
    from drake_pinch.metrics import summarize, verdict_reasons
    from drake_pinch.reproduce.section7 import case_row, case_scenario
    from drake_pinch.result import Result

    out = tmp_path / "cube45"
    code = main(["run", "proto-cube", "--gamma-deg", "45", "--duration", "3", "--check",
                 "--no-progress", "--out", str(out)])
    text, err = capsys.readouterr()
    sm = json.loads((out / "summary.json").read_text())
    assert (code == 0) == (sm["verdict"] == "reached") and code in (0, 4), err
    r = Result.load(out)
    # The start is reproduce's case for 45°: 10° above γ_s, split symmetrically.
    case = case_scenario("cube", 45.0)
    assert r.scenario.initial.relative_orientation_deg == case.initial.relative_orientation_deg
    assert r.scenario.initial.phi1_deg == case.initial.phi1_deg == -27.5
    # One rest statistic: the report's residual is the mean of the true (logged) joint speeds
    # over the last 0.1 s, and reproduce's end_mean_joint_speed is the same number.
    rest = [v for k, v in sm["equilibrium"].items() if k.startswith("joints at rest")]
    assert len(rest) == 1
    qd = r.finger_state[r.t > r.t[-1] - REST_WINDOW - 1e-9, 6:12]
    direct = np.max(np.abs(np.mean(qd[1:], axis=0)))
    assert rest[0]["residual"] == pytest.approx(direct, rel=1e-6)
    assert hold_report(r, sm)["end_mean_joint_speed"] == pytest.approx(direct, rel=1e-6)
    # One verdict: reproduce's row and the quick-look title say the report's.
    row = case_row(r)
    again = summarize(r)
    assert row["verdict"] == sm["verdict"] == again["verdict"]
    assert row["why"] == verdict_reasons(again)
    assert text.splitlines()[-2].startswith("verdict:")
    title = quicklook_figure(r, again).texts[0].get_text()
    assert f"verdict: {sm['verdict']}" in title and "Section 7" in title
    # The 3-D cone: the out-of-plane friction carries the object's weight (plane horizontal),
    # far inside the cone (mu = 1); the in-plane part alone is smaller than the whole.
    f = sm["final"]
    m, g = r.scenario.object.mass, 9.81
    assert abs(sum(f["tangential_force_out_of_plane"])) == pytest.approx(m * g, rel=0.05)
    for i in range(2):
        assert f["tangential_force_3d"][i] >= abs(f["tangential_force"][i]) - 1e-9
        assert 0 < f["cone_margin"][i] < 0.2 and f["slipping"][i] is False
    assert f["normal_force_3d"][0] == pytest.approx(1.0, abs=0.02)
    assert r.extras["contact_cone"].shape == (len(r.t), 10)


def test_reproduce_section7_only_names_unknown_cases_in_one_line(tmp_path, capsys):
    code = main(["reproduce", "--section", "7", "--only", "cube-0", "cube-7",
                 "--out", str(tmp_path / "r7")])
    _, err = capsys.readouterr()
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "'cube-7'" in err and "cube-0-joint1_at_joint" in err


@pytest.mark.slow  # one 1.5 s prototype case
def test_reproduce_section7_only_runs_just_those(tmp_path):
    from drake_pinch.reproduce.section7 import reproduce_section7

    out = tmp_path / "r7"
    got = reproduce_section7(out, duration=1.5, only=["cube-0"])
    assert list(got) == ["cube-0"]
    md = (out / "summary.md").read_text().splitlines()
    # the title names the plant the cases ran on (the presets' simulation.backend)
    assert md[0] == "# Section 7 in simulation (backend prototype)"
    header = [c.strip() for c in md[4].strip("|").split("|")]
    assert "verdict" in header and "why" in header
    assert len([ln for ln in md if ln.startswith("| cube")]) == 1
    assert (out / "fig19_cube.png").is_file() and not (out / "fig20_sphere.png").exists()
