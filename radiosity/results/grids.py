"""Sensor grids, illuminance statistics and reports: what `radiosity analyze` writes.

A grid's points are `radiosity.transport.sensors.grid_points`' (work planes over the floor,
rectangles; points inside solids, on surfaces or off the floor left out, and counted in
report.json's ``dropped_points``); the light at them is `radiosity.transport.points.PointLight`'s
(direct + caustic + indirect, each part's method there), set up once per solution
(`scene_point_light`: the scene's daylight made into the data transport takes) and shared with
the other grids, the glare ratings and the standards' checks of one analyze. With a [sky] the
CSV gains ``daylight_factor``: 100 x the daylight alone at the point (its direct part and the
gather of the daylight's own solve) / the unobstructed horizontal illuminance, and report.json
DF_avg/min/max/median per grid and E_h_unobstructed.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from radiosity.results.solution import Solution
from raytrace.atomic import atomic_write
from raytrace.optics.colour import LUMINOUS


@dataclass
class GridResult:
    """Illuminance on one sensor grid.

    points : (k, 3) m; normals : (k, 3); direct, indirect : (k, 3) lux (RGB)
    caustic : (k, 3) lux (RGB), light from a source by way of specular surfaces only;
        illuminance = direct + caustic + indirect
    shape : (nu, nv) of the full lattice; index : (k,) flat lattice index of each valid point
    axes : (origin (3,), u (3,), v (3,)) of the lattice, metres
    """

    name: str
    points: np.ndarray
    normals: np.ndarray
    direct: np.ndarray
    indirect: np.ndarray
    shape: tuple
    index: np.ndarray
    axes: tuple
    dropped: int = 0
    caustic: np.ndarray | None = None
    unobstructed: float | None = None  # lux, E_h of the unobstructed sky and sun ([sky] scenes)
    #: (k,) lux, the daylight alone at the points (`radiosity.transport.points.PointLight
    #: .daylight_lux`), or None (no [sky], or a solution without the daylight's own solve)
    daylight: np.ndarray | None = None
    #: CSV columns appended after the standard ones, {name: (k,)}: a cylindrical grid's E_h, a
    #: spectral scene's melanopic_edi and melanopic_der (radiosity.results.standards)
    columns: dict | None = None
    #: the points' `radiosity.transport.points.Parts` (for the spectral channels), not written
    parts: object = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        if self.caustic is None:
            self.caustic = np.zeros_like(self.direct)

    @property
    def illuminance(self) -> np.ndarray:
        """(k,) lux, luminous (Y) total."""
        return (self.direct + self.caustic + self.indirect) @ LUMINOUS

    def stats(self) -> dict:
        return illuminance_stats(self.illuminance)

    @property
    def daylight_factor(self) -> np.ndarray | None:
        """(k,) percent, 100 x the daylight alone (``daylight``: direct and reflected, no
        electric light) / the unobstructed horizontal illuminance under the same sky and sun;
        None where the scene has no [sky]."""
        if self.unobstructed is None or self.unobstructed <= 0 or self.daylight is None:
            return None
        return 100.0 * self.daylight / self.unobstructed


def illuminance_stats(values: np.ndarray) -> dict:
    """E_avg, E_min, E_max (lux), U0 = E_min / E_avg, U1 = E_min / E_max, point count."""
    if len(values) == 0:
        return {"E_avg": 0.0, "E_min": 0.0, "E_max": 0.0, "U0": 0.0, "U1": 0.0, "points": 0}
    e_avg, e_min, e_max = float(values.mean()), float(values.min()), float(values.max())
    return {"E_avg": e_avg, "E_min": e_min, "E_max": e_max,
            "U0": e_min / e_avg if e_avg > 0 else 0.0, "U1": e_min / e_max if e_max > 0 else 0.0,
            "points": int(len(values))}


def scene_point_light(scene, sol: Solution, *, settings=None, dim: dict | None = None, n_rays: int = 1024,
                      envelope=None):
    """The `radiosity.transport.points.PointLight` of a solution, with the scene's daylight and
    sun handed in as data (`radiosity.daylight.stage.scene_light`); ``envelope``: the scene's,
    where the caller has it."""
    from radiosity.daylight.stage import scene_light
    from radiosity.transport.points import PointLight

    daylight, sun = scene_light(scene)
    return PointLight(scene, sol, daylight=daylight, sun=sun, settings=settings, dim=dim, n_rays=n_rays,
                      envelope=envelope)


def evaluate_grids(scene, sol: Solution, *, n_rays: int = 1024, dim: dict | None = None,
                   settings=None, sky_rays: int | None = None, portal_rays: int | None = None,
                   light=None) -> list:
    """Illuminance on every ``[[grids]]`` entry of ``scene`` from the solution ``sol``: a
    `GridResult` each, in order, with the points' parts kept (``parts``: the spectral channels
    are read from them).

    n_rays : gather rays per point
    sky_rays : stratified hemisphere rays per point for the sky's directions outside the
        openings where the scene has a [sky] or [sun] (None: ``n_rays``, at least
        `radiosity.transport.sky.GRID_SKY_RAYS`)
    portal_rays : rays per point over the openings' solid angles (None: ``n_rays``, at least
        GRID_PORTAL_RAYS, or none where that is 0; 0: none, the hemisphere's rays cover the
        openings too)
    settings : radiosity.scene.settings.Settings whose ``specular_depth`` and
        ``specular_threshold`` bound the ray trees through mirrors and panes (None: the settings
        the solution was solved with, from its summary, else the defaults). At depth 0 no
        specular path is followed: neither the gathers' ray trees nor the luminaires' mirror
        images.
    light : the solution's `radiosity.transport.points.PointLight` where the caller has one
        (None: set up here, `scene_point_light`)
    """
    from radiosity.transport.sensors import grid_points

    if not scene.grids:
        return []
    light = light if light is not None else scene_point_light(scene, sol, settings=settings, dim=dim, n_rays=n_rays)
    channels = sol.spectral is not None
    out = []
    for grid in scene.grids:
        pts, normal, shape, index, axes = grid_points(grid, light.rays, scene.up, scene.path,
                                                      envelope=light.envelope)
        normals = np.tile(normal, (len(pts), 1))
        parts = light.plane(pts, normals, channels=channels, n_rays=n_rays, sky_rays=sky_rays,
                            portal_rays=portal_rays)
        direct, caustic, indirect = light.rgb(parts)
        out.append(GridResult(name=grid.name, points=pts, normals=normals, direct=direct,
                              indirect=indirect, shape=shape, index=index, axes=axes,
                              dropped=int(shape[0] * shape[1] - len(pts)), caustic=caustic,
                              unobstructed=light.unobstructed, daylight=light.daylight_lux(parts), parts=parts))
    # each grid is a receiver with a map of its own, crossed by the maps' rays (all grids at once)
    for g, e in zip(out, light.maps([(g.points, g.axes, g.shape) for g in out]) if light.objects else ()):
        g.caustic = g.caustic + e
        g.parts.maps = e
    if light.all_daylight:  # every part is the daylight's
        for g in out:
            g.daylight = g.illuminance
    return out


def daylight_stats(df: np.ndarray) -> dict:
    """DF_avg, DF_min, DF_max, DF_median (percent) of a grid's daylight factors (k,)."""
    if len(df) == 0:
        return {"DF_avg": 0.0, "DF_min": 0.0, "DF_max": 0.0, "DF_median": 0.0}
    return {"DF_avg": float(df.mean()), "DF_min": float(df.min()), "DF_max": float(df.max()),
            "DF_median": float(np.median(df))}


