"""The report's view stills: each ``[[views]]`` entry rendered as `radiosity render` renders it
(`radiosity.results.render.render_views`, the solution mode: the diffuse light read from the
solution, specular paths traced), at `STILL_WIDTH` pixels across (the view's own aspect, never
more than its own resolution) and `STILL_SAMPLES` samples per pixel.

`analyze` writes them (``radiosity analyze --no-stills`` and ``analyze_scene(..., stills=False)``
skip them) into the analyzed folder as ``OUT/views/NAME.exr`` (float32 linear RGB, luminance in
cd/m2 as Y) and ``OUT/views/NAME.png`` (tone-mapped), beside, not over, the full-resolution
``OUT/NAME.exr|png`` that ``radiosity render SCENE -o OUT`` writes. report.json ``views.NAME.still``
names them (``png``, ``exr`` relative to OUT, ``resolution``, ``samples``, ``mode``); where there
is none, ``views.NAME.skipped.still`` says why. The report embeds the PNG of this very analysis
(the one report.json names), never an image left by an earlier run.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

#: pixels across a still (its height from the view's aspect)
STILL_WIDTH = 480
#: samples per pixel of a still
STILL_SAMPLES = 8
#: the stills' folder in OUT
STILLS_FOLDER = "views"


def still_view(view):
    """The `scene.View` at the still's resolution: STILL_WIDTH across with the view's aspect
    (its own resolution where that is smaller)."""
    w, h = (int(x) for x in view.resolution)
    if w <= STILL_WIDTH:
        return view
    return dataclasses.replace(view, resolution=(STILL_WIDTH, max(1, round(h * STILL_WIDTH / w))))


def add_stills(scene, solution, out_dir, views: dict, *, render: bool = True, log=None) -> float:
    """Render the scene's views' stills into ``out_dir``/views and record each in ``views``
    (report.json's ``views``: {name: entry}, entries added where missing) as ``still``, or
    ``skipped.still`` with the reason; returns the seconds spent. ``render`` False
    (``--no-stills``) records the reason only."""
    from radiosity.scene.errors import InputError
    from radiosity.results.render import render_views

    t0 = time.perf_counter()
    entries = {v.name: views.setdefault(v.name, {}) for v in scene.views}
    if not render:
        for e in entries.values():
            e["still"] = None
            e.setdefault("skipped", {})["still"] = "analyze ran with --no-stills"
        return 0.0
    small = [still_view(v) for v in scene.views]
    folder = Path(out_dir) / STILLS_FOLDER
    try:
        paths = render_views(dataclasses.replace(scene, views=small), solution, folder,
                             samples=STILL_SAMPLES, direct="solution", indirect="solution", log=log)
    except InputError as exc:  # a view that cannot be rendered (its name is no file name, ...)
        for e in entries.values():
            e["still"] = None
            e.setdefault("skipped", {})["still"] = f"not rendered: {exc}"
        return time.perf_counter() - t0
    by_name = {p.stem: p for p in paths if p.suffix == ".png"}
    for v in small:
        png = by_name.get(v.name)
        entries[v.name]["still"] = {"png": f"{STILLS_FOLDER}/{v.name}.png", "exr": f"{STILLS_FOLDER}/{v.name}.exr",
                                    "resolution": [int(x) for x in v.resolution], "samples": STILL_SAMPLES,
                                    "mode": "solution"} if png is not None else None
    return time.perf_counter() - t0
