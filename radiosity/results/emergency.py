"""Emergency lighting to EN 1838:2013: escape routes and open (anti-panic) areas.

The light on battery is the direct light of the luminaires with ``emergency = true`` only: each
luminaire's straight light (its photometry, shadowed by the scene: an obstacle between the
luminaire and the floor counts) times its ``emergency_factor`` (the fraction of its flux on
battery), its maintenance factor and its colour's luminous value; the normal lighting's dimming
does not apply (it is off). Reflected light is not counted (EN 1838 4.1: "the contribution of
reflected light shall be ignored"), nor daylight. Illuminance on the floor (horizontal, at its
level).

Escape routes (EN 1838 4.2, routes up to 2 m wide): at least ``E_min`` (1 lx) along the centre
line, from end to end at stations ``spacing`` apart; at least half of it over the central band
of half the route's width (sampled on five lines across it, at -w/4, -w/8, 0, w/8, w/4); the
ratio of the largest to the smallest illuminance along the centre line at most 40.

Open areas (EN 1838 4.3, anti-panic, required above 60 m2): at least 0.5 lx on the floor with a
0.5 m border left out (EN 12464-1's grid over the rest), max / min at most 40.

report.json ``emergency``: ``{"routes": {name: {"E_min", "E_max", "ratio", "E_min_band",
"pass", ...}}, "open_areas": {name: {"E_min", "E_max", "ratio", "pass", ...}}}``; lux; the
ratio is None where the minimum is 0. ``grids/NAME.csv`` holds each route's centre line and each
open area's points (``distance`` along the route, m).
"""

from __future__ import annotations

import math

import numpy as np

from raytrace.optics.colour import LUMINOUS

#: the lines across a route's central band, as fractions of its width from the centre line
BAND_OFFSETS = (-0.25, -0.125, 0.0, 0.125, 0.25)


def emergency_sources(scene) -> list:
    """[(Source, factor)]: the emergency luminaires' sources and what scales their white light
    on battery (emergency factor x maintenance factor x the colour's luminous value)."""
    from radiosity.scene.maintenance import source_scale
    from radiosity.transport.luminaires import make_sources

    out = []
    for src, lum in zip(make_sources(scene), scene.luminaires):
        if lum.emergency:
            out.append((src, float(lum.emergency_factor) * float((np.asarray(lum.color) * source_scale(lum)) @ LUMINOUS)))
    return out


def emergency_illuminance(sources, points, up, rays) -> np.ndarray:
    """(m,) lux on battery at floor points (m, 3), horizontal."""
    from radiosity.transport.luminaires import point_irradiance

    normals = np.tile(np.asarray(up, dtype=np.float64), (len(points), 1))
    out = np.zeros(len(points))
    for src, factor in sources:
        out += factor * point_irradiance(src, points, normals, rays.engine, rays.offset)
    return out


def route_stations(path: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stations along a plan polyline (k, 2): ((m, 2) points from end to end, (m,) distance m,
    (m, 2) unit normals in the plan); each segment is split into ceil(length / spacing) equal
    steps, its ends included once."""
    pts, dist, nrm = [], [], []
    start = 0.0
    for a, b in zip(path[:-1], path[1:]):
        seg = b - a
        length = float(np.linalg.norm(seg))
        n = max(1, math.ceil(length / spacing - 1e-9))
        t = np.arange(n) / n
        pts.append(a + t[:, None] * seg)
        dist.append(start + t * length)
        d = seg / length
        nrm.append(np.tile([-d[1], d[0]], (n, 1)))
        start += length
    pts.append(path[-1:])
    dist.append(np.array([start]))
    nrm.append(nrm[-1][-1:])
    return np.concatenate(pts), np.concatenate(dist), np.concatenate(nrm)


def _ratio(e_min, e_max):
    return None if not e_min > 0 else float(e_max / e_min)


def evaluate_route(route, sources, sol, up, rays) -> tuple[dict, np.ndarray, np.ndarray, np.ndarray]:
    """(the report's entry, centre-line points (m, 3), their lux (m,), distance (m,))."""
    from radiosity.results.plan import floor_level, in_room, to_world

    plan, dist, nrm = route_stations(route.path, route.spacing)
    if route.levels is None:
        level = np.full(len(plan), floor_level(sol, up))
    else:  # the levels of the path's points, linear along it
        knots = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(route.path, axis=0), axis=1))])
        level = np.interp(dist, knots, route.levels)
    centre = to_world(plan, level, up)
    e = emergency_illuminance(sources, centre, up, rays)
    band_plan = np.concatenate([plan + f * route.width * nrm for f in BAND_OFFSETS])
    band = emergency_illuminance(sources, to_world(band_plan, np.tile(level, len(BAND_OFFSETS)), up), up, rays)
    e_min, e_max = float(e.min()), float(e.max())
    band_min = float(band.min())
    ratio = _ratio(e_min, e_max)
    checks = {"E_min": e_min >= route.E_min, "E_min_band": band_min >= 0.5 * route.E_min,
              "ratio": ratio is not None and ratio <= route.ratio}
    entry = {"E_min": e_min, "E_max": e_max, "ratio": ratio, "E_min_band": band_min,
             "pass": all(checks.values()),
             "required": {"E_min": route.E_min, "E_min_band": 0.5 * route.E_min, "ratio": route.ratio},
             "failed": [k for k, ok in checks.items() if not ok],
             "width": route.width, "length": float(dist[-1]), "points": int(len(e)),
             "band_points": int(len(band))}
    off = int((~in_room(centre, rays, up)).sum())
    if off:  # stations off the floor or inside a solid: still on the line, but say so
        entry["off_floor"] = off
        if off == len(centre):
            entry["pass"] = False
            entry["failed"].append("no point of the route lies on the floor")
    return entry, centre, e, dist


