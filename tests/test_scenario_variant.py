"""scenario.set_field / scenario_variant, the paper's transition written once, and the embedded
Drake configs (SimulatorConfig, MultibodyPlantConfig) with their deprecated YAML aliases."""

import pytest
from pydrake.systems.analysis import Simulator

from drake_pinch.backends.integrators import configure_simulator
from drake_pinch.gamma import PAPER_TRANSITION, gamma_at
from drake_pinch.scenario import (
    ScenarioError,
    load_scenario,
    parse_scenario,
    scenario_variant,
    set_field,
)
from drake_pinch.sim import build_diagram


def test_variant_is_a_validated_deep_copy():
    base = load_scenario("paper-halfdisk")
    v = scenario_variant(base, {"initial.contact_heights[1]": -0.002},
                         controller__gamma=PAPER_TRANSITION, simulation__plant__time_step=1e-3)
    assert v.initial.contact_heights == [0.004, -0.002]
    assert base.initial.contact_heights == [0.004, -0.004]
    assert v.simulation.plant.time_step == 1e-3 and base.simulation.plant.time_step == 4e-3
    assert v.controller.gamma == PAPER_TRANSITION and v.controller.gamma is not PAPER_TRANSITION
    v.controller.gamma.rate = 1.0  # the shared value is copied, never aliased
    assert PAPER_TRANSITION.rate == 10.0
    # The paper's transition, Section 6: 90° until 2 s, then (π/2) e^{-10 (t - 2)}.
    assert gamma_at(PAPER_TRANSITION, 1.9) == pytest.approx(1.5707963267948966)
    assert gamma_at(PAPER_TRANSITION, 2.1) == pytest.approx(1.5707963267948966 * 0.36787944117)
    with pytest.raises(ScenarioError, match="controller.f_d must be a positive number"):
        scenario_variant(base, controller__f_d=-1.0)


@pytest.mark.parametrize("path, message", [
    ("initial.contact_height", "'initial' has no field 'contact_height'; allowed here: "
                               "contact_heights, elbows"),
    ("initial.contact_heights[2]", "has 2 entries; allowed indices: 0..1"),
    ("simulation.plant.timestep", "'simulation.plant' has no field 'timestep'; allowed here: "
                                  "adjacent_bodies_collision_filters"),
    ("controller..f_d", "is not a field path"),
    ("nothing", "a scenario has no field 'nothing'; allowed here: controller, description"),
])
def test_unknown_path_names_the_path_and_what_is_allowed(path, message):
    with pytest.raises(ScenarioError) as e:
        set_field(load_scenario("paper-parallel"), path, 1.0)
    assert path in str(e.value) and message in str(e.value)


def test_deprecated_aliases_map_into_the_drake_configs():
    s = parse_scenario("simulation: {time_step: 0.002, accuracy: 1.0e-10}")
    assert s.simulation.plant.time_step == 0.002 and s.simulation.simulator.accuracy == 1e-10
    assert s.simulation.time_step is None and s.simulation.accuracy is None
    same = parse_scenario("simulation: {time_step: 0.002, plant: {time_step: 0.002}}")
    assert same.simulation.plant.time_step == 0.002
    with pytest.raises(ScenarioError, match="simulation.time_step .deprecated. = 0.002 and "
                                            "simulation.plant.time_step = 0.001 disagree"):
        parse_scenario("simulation: {time_step: 0.002, plant: {time_step: 0.001}}")
    with pytest.raises(ScenarioError, match="simulation.plant.time_step must be <= 0.01 s"):
        parse_scenario("simulation: {time_step: 0.02}")
    with pytest.raises(ScenarioError, match="integration_scheme 'rk45' is unknown; allowed: "
                                            "auto, bogacki_shampine3"):
        parse_scenario("simulation: {simulator: {integration_scheme: rk45}}")


def _applied_schemes(monkeypatch) -> list:
    """Records the integration_scheme of every SimulatorConfig the rolling backend applies
    (pybind hands back an IntegratorBase, which does not say its scheme)."""
    import drake_pinch.backends.integrators as integrators

    seen, apply = [], integrators.ApplySimulatorConfig

    def spy(config, simulator):
        seen.append(config.integration_scheme)
        return apply(config, simulator)

    monkeypatch.setattr(integrators, "ApplySimulatorConfig", spy)
    return seen


@pytest.mark.parametrize("accuracy, scheme", [(1e-8, "bogacki_shampine3"),
                                              (1e-9, "bogacki_shampine3"),
                                              (1e-10, "runge_kutta5")])
def test_rolling_auto_scheme_keeps_the_measured_choice(monkeypatch, accuracy, scheme):
    seen = _applied_schemes(monkeypatch)
    s = scenario_variant(load_scenario("paper-parallel"), simulation__backend="rolling",
                         simulation__accuracy=accuracy,
                         simulation__simulator__integration_scheme="auto")
    simulator = Simulator(build_diagram(s, log=False).diagram)
    integrator = configure_simulator(simulator, s)
    assert seen == [scheme]
    assert s.simulation.simulator.integration_scheme == "auto"  # the scenario is not changed
    assert integrator.get_target_accuracy() == accuracy
    assert integrator.get_maximum_step_size() == 0.01
    assert integrator.get_requested_minimum_step_size() == 1e-10
    assert integrator.get_throw_on_minimum_step_size_violation()
    assert not integrator.get_fixed_step_mode()


def test_explicit_scheme_is_applied(monkeypatch):
    seen = _applied_schemes(monkeypatch)
    s = scenario_variant(load_scenario("paper-parallel"), simulation__backend="rolling",
                         simulation__simulator__integration_scheme="runge_kutta3",
                         simulation__simulator__max_step_size=1e-3)
    integrator = configure_simulator(Simulator(build_diagram(s, log=False).diagram), s)
    assert seen == ["runge_kutta3"]
    assert integrator.get_maximum_step_size() == 1e-3
