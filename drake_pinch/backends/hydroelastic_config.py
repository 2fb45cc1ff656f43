"""The scenario fields the MultibodyPlant tips read (backends/hydroelastic.py): the
compliant-hydroelastic tip spheres, their mesh and the cost of meshing them."""

from __future__ import annotations

import math

from ..schema import SHAPES_3D, ScenarioError
from ..validation import positive
from . import BackendConfig

#: An object thinner than this (m, z extent) is narrower than the hydroelastic contact patch
#: (radius ~6.6 mm at f_d = 4 N with the default tips, docs/design.md): the patch runs off its
#: faces and the contact law no longer holds.
MIN_OBJECT_THICKNESS = 0.013
#: Tetrahedra of one soft tip's mesh: 8**7 ≈ 2.1e6 (refinement level 6, see tip_tetrahedra),
#: 1/64 of level 8 (Drake's cap, 1.3e8), which took 3.4 GB: ~55 MB.
MAX_TIP_TETRAHEDRA = 8**7


def tip_tetrahedra(radius: float, resolution_hint: float) -> int:
    """Estimated tetrahedra in Drake's mesh of a compliant-hydroelastic sphere.

    Drake meshes a soft sphere by refining an octahedron of 8 tetrahedra L times, each time
    splitting every tetrahedron into 8 (the dense strategy, interior vertices included), so it
    has 8**(L + 1) tetrahedra. L is the smallest level whose equator chords (4·2**L of them)
    are no longer than the hint e: L = ceil(log2(π / asin(e / 2r))) - 2, at least 0, capped
    at 8 (Drake's geometry/proximity/make_sphere_mesh.h). r = 10 mm, e = 2.5 mm: L = 3, 4096.
    """
    e = min(resolution_hint, 2 * radius)
    level = math.ceil(math.log2(math.pi / math.asin(e / (2 * radius)))) - 2
    return 8 ** (min(max(level, 0), 8) + 1)


class HydroelasticConfig(BackendConfig):
    """tips.hydroelastic_modulus, resolution_hint, relaxation_time; the planar object's
    thickness against the contact patch; the tip mesh's size."""

    @classmethod
    def check_tips(cls, scenario) -> None:
        t = scenario.tips
        for name in ("hydroelastic_modulus", "resolution_hint", "relaxation_time"):
            positive(getattr(t, name), f"tips.{name}")

    @classmethod
    def check(cls, scenario) -> None:
        cls.check_tips(scenario)
        o = scenario.object
        if o.shape not in SHAPES_3D and o.thickness < MIN_OBJECT_THICKNESS:
            raise ScenarioError(
                f"object.thickness {o.thickness:g} m is thinner than the hydroelastic contact "
                f"patch (~{MIN_OBJECT_THICKNESS * 1e3:.0f} mm across, docs/design.md): use at "
                f"least {MIN_OBJECT_THICKNESS:g} m")

    @classmethod
    def check_cost(cls, scenario, hint: str) -> None:
        t = scenario.tips
        n = tip_tetrahedra(t.radius, t.resolution_hint)
        if n > MAX_TIP_TETRAHEDRA:
            smallest = 2 * t.radius * math.sin(math.pi / 2**8)  # level 6
            raise ScenarioError(
                f"tips.resolution_hint {t.resolution_hint:g} m meshes each tip with "
                f"~{n:.2g} tetrahedra, more than the limit of {MAX_TIP_TETRAHEDRA:.2g}: use "
                f"at least {smallest:.3g} m for tips.radius {t.radius:g} m{hint}")
