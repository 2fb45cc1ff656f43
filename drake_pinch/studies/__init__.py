"""Studies shipped with the package, each a sweep SPEC (``<name>.yaml``) and its figures
(:mod:`drake_pinch.studies.figures`): ``drake-pinch sweep --study NAME``."""


def draw_study(name, out):
    """Draws study `name`'s PNG maps and summary.md into `out` from its results.csv."""
    from .figures import draw_study as draw

    return draw(name, out)