def evaluate_open_area(area, sources, sol, up, rays) -> tuple[dict, np.ndarray, np.ndarray]:
    """(the report's entry, points (m, 3), their lux (m,))."""
    import shapely

    from radiosity.results.plan import floor_level, in_room, lattice, to_world

    poly = shapely.Polygon(area.outline)
    core = poly.buffer(-area.border, join_style="mitre") if area.border > 0 else poly
    entry = {"area_m2": float(poly.area), "required_by_size": bool(poly.area > 60.0),
             "required": {"E_min": area.E_min, "ratio": area.ratio}, "border": area.border}
    if core.is_empty:
        entry.update({"E_min": None, "E_max": None, "ratio": None, "pass": False, "points": 0,
                      "failed": ["no floor left inside the border"]})
        return entry, np.zeros((0, 3)), np.zeros(0)
    outline = np.asarray(core.exterior.coords)[:-1] if core.geom_type == "Polygon" else np.asarray(
        shapely.envelope(core).exterior.coords)[:-1]
    plan, p = lattice(outline, area.spacing, region=core)
    if area.levels is None:
        level = floor_level(sol, up)
    else:
        level = float(np.mean(area.levels))
    pts = to_world(plan, np.full(len(plan), level), up)
    keep = in_room(pts, rays, up)
    pts = pts[keep]
    e = emergency_illuminance(sources, pts, up, rays)
    if len(e) == 0:
        entry.update({"E_min": None, "E_max": None, "ratio": None, "pass": False, "points": 0,
                      "failed": ["no point of the area lies on the floor"]})
        return entry, pts, e
    e_min, e_max = float(e.min()), float(e.max())
    ratio = _ratio(e_min, e_max)
    checks = {"E_min": e_min >= area.E_min, "ratio": ratio is not None and ratio <= area.ratio}
    entry.update({"E_min": e_min, "E_max": e_max, "ratio": ratio, "pass": all(checks.values()),
                  "failed": [k for k, ok in checks.items() if not ok], "points": int(len(e)),
                  "spacing": p, "dropped_points": int((~keep).sum())})
    return entry, pts, e


def write_points_csv(path, points, lux, distance=None) -> None:
    """grids/NAME.csv of emergency points: x,y,z,illuminance,direct,indirect,caustic(,distance);
    all of it direct (no reflections, by the standard)."""
    from pathlib import Path

    from raytrace.atomic import atomic_write

    head = "x,y,z,illuminance,direct,indirect,caustic" + (",distance" if distance is not None else "")
    rows = [head]
    for i, (p, e) in enumerate(zip(points, lux)):
        row = f"{p[0]:.6f},{p[1]:.6f},{p[2]:.6f},{e:.6g},{e:.6g},0,0"
        rows.append(row + (f",{distance[i]:.6f}" if distance is not None else ""))
    atomic_write(Path(path), lambda tmp: Path(tmp).write_text("\n".join(rows) + "\n"))


def emergency_report(scene, sol, out_dir=None) -> dict | None:
    """report.json ``emergency`` of a scene with escape routes or open areas (None without),
    writing their grids/NAME.csv into ``out_dir`` where given."""
    from pathlib import Path

    from radiosity.transport.points import SceneRays

    if not scene.escape_routes and not scene.open_areas:
        return None
    rays = SceneRays(sol)
    sources = emergency_sources(scene)
    up = np.asarray(scene.up, dtype=np.float64)
    out = {"routes": {}, "open_areas": {}, "standard": "EN 1838:2013, direct light only",
           "luminaires": [s.name for s, _ in sources]}
    folder = Path(out_dir) / "grids" if out_dir is not None else None
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
    for route in scene.escape_routes:
        entry, pts, e, dist = evaluate_route(route, sources, sol, up, rays)
        out["routes"][route.name] = entry
        if folder is not None:
            write_points_csv(folder / f"{route.name}.csv", pts, e, dist)
    for area in scene.open_areas:
        entry, pts, e = evaluate_open_area(area, sources, sol, up, rays)
        out["open_areas"][area.name] = entry
        if folder is not None:
            write_points_csv(folder / f"{area.name}.csv", pts, e)
    return out
