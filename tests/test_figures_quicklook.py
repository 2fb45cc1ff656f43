"""The quick look of one run: four panels drawn from the run's own series."""

import numpy as np
import pytest
from PIL import Image

from drake_pinch.figures.quicklook import quicklook, quicklook_figure
from drake_pinch.metrics import series

pytestmark = pytest.mark.slow  # a 5 s hydroelastic run (shared with test_acceptance)


def test_quicklook_panels_show_the_run(case, tmp_path):
    r = case("paper-parallel", gamma_deg=45.0)
    ser = series(r)
    live = np.all(ser.f > 0, axis=1)
    fig = quicklook_figure(r)
    forces, angles, speeds, force_angles = fig.axes
    lines = {ln.get_label(): ln for ln in forces.get_lines()}
    np.testing.assert_array_equal(lines["$f_{c1}$"].get_xdata(), r.t[live])
    np.testing.assert_array_equal(lines["$f_{c2}$"].get_ydata(), ser.f_c[live, 1])
    # f_d as its source port gave it (logged): here the scenario's constant 4 N
    np.testing.assert_array_equal(lines["$f_d$"].get_ydata(), r.f_d)
    assert np.all(r.f_d == r.scenario.controller.f_d)
    lines = {ln.get_label(): ln for ln in angles.get_lines()}
    np.testing.assert_allclose(lines[r"$\phi_2-\phi_1$"].get_ydata(), np.degrees(ser.rel))
    # The run ends with φ2 - φ1 = γ_s (parallel faces, Remark 3).
    assert lines[r"$\phi_2-\phi_1$"].get_ydata()[-1] == pytest.approx(45.0, abs=0.2)
    assert len(speeds.get_lines()) == 6
    np.testing.assert_array_equal(speeds.get_lines()[3].get_ydata(), ser.qdot[:, 3])
    assert len(force_angles.get_lines()) == 4
    assert f"{r.backend} backend (ok)" in fig.texts[0].get_text()
    png = quicklook(r, tmp_path / "q.png")
    assert Image.open(png).size == (1210, 825)  # 11 × 7.5 in at 110 dpi
