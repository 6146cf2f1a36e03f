"""A sensor grid's heat map as a PNG (OUT/grids/NAME.png): the figure from plain arrays and
strings, so that it can be drawn in this process or in the helper process of
`radiosity.results.figure_process` (which imports only numpy, matplotlib and this module).

What goes on the map (the values, the colour bar's label, the statistics line) is chosen by
`radiosity.results.grids.heatmap_job`; this module only draws.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from raytrace.atomic import atomic_write


def write_png(path, image, extent, *, title: str, label: str, text: str) -> Path:
    """Draw and write (atomically) one heat map.

    path : the PNG's path. image : (nv, nu) float64, a lattice's values row by row from its v = 0
    edge (NaN: no point there), in ``label``'s unit. extent : (u length, v length) metres, the
    lattice's sides. title : the grid's name; label : the colour bar's; text : the statistics line
    under the plot. Returns the path.
    """
    # the figure on an Agg canvas, without pyplot (its import, a third of a second, is most of
    # matplotlib's cost here; the PNG is the same)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    lu, lv = extent
    fig = Figure(figsize=(6.4, 6.4 * max(0.35, min(1.6, lv / max(lu, 1e-9)))))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    im = ax.imshow(np.asarray(image, dtype=np.float64), origin="lower", extent=(0, lu, 0, lv), cmap="inferno",
                   interpolation="nearest")
    fig.colorbar(im, ax=ax, label=label, shrink=0.85)
    ax.set_xlabel("u (m)")
    ax.set_ylabel("v (m)")
    ax.set_title(title)
    fig.text(0.5, 0.01, text, ha="center", fontsize=8)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return atomic_write(path, lambda tmp: Path(tmp).write_bytes(buf.getvalue()))


def warm() -> None:
    """Import what `write_png` draws with and draw one small throwaway map (the fonts, the colour
    map, the PNG encoder loaded): the helper process does this while the solve runs."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(1.0, 1.0))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    fig.colorbar(ax.imshow(np.zeros((2, 2)), cmap="inferno"), ax=ax, label="lx")
    ax.set_title("warm")
    fig.savefig(io.BytesIO(), format="png", dpi=20)
