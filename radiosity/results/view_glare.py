"""``views.NAME`` of report.json: per ``[[views]]`` entry, the vertical illuminance at the eye and
UGR (`radiosity.results.glare`, CIE 117) and, where the scene has a ``[sky]``, DGP from the view's
fisheye (`radiosity.results.dgp`, Wienold and Christoffersen 2006)."""

from __future__ import annotations

from radiosity.results.dgp import FISHEYE_SAMPLES, dgp, fisheye_image
from radiosity.results.glare import view_ugr


def views_report(scene, sol, settings=None, *, method: str = "cie117", dim: dict | None = None,
                 light=None) -> dict:
    """``views.NAME`` of report.json for every ``[[views]]`` entry: ``E_v`` (lux), ``E_ind``,
    ``L_b`` (cd/m2), ``UGR`` (None where nothing is rated), ``sources``, ``left_out``,
    ``outside``, ``position_index`` (`radiosity.results.glare.view_ugr`); and ``DGP`` (with
    ``E_v_image``, ``glare_sources``) where the scene has a ``[sky]``, else ``skipped``.
    dim : the what-if dimming of `analyze --dim`; light : the solution's
    `radiosity.transport.points.PointLight` where the caller has one."""
    if not scene.views:
        return {}
    out = view_ugr(scene, sol, scene.views, settings, method=method, dim=dim, light=light)
    for view in scene.views:
        entry = out[view.name]
        if entry.get("error"):
            continue
        if scene.sky is not None:
            img, cam = fisheye_image(scene, sol, view, rays=light.rays if light is not None else None)
            d = dgp(img, cam)
            entry.update({"DGP": d.dgp, "E_v_image": d.E_v, "glare_sources": d.sources,
                          "fisheye": {"resolution": cam.resolution[0], "samples": FISHEYE_SAMPLES}})
        else:
            entry["skipped"] = {"DGP": "the scene has no [sky]"}
    return {v.name: out[v.name] for v in scene.views}
