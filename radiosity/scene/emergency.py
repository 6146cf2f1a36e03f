"""EN 1838 escape routes and open (anti-panic) areas, as the scene gives them.

``[[escape_routes]]``::

    [[escape_routes]]
    name = "corridor"
    path = [[0.5, 2.0], [5.5, 2.0]]   # the centre line on the floor, [x, y] or [x, y, z] points
    width = 1.2                        # at most 2 m (EN 1838 4.2: wider routes are open areas
                                       # or several 2 m strips)
    spacing = 0.1                      # optional: stations along the centre line (default 0.1 m)
    requirements = { E_min = 1.0, ratio = 40 }  # optional; the band gets half of E_min

``[[open_areas]]``::

    [[open_areas]]
    name = "hall"
    polygon = [[0, 0], [10, 0], [10, 8], [0, 8]]   # on the floor
    border = 0.5                       # optional: the border left out (EN 1838 4.3)
    spacing = 0.5                      # optional: by EN 12464-1's rule from the longer side
    requirements = { E_min = 0.5, ratio = 40 }

The emergency light is the direct light of the luminaires with ``emergency = true`` only, each at
its ``emergency_factor`` of the flux (and its maintenance factor): `radiosity.results.emergency`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from radiosity.scene.table import Table, _missing, _vector, named_entries

#: EN 1838:2013 4.2 and 4.3
MAX_ROUTE_WIDTH = 2.0  # m
ROUTE_E_MIN = 1.0  # lux on the centre line
ROUTE_BAND_SHARE = 0.5  # the central band (half the width): at least half of E_min
OPEN_AREA_E_MIN = 0.5  # lux
OPEN_AREA_BORDER = 0.5  # m
OPEN_AREA_MIN_SIZE = 60.0  # m2: anti-panic lighting is required above this floor area
MAX_RATIO = 40.0  # max / min
#: stations along a route's centre line without ``spacing``, m
ROUTE_SPACING = 0.1


@dataclass(frozen=True)
class EscapeRoute:
    """path : (k, 2) plan m; levels : (k,) m along up or None (on the floor); width m;
    spacing m; E_min lux; ratio (max / min at most)."""

    name: str
    path: np.ndarray
    levels: np.ndarray | None
    width: float
    spacing: float
    E_min: float
    ratio: float


@dataclass(frozen=True)
class OpenArea:
    """outline : (k, 2) plan m; levels or None (on the floor); border m; spacing m or None."""

    name: str
    outline: np.ndarray
    levels: np.ndarray | None
    border: float
    spacing: float | None
    E_min: float
    ratio: float


def _requirements(t, e_min):
    if not t.has("requirements"):
        return e_min, MAX_RATIO
    r = Table(t.file, t.sub("requirements"), t.raw("requirements"))
    e = r.number("E_min", e_min, minimum=0.0)
    ratio = r.number("ratio", MAX_RATIO, minimum=1.0)
    r.finish()
    return e, ratio


def read_escape_routes(top, scale: float, up) -> list:
    from radiosity.scene.tasks import plan_axes

    up = np.asarray(up, dtype=np.float64) / np.linalg.norm(up)
    out = []
    for i, t, name in named_entries(top, "escape_routes", "route", "escape route"):
        path = t.raw("path") if t.has("path") else _missing(t, "path")
        if not isinstance(path, list) or len(path) < 2:
            raise t.error("path", "expected a list of at least 2 points [x, y] or [x, y, z]")
        n = len(path[0]) if isinstance(path[0], list) else 0
        if n not in (2, 3) or any(not isinstance(p, list) or len(p) != n for p in path):
            raise t.error("path", "expected points of 2 numbers [x, y] or of 3 [x, y, z], all alike")
        pts = np.array([_vector(t, "path", p, n) for p in path]) * scale
        if n == 2:
            if not np.allclose(up, [0, 0, 1.0]):
                raise t.error("path", "plan points [x, y] need up = [0, 0, 1]: give [x, y, z] points")
            plan, levels = pts, None
        else:
            e1, e2 = plan_axes(up)
            plan, levels = np.stack([pts @ e1, pts @ e2], axis=1), pts @ up
        seg = np.linalg.norm(np.diff(plan, axis=0), axis=1)
        if np.any(seg <= 0):
            raise t.error("path", "two consecutive points are the same")
        width = (t.number("width") if t.has("width") else _missing(t, "width")) * scale
        if not 0 < width <= MAX_ROUTE_WIDTH + 1e-9:
            raise t.error("width", f"{width:g} m is outside (0, {MAX_ROUTE_WIDTH:g}] m: EN 1838 routes are at "
                          "most 2 m wide (a wider one is an open area or several strips)")
        spacing = t.number("spacing", ROUTE_SPACING / scale) * scale
        if spacing <= 0:
            raise t.error("spacing", "must be positive")
        e_min, ratio = _requirements(t, ROUTE_E_MIN)
        t.finish()
        out.append(EscapeRoute(name=name, path=plan, levels=levels, width=width, spacing=spacing,
                               E_min=e_min, ratio=ratio))
    return out


def read_open_areas(top, scale: float, up) -> list:
    from radiosity.scene.tasks import read_plan_polygon

    out = []
    for i, t, name in named_entries(top, "open_areas", "open-area", "open area"):
        if not t.has("polygon"):
            raise t.error("polygon", "is required")
        outline, levels = read_plan_polygon(t, "polygon", scale, up)
        border = t.number("border", OPEN_AREA_BORDER / scale, minimum=0.0) * scale
        spacing = t.number("spacing", None)
        if spacing is not None:
            if spacing <= 0:
                raise t.error("spacing", "must be positive")
            spacing *= scale
        e_min, ratio = _requirements(t, OPEN_AREA_E_MIN)
        t.finish()
        out.append(OpenArea(name=name, outline=outline, levels=levels, border=border, spacing=spacing,
                            E_min=e_min, ratio=ratio))
    return out
