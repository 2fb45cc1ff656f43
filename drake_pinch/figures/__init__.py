"""Figures of loaded Results, drawn on ``matplotlib.figure.Figure`` (no pyplot, no global
backend): ``section6`` (the paper's Figs. 2-16), ``section7`` (Figs. 19-26 of the prototype
hand in simulation) and ``quicklook`` (the one PNG of each ``drake-pinch run``). They load
and run nothing: the reproductions (drake_pinch.reproduce) and the CLI hand them Results.
"""
