"""The reproductions of the paper's simulations: ``section6`` (``drake-pinch reproduce``, the
planar cases of Section 6 and their Figs. 2-16) and ``section7`` (``drake-pinch reproduce
--section 7``, the prototype hand's cases, ablation and Figs. 19-26). Each runs its cases on
the runner's local pool (drake_pinch.sweep), keeps each Result under OUT/cases/ and hands the
loaded Results to its figures (drake_pinch.figures) and its summary tables.
"""
