"""The standards' outputs of `radiosity analyze`: the sensor grids of every kind and report.json's
``maintenance_factor``, ``maintenance``, ``compliance``, ``emergency`` and ``melanopic`` (and
``ugr_tabular``: the room's CIE 190 tabular UGR and each luminaire type's standard table, where
a task area asks UGR_L).

Grids: ``kind = "plane"`` grids are `radiosity.results.grids.evaluate_grids`' own; cylindrical
grids (E_z, with E_h beside it as a CSV column) and vertical grids (normal ``facing``) are
evaluated by the same `radiosity.transport.points.PointLight` on their points
(`radiosity.transport.sensors.grid_points`); one light serves the grids, the views' eyes and
the task areas of an analyze (`StandardsRun`). In a spectral scene every grid's CSV gains
``melanopic_edi`` and ``melanopic_der`` (`radiosity.results.melanopic`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from raytrace.optics.colour import LUMINOUS


def evaluate_all_grids(scene, sol, *, n_rays: int = 1024, dim=None, settings=None, light=None) -> list:
    """`GridResult`s of every ``[[grids]]`` entry in the scene's order (module doc); ``light``
    the solution's `PointLight` where one is already set up."""
    from radiosity.results.grids import GridResult, evaluate_grids, scene_point_light
    from radiosity.transport.sensors import grid_points

    if light is None:
        light = scene_point_light(scene, sol, n_rays=n_rays, dim=dim, settings=settings)
    plane = [g for g in scene.grids if g.kind == "plane"]
    results = {}
    if plane:
        for g in evaluate_grids(replace(scene, grids=plane), sol, n_rays=n_rays, dim=dim, settings=settings,
                                light=light):
            results[g.name] = g
    spectral = sol.spectral is not None
    up = np.asarray(scene.up, dtype=np.float64)
    for grid in scene.grids:
        if grid.kind == "plane":
            g = results[grid.name]
            if spectral and len(g.points):
                _add_melanopic(g, light.channels(g.parts), sol)
            continue
        pts, normal, shape, index, axes = grid_points(grid, light.rays, up, scene.path, envelope=light.envelope)
        if grid.kind == "cylindrical":
            parts = light.cylindrical(pts, channels=spectral)
            normals = np.tile(up, (len(pts), 1))
            d, c, i = light.rgb(light.plane(pts, normals))
            columns = {"E_h": (d + c + i) @ LUMINOUS}
        else:
            normals = np.tile(grid.facing, (len(pts), 1))
            parts = light.plane(pts, normals, channels=spectral)
            columns = {}
        direct, caustic, indirect = light.rgb(parts)
        g = GridResult(name=grid.name, points=pts, normals=normals, direct=direct, indirect=indirect, shape=shape,
                       index=index, axes=axes, dropped=int(shape[0] * shape[1] - len(pts)), caustic=caustic,
                       columns=columns)
        if spectral and len(pts):
            _add_melanopic(g, light.channels(parts), sol)
        results[grid.name] = g
    return [results[g.name] for g in scene.grids]


class StandardsRun:
    """One analyze's grids and standards keys sharing one `radiosity.transport.points
    .PointLight` (set up once: the beams traced, the envelope and the openings found once):
    ``grids()`` then ``report(grids, out_dir, views)``; ``light`` for the views' glare."""

    def __init__(self, scene, sol, *, settings=None, dim=None, n_rays: int = 1024, envelope=None):
        self.scene, self.sol, self.settings, self.dim, self.n_rays = scene, sol, settings, dim, n_rays
        self.envelope = envelope
        self._light = None

    @property
    def light(self):
        if self._light is None:
            from radiosity.results.grids import scene_point_light

            self._light = scene_point_light(self.scene, self.sol, n_rays=self.n_rays, dim=self.dim,
                                            settings=self.settings, envelope=self.envelope)
        return self._light

    def grids(self) -> list:
        if not self.scene.grids:
            return []
        return evaluate_all_grids(self.scene, self.sol, n_rays=self.n_rays, dim=self.dim, settings=self.settings,
                                  light=self.light)

    def report(self, grids: list, out_dir=None, views=None) -> dict:
        return standards_report(self.scene, self.sol, grids, out_dir, settings=self.settings, dim=self.dim,
                                views=views, n_rays=self.n_rays, light=self.light if self.scene.task_areas else None)


def _add_melanopic(g, channels, sol):
    from radiosity.results.melanopic import edi_der

    edi, der = edi_der(channels, sol.spectral.bands)
    g.columns = {**(g.columns or {}), "melanopic_edi": edi, "melanopic_der": der}


def standards_report(scene, sol, grids: list, out_dir=None, *, settings=None, dim=None, views=None,
                     n_rays: int = 1024, light=None) -> dict:
    """report.json's standards keys (module doc) for a scene and its evaluated ``grids``;
    grids/NAME.csv of the routes, open areas and task zones into ``out_dir``."""
    from radiosity.results.compliance import compliance_report
    from radiosity.results.emergency import emergency_report
    from radiosity.results.melanopic import melanopic_stats
    from radiosity.scene.maintenance import maintenance_details, maintenance_record

    out = {"maintenance_factor": maintenance_record(scene), "maintenance": maintenance_details(scene)}
    if scene.task_areas:
        if light is None:
            from radiosity.results.grids import scene_point_light

            light = scene_point_light(scene, sol, n_rays=n_rays, dim=dim, settings=settings)
        tabular = None
        if any("UGR_L" in t.requirements for t in scene.task_areas):
            from radiosity.results.compliance import room_surfaces
            from radiosity.results.ugr_table import room_ugr

            tabular = room_ugr(scene, sol, *room_surfaces(scene, sol), dim=dim)
            out["ugr_tabular"] = tabular
        out["compliance"] = compliance_report(scene, sol, light, views or {}, settings, dim, out_dir,
                                              tabular=tabular)
    emergency = emergency_report(scene, sol, out_dir)
    if emergency is not None:
        out["emergency"] = emergency
    if sol.spectral is not None:
        kinds = {g.name: g.kind for g in scene.grids}
        out["melanopic"] = {g.name: melanopic_stats(next(x for x in scene.grids if x.name == g.name),
                                                    (g.columns or {}).get("melanopic_edi", np.zeros(0)),
                                                    (g.columns or {}).get("melanopic_der", np.zeros(0)),
                                                    kind=kinds[g.name]) for g in grids}
        out["spectral"] = {"bands": sol.spectral.bands, "daylight_cct": scene.spectral.daylight_cct,
                           "luminaires": {l.name: l.spectrum_name or "its colour on D65" for l in scene.luminaires}}
    cyl = {g.name: g for g in grids if (g.columns or {}).get("E_h") is not None}
    if cyl:
        out["cylindrical"] = {name: {"E_z_avg": float(g.illuminance.mean()) if len(g.points) else 0.0,
                                     "E_h_avg": float(g.columns["E_h"].mean()) if len(g.points) else 0.0,
                                     "modelling": (float(g.illuminance.mean() / g.columns["E_h"].mean())
                                                   if len(g.points) and g.columns["E_h"].mean() > 0 else None)}
                              for name, g in cyl.items()}
    return out
