"""Figure scripts of the paper (one module per figure) and the house style (:mod:`.style`).

Every figure module exposes ``make_figure(...) -> matplotlib.figure.Figure`` (used by
the tests, which read the plotted numbers back from the Line2D objects) and
``main(argv) -> int`` with ``--out PREFIX`` (used by ``make figures``).
"""