def surface_stats(scene, sol: Solution) -> list:
    """Per [[surfaces]] entry: visible area (m2), average illuminance (lux) and luminance (cd/m2)."""
    vis = ~sol.hidden
    out = []
    E, L = sol.illuminance, sol.luminance
    for s in scene.surfaces:
        sel = (sol.surface_id == s.index) & vis
        a = sol.area[sel]
        total = float(a.sum())
        out.append({"surface": s.label, "area_m2": total,
                    "E_avg": float((E[sel] * a).sum() / total) if total > 0 else 0.0,
                    "L_avg": float((L[sel] * a).sum() / total) if total > 0 else 0.0})
    return out


def write_grid_csv(path: Path, g: GridResult) -> None:
    d, c, i = g.direct @ LUMINOUS, g.caustic @ LUMINOUS, g.indirect @ LUMINOUS
    lines = ["x,y,z,illuminance,direct,indirect,caustic"]
    lines += [f"{p[0]:.6f},{p[1]:.6f},{p[2]:.6f},{e:.6g},{a:.6g},{b:.6g},{k:.6g}"
              for p, e, a, b, k in zip(g.points, d + c + i, d, i, c)]
    df = g.daylight_factor
    if df is not None:  # a [sky]: the daylight factor (percent) appended
        lines = [lines[0] + ",daylight_factor"] + [f"{row},{v:.6g}" for row, v in zip(lines[1:], df)]
    for name, values in (g.columns or {}).items():
        lines = [lines[0] + f",{name}"] + [f"{row},{v:.6g}" for row, v in zip(lines[1:], values)]
    atomic_write(path, lambda tmp: Path(tmp).write_text("\n".join(lines) + "\n"))


