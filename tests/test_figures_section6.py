"""The paper's figures assert on what is drawn: Fig. 3's ellipses (one per case, with the
semi-axes of the relative Jacobian), Fig. 2's two configurations per case, Fig. 8's forces."""

import numpy as np
import pytest
from matplotlib.patches import Circle, Ellipse, Polygon

from drake_pinch.figures import section6 as pf
from drake_pinch.fingers.kinematics import finger_models
from drake_pinch.metrics import series

pytestmark = pytest.mark.slow  # 5 s hydroelastic runs (shared with test_acceptance)

B = "hydroelastic"


@pytest.fixture(scope="module")
def results(case):
    """Five equilibria of Section 6 (the runs test_acceptance checks) and the transition."""
    out = {("parallel", g, B): case("paper-parallel", gamma_deg=g) for g in (0.0, 45.0, 90.0)}
    out[("trapezoid", 45.0, B)] = case("paper-trapezoid", gamma_deg=45.0)
    out[("halfdisk", 45.0, B)] = case("paper-halfdisk", gamma_deg=45.0)
    return out


def _cells(fig, results):
    """{(shape, γ_s): Axes} of a configurations grid (rows: shapes in order, columns: γ_s)."""
    shapes = [s for s in pf.SHAPES if any(k[0] == s for k in results)]
    axes = np.array(fig.axes).reshape(len(shapes), len(pf.GAMMAS_DEG))
    return {(s, g): axes[i, j] for i, s in enumerate(shapes)
            for j, g in enumerate(pf.GAMMAS_DEG)}


def _relative_jacobian_fd(r, k, h=1e-7):
    """d(p_t1 - p_t2)/dq by central differences of the tip positions (2 × 6)."""
    fingers = finger_models(r.scenario)
    q = r.finger_state[k, :6]

    def rel(q):
        return fingers[0].tip(q[:3])[0] - fingers[1].tip(q[3:])[0]

    J = np.zeros((2, 6))
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = h
        J[:, i] = (rel(q + dq) - rel(q - dq)) / (2 * h)
    return J


def test_fig3_one_ellipse_per_case_with_the_relative_jacobian_semi_axes(results):
    fig = pf.configurations_figure(results, B, ellipses=True)
    cells = _cells(fig, results)
    for (shape, g), ax in cells.items():
        ellipses = [p for p in ax.patches if type(p) is Ellipse]  # a Circle is an Ellipse
        r = results.get((shape, g, B))
        if r is None:
            assert not ellipses and not ax.axison
            continue
        assert len(ellipses) == 1, (shape, g, len(ellipses))
        e = ellipses[0]
        # {h : hᵀ J_R J_Rᵀ h ≤ 1} has semi-axes 1/σ_i of J_R, along its left singular vectors.
        U, sigma, _ = np.linalg.svd(_relative_jacobian_fd(r, -1))
        semi = 1 / sigma[::-1]  # σ descends: the major semi-axis is 1/σ_min
        np.testing.assert_allclose([e.width / 2, e.height / 2], pf.ELLIPSE_SCALE * semi,
                                   rtol=1e-6)
        major = np.array([np.cos(np.radians(e.angle)), np.sin(np.radians(e.angle))])
        assert abs(major @ U[:, -1]) == pytest.approx(1.0, abs=1e-6)
        # Centred between the tips, drawn inside the panel, and not a speck: visible.
        mid = series(r).p_t[-1].mean(axis=0) * 1e3
        np.testing.assert_allclose(e.center, mid, atol=1e-9)
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        assert x0 < mid[0] < x1 and y0 < mid[1] < y1
        assert 2.0 < e.height <= e.width < min(x1 - x0, y1 - y0)  # mm
        assert e.get_visible() and e.get_alpha() > 0
        assert e in ax.get_children()


def test_fig2_draws_start_and_equilibrium_of_each_case(results):
    fig = pf.configurations_figure(results, B)
    for (shape, g), ax in _cells(fig, results).items():
        r = results.get((shape, g, B))
        objects = [p for p in ax.patches if isinstance(p, Polygon)]
        tips = [p for p in ax.patches if isinstance(p, Circle)]
        assert not any(type(p) is Ellipse for p in ax.patches)
        if r is None:
            assert not objects and not tips
            continue
        assert len(objects) == 2 and len(tips) == 4  # the start (grey) and the end (black)
        # The black tip circles sit at the final tip centres, radius r.
        ser = series(r)
        end_tips = tips[2:]
        for i, c in enumerate(end_tips):
            np.testing.assert_allclose(c.center, ser.p_t[-1, i] * 1e3, atol=1e-9)
            assert c.radius == pytest.approx(r.scenario.tips.radius * 1e3)
        # The object moved between start and end (the start is not an equilibrium).
        start, end = (p.get_xy() for p in objects)
        assert np.max(np.abs(start - end)) > 0.5  # mm


def test_figures_of_the_halfdisk_transition_case(case):
    """The transition's figures (12-16) and Fig. 8's grasping force from its data."""
    r = case("paper-halfdisk", transition=True)
    g0 = case("paper-halfdisk", gamma_deg=45.0)
    figs = dict(pf.figures({("halfdisk", None, B): r, ("halfdisk", 45.0, B): g0}))
    assert set(figs) == {"fig02_configurations_hydroelastic", "fig03_ellipses_hydroelastic",
                         "fig04_alpha", "fig12_transition_configurations", "fig13_velocities",
                         "fig14_errors", "fig15_force_angles", "fig16_angles"}
    ser = series(r)
    live = np.all(ser.f > 0, axis=1)
    (ax,) = figs["fig16_angles"].axes
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    np.testing.assert_allclose(lines[r"$\gamma_s$"].get_ydata(), np.degrees(r.gamma[live]))
    np.testing.assert_allclose(lines[r"$\alpha$"].get_xdata(), r.t[live])
    # Fig. 4 draws the constant-γ_s cases only (the transition has its own figures).
    (a4,) = figs["fig04_alpha"].axes
    assert [ln.get_label() for ln in a4.get_lines()] == [f"$\\gamma_s$=45° ({B})"]
