"""The scenario fields the 3-D hand of Section 7 reads (backends/prototype.py): the 3-D
objects, the hand's links against the fingers, and the deformable (FEM) tips."""

from __future__ import annotations

from ..schema import ScenarioError
from ..validation import positive
from .hydroelastic_config import HydroelasticConfig

#: Drake's discrete contact approximations under which a DeformableModel runs (SAP's family).
SAP_APPROXIMATIONS = ("sap", "lagged", "similar")


class PrototypeConfig(HydroelasticConfig):
    """The hydroelastic tips' fields (HydroelasticConfig) or, with tips.model "deformable",
    the FEM tips' fields; ``hand.com`` inside each link. No thickness bound: the 3-D objects
    carry the patch on their own faces."""

    three_d = True
    tip_models = ("hydroelastic", "deformable")

    @classmethod
    def check(cls, scenario) -> None:
        cls.check_tips(scenario)
        h, lengths = scenario.hand, scenario.fingers.lengths
        for i, (c, L) in enumerate(zip(h.com, lengths)):
            if c >= L:
                raise ScenarioError(
                    f"hand.com[{i}] = {c} m must lie inside link {i + 1} (length {L} m)")
        if scenario.tips.model == "deformable":
            cls._check_deformable(scenario)

    @staticmethod
    def _check_deformable(s) -> None:
        t, pc = s.tips, s.simulation.plant
        if not pc.time_step > 0 or pc.discrete_contact_approximation not in SAP_APPROXIMATIONS:
            raise ScenarioError(
                "tips.model 'deformable' needs a discrete plant with SAP: simulation.plant."
                "time_step > 0 and discrete_contact_approximation 'sap', 'lagged' or 'similar'")
        for name in ("fem_youngs_modulus", "fem_mass_density", "fem_resolution_hint",
                     "fem_core_fraction"):
            positive(getattr(t, name), f"tips.{name}")
        if not 0 <= t.fem_poissons_ratio < 0.5:
            raise ScenarioError(
                f"tips.fem_poissons_ratio must be in [0, 0.5), got {t.fem_poissons_ratio!r}")
        if not 0 <= t.fem_stiffness_damping:
            raise ScenarioError(f"tips.fem_stiffness_damping must be >= 0, got "
                                f"{t.fem_stiffness_damping!r}")
        if not t.fem_core_fraction < 1:
            raise ScenarioError(f"tips.fem_core_fraction must be < 1 (a fraction of "
                                f"tips.radius), got {t.fem_core_fraction!r}")