def heatmap_job(path: Path, g: GridResult, *, daylight_factor: bool = False) -> dict:
    """The keywords of `radiosity.results.heatmap.write_png` for the heat map of the grid's
    illuminance with a colour bar in lux and the statistics (with ``daylight_factor``: of its
    daylight factor, percent), written to ``path``."""
    nu, nv = g.shape
    img = np.full(nu * nv, np.nan)
    img[g.index] = g.daylight_factor if daylight_factor else g.illuminance
    _, u, v = g.axes
    st = g.stats()
    text = (f"E_avg {st['E_avg']:.0f} lx   E_min {st['E_min']:.0f} lx   "
            f"E_max {st['E_max']:.0f} lx   U0 {st['U0']:.2f}   U1 {st['U1']:.2f}   "
            f"{st['points']} points")
    if daylight_factor:
        ds = daylight_stats(g.daylight_factor)
        text = (f"DF_avg {ds['DF_avg']:.2f} %   DF_min {ds['DF_min']:.2f} %   DF_median "
                f"{ds['DF_median']:.2f} %   DF_max {ds['DF_max']:.2f} %   {st['points']} points")
    return {"path": path, "image": img.reshape(nu, nv).T, "extent": (float(np.linalg.norm(u)), float(np.linalg.norm(v))),
            "title": g.name, "label": "Daylight factor (%)" if daylight_factor else "Illuminance (lx)", "text": text}


def write_heatmaps(out_dir, grids: list, figures=None):
    """Write OUT/grids/NAME.png of every grid (and NAME_daylight_factor.png where it has daylight
    factors). figures : a `radiosity.results.figure_process.FigureProcess` to draw them in (they
    are started there and this returns at once), or None (drawn here, before this returns).
    Returns ``wait()``, which returns once all are written and raises what a drawing raised."""
    from radiosity.results.heatmap import write_png

    out = Path(out_dir) / "grids"
    jobs = []
    for g in grids:
        jobs.append(heatmap_job(out / f"{g.name}.png", g))
        if g.daylight_factor is not None:
            jobs.append(heatmap_job(out / f"{g.name}_daylight_factor.png", g, daylight_factor=True))
    if figures is None:
        for job in jobs:
            write_png(**job)
        return lambda: None
    waits = [figures.write(write_png, **job) for job in jobs]

    def wait():
        for w in waits:
            w()

    return wait


def write_report(out_dir, scene, sol: Solution, grids: list, *, extra: dict | None = None,
                 heatmaps=None) -> dict:
    """Write OUT/grids/NAME.csv, OUT/grids/NAME.png and OUT/report.json (last); returns the
    report. heatmaps : the ``wait`` of a `write_heatmaps` already started (None: they are drawn
    here)."""
    out = Path(out_dir)
    (out / "grids").mkdir(parents=True, exist_ok=True)
    report = {"scene": str(scene.path), "name": scene.name, "grids": {}, "surfaces": surface_stats(scene, sol)}
    for g in grids:
        write_grid_csv(out / "grids" / f"{g.name}.csv", g)
        st = g.stats()
        st["direct_avg"] = float((g.direct @ LUMINOUS).mean()) if len(g.points) else 0.0
        st["indirect_avg"] = float((g.indirect @ LUMINOUS).mean()) if len(g.points) else 0.0
        st["caustic_avg"] = float((g.caustic @ LUMINOUS).mean()) if len(g.points) else 0.0
        st["dropped_points"] = g.dropped
        if g.daylight_factor is not None:
            st.update(daylight_stats(g.daylight_factor))
        report["grids"][g.name] = st
    (heatmaps or write_heatmaps(out, grids))()
    if scene.sky is not None:
        from radiosity.daylight.sky_light import scene_daylight

        report["E_h_unobstructed"] = scene_daylight(scene).unobstructed
    report.update(extra or {})
    atomic_write(out / "report.json", lambda tmp: Path(tmp).write_text(json.dumps(report, indent=2)))
    return report
