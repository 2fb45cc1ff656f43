"""Studies shipped with the package, each a sweep SPEC (``<name>.yaml``) and its figures
(:mod:`drake_pinch.studies.figures`): ``drake-pinch sweep --study NAME``."""

#: The scenario fields each study's figures read per run. A field the SPEC does not vary is the
#: same in every run: the figures take it from the SPEC's base scenario (``base`` + ``set``).
FIELDS = {
    "roa": ("object.shape", "initial.contact_heights[0]", "initial.contact_heights[1]",
            "initial.relative_orientation_deg"),
    "roa_rolling": ("object.shape", "object.vertices", "initial.contact_heights[0]",
                    "initial.contact_heights[1]", "initial.relative_orientation_deg"),
    "robustness": ("object.mass", "tips.friction", "tips.hydroelastic_modulus"),
    "gains": ("controller.k_v", "controller.f_d"),
    "sensing": ("digital.sample_period", "digital.encoder_resolution_deg"),
    "section7": ("object.shape", "initial.contact_heights[0]", "initial.contact_heights[1]",
                 "initial.relative_orientation_deg"),
}


def draw_study(name, out, base=None):
    """Draws study `name`'s PNG maps and summary.md into `out` from its results.csv; the fields
    of FIELDS[name] that are no column of the table come from `base` (the SPEC's scenario)."""
    from .figures import draw_study as draw

    return draw(name, out, base)
