"""drake_pinch.studies.figures: the studies' maps and summary.md from a sweep's results.csv.

The runs are the rolling model's (lsoda, ~0.1 s each): the parallel object from two starts
inside Section 5's region (φ2(0) − φ1(0) = 15° and 95°, both tips on the object) and the same
two with tip 1 placed 30 mm above the COM of a 40 mm tall object (no start pose). By Section 5
the first two converge to the manifold: after 4 s within the study's "near rest" bounds and
φ2 − φ1 within a degree of eq. (27)."""

import math

import pytest
from conftest import cli_err, one_line_exit_2

from drake_pinch.cli import main
from drake_pinch.studies.figures import NEAR_FORCE_N, NEAR_SPEED, START_CLASSES
from drake_pinch.sweep import read_table

SPEC = """
name: small_roa_rolling
study: roa_rolling
base: paper-parallel
set:
  simulation.backend: rolling
  simulation.simulator.integration_scheme: lsoda
  simulation.duration: 4.0
  simulation.log_period: 0.01
  controller.gamma.gamma_deg: 0.0
axes:
  - {path: "initial.contact_heights[0]", values: [0.004, 0.03]}
  - zip:
      - {path: initial.relative_orientation_deg, values: [15.0, 95.0]}
      - {path: initial.phi1_deg, values: [-7.5, -47.5]}
"""


def test_roa_rolling_maps_the_starts_by_class_with_the_object_from_the_base(tmp_path, capsys):
    """The SPEC varies neither the object's shape nor its vertices (no such columns): the
    figures take them from the base. Its summary.md row counts what the runs did."""
    spec = tmp_path / "spec.yaml"
    spec.write_text(SPEC)
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--jobs", "1", "--out", str(out)]) == 0
    rows = read_table(out / "results.csv")
    assert "object.shape" not in rows[0] and len(rows) == 4
    for r in rows:
        if r["initial.contact_heights[0]"] == 0.03:
            assert r["status"] == "error" and "misses the object" in r["message"]
        else:
            assert r["status"] == "ok"
            assert abs(r["res_fc_N"]) <= NEAR_FORCE_N and r["res_qdot_rad_s"] <= NEAR_SPEED
            assert abs(r["eq27_error_deg"]) < 1.0
    assert (out / "roa_rolling_parallel.png").stat().st_size > 10_000
    table = (out / "summary.md").read_text().splitlines()
    head = next(line for line in table if line.startswith("| object"))
    row = next(line for line in table if line.startswith("| parallel"))
    counts = dict(zip([c.strip() for c in head.strip("|").split("|")],
                      [c.strip() for c in row.strip("|").split("|")], strict=True))
    assert counts["runs"] == "4" and counts["no start"] == "2"
    assert sum(int(counts[c]) for c in START_CLASSES) == 4
    # the two that hold: near rest (4 s is short of the report's rest tolerances on this model)
    assert int(counts["holding, near rest"]) + int(counts["static grasp"]) == 2
    # the slip counts: the runs whose peak force angle lies outside atan(μ)
    for mu in (0.3, 0.5, 1.0):
        n = sum(1 for r in rows if r["status"] == "ok"
                and r["max_force_angle_after_10ms_deg"] > math.degrees(math.atan(mu)))
        assert counts[f"would slip at μ = {mu:g}"] == str(n)


@pytest.mark.parametrize("axis, label", [
    ("{path: initial.contact_heights, values: [[0.004, -0.004], [0.0, 0.0]]}",
     "axes[0] ('initial.contact_heights') varies 'initial.contact_heights[0]'"),
    ("{path: \"initial.contact_heights[-2]\", values: [0.004, 0.0]}",
     "axes[0] ('initial.contact_heights[-2]') varies 'initial.contact_heights[0]'"),
], ids=["whole list", "other spelling"])
def test_a_study_field_varied_under_another_path_is_refused(tmp_path, capsys, no_run, axis,
                                                            label):
    """The figures read initial.contact_heights[0] per run; an axis that varies it under
    another path would leave them the base's value: refused before any run."""
    spec = tmp_path / "spec.yaml"
    spec.write_text(SPEC.replace('  - {path: "initial.contact_heights[0]", values: [0.004, 0.03]}',
                                 f"  - {axis}"))
    one_line_exit_2(*cli_err(capsys, ["sweep", str(spec), "--out", str(tmp_path / "o")]),
                    f"{label}, which the 'roa_rolling' figures read per run")
    assert not (tmp_path / "o").exists()


def test_every_study_names_the_fields_its_figures_read():
    """STUDY_FIELDS has one entry per shipped study and each field exists on the scenario (the
    shipped SPECs pass the check of their axes in test_sweep's expansion of every study)."""
    from drake_pinch.fields import field_key
    from drake_pinch.scenario import load_scenario
    from drake_pinch.sweep import STUDY_FIELDS, study_names

    assert set(STUDY_FIELDS) == set(study_names())
    s = load_scenario("paper-parallel")
    for fields in STUDY_FIELDS.values():
        for path in fields:
            field_key(s, path)


SECTION7 = """
name: small_section7
study: section7
base: proto-cube
set:
  controller.gamma.gamma_deg: 45.0
  simulation.duration: 2.0
  initial.relative_orientation_deg: 55.0
  initial.phi1_deg: -27.5
axes:
  - zip:
      - {path: "initial.contact_heights[0]", values: [0.0, 0.005]}
      - {path: "initial.contact_heights[1]", values: [0.0, -0.005]}
"""


def test_section7_maps_and_summary_of_the_3d_hand(tmp_path):
    """Two starts of the 3-D hand (gravity, the 1 kHz loop) 10° above γ_s = 45°, with equal
    and 10 mm apart contact heights: after 2 s φ2 − φ1 is within the study's 2° of γ_s ("roughly
    achieved", Section 7) and eq. (27) within the report's 0.3°; summary.md's tables hold the
    runs' own final values, one row per height difference."""
    from drake_pinch.studies.figures import ROUGHLY_DEG

    spec = tmp_path / "spec.yaml"
    spec.write_text(SECTION7)
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--jobs", "1", "--out", str(out)]) == 0
    rows = sorted(read_table(out / "results.csv"), key=lambda r: r["index"])
    errors = [r["rel_orientation_deg"] - r["gamma_s_deg"] for r in rows]
    assert all(r["status"] == "ok" for r in rows)
    assert max(abs(e) for e in errors) <= ROUGHLY_DEG
    assert max(abs(r["eq27_error_deg"]) for r in rows) <= 0.3
    md = (out / "summary.md").read_text()
    assert "## cube (2 runs of 2 s ended ok, 0 did not; γ_s = 45°)" in md
    table = md.split("Final φ2 − φ1 − γ_s [deg]")[1].split("Eq. (27)")[0]
    for dh, e in zip(("0", "10"), errors, strict=True):
        assert f"| {dh} | {e:.3g} |" in table
    for name in ("section7_cube_orientation_error.png", "section7_cube_eq27_residual.png"):
        assert (out / name).stat().st_size > 10_000
