"""The preset scenarios hold the paper's Section 6 values, and a scenario survives YAML."""

import pytest
from pydrake.common.yaml import yaml_dump_typed

from drake_pinch.scenario import load_scenario, parse_scenario, preset_names

PAPER = ["paper-parallel", "paper-trapezoid", "paper-halfdisk", "paper-disk"]


@pytest.mark.parametrize("preset", PAPER)
def test_paper_presets_hold_section_6_values(preset):
    s = load_scenario(preset)
    assert preset in preset_names() and s.name == preset
    assert s.object.shape == preset.removeprefix("paper-")
    # f_d = 4 N, k_v = 0.005 N m s/rad, φ2(0) - φ1(0) = 95°, θ_o(0) = 0, 2 N per tip at start.
    assert (s.controller.f_d, s.controller.k_v) == (4.0, 0.005)
    assert s.initial.relative_orientation_deg == 95.0 and s.initial.object_angle_deg == 0.0
    assert s.initial.force == 2.0


@pytest.mark.parametrize("preset", PAPER)
def test_yaml_round_trip(preset):
    s = load_scenario(preset)
    s.controller.gamma.kind, s.controller.gamma.gamma_deg = "constant", 12.5
    s.simulation.backend, s.simulation.duration = "rolling", 1.25
    back = parse_scenario(yaml_dump_typed(s), "round trip")
    assert back == s
