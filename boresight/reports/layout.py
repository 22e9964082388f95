"""Figure layout shared by the report figures: a constrained-layout ``Figure`` made without pyplot (nothing
stays open; a notebook shows each figure once, as the cell's value) and a grid of panels."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

__all__ = ["new_figure", "panel_grid"]


def new_figure(w: float = 6.4, h: float = 4.8, **kw) -> Figure:
    """A constrained-layout figure of ``w`` x ``h`` inches."""
    return Figure(figsize=(w, h), layout="constrained", **kw)


def panel_grid(n: int, ncols: int, w_each: float = 4.2, h_each: float = 3.6, **kw):
    """``(figure, axes)``: ``n`` panels on rows of at most ``ncols`` (``w_each`` x ``h_each`` inches each),
    the unused panels of the last row hidden; ``kw`` go to ``Figure.subplots`` (e.g. ``sharey``)."""
    ncols = max(1, min(ncols, n))
    nrows = int(np.ceil(n / ncols)) if n else 1
    fig = new_figure(w_each * ncols, h_each * nrows)
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False, **kw).ravel())
    for ax in axes[n:]:
        ax.set_visible(False)
    return fig, axes
