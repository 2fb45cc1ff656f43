"""Studies shipped with the package, each a sweep SPEC (``<name>.yaml``) and its figures
(:mod:`drake_pinch.studies.figures`): ``drake-pinch sweep --study NAME``."""


def draw_study(name, out, base=None):
    """Draws study `name`'s PNG maps and summary.md into `out` from its results.csv; the fields
    of sweep.STUDY_FIELDS[name] that are no column of the table come from `base` (the SPEC's
    scenario)."""
    from .figures import draw_study as draw

    return draw(name, out, base)
