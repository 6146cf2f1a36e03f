"""Glare at a view: UGR (CIE 117) and the vertical illuminance at the eye; with DGP (Wienold and
Christoffersen 2006, `radiosity.results.dgp`), what `radiosity analyze` writes as ``views.NAME``
in report.json (`radiosity.results.view_glare.views_report`).

UGR (CIE 117-1995)
------------------
    UGR = 8 log10( 0.25 / L_b * sum_i L_i^2 omega_i / p_i^2 )

* L_i, cd/m2: luminaire i's luminance toward the eye, its intensity toward the eye (the
  photometry, dimming and colour: `radiosity.transport.luminaires.Source`) over the projected
  area of its luminous opening (`radiosity.scene.photometry.luminous.LuminousShape`: the IES or
  EULUMDAT luminous dimensions, or the scene's ``luminous_size = [w, l]``, which wins where both
  are given); omega_i = A_projected / r^2, sr. A luminaire with neither is left out of the sum
  and named in ``left_out``; one hidden from the eye (a shadow ray) or outside the position
  index's field (behind the eye, below the line of sight, beyond T/R = 3 or at the table's
  empty cells high above the eye) is named in ``outside``.
* p_i: Guth's position index. Default ``"cie117"``: CIE 117 Table 4.1, bilinear in H/R and T/R
  (H height above the line of sight, T lateral offset, R distance along it), the table that
  CIE 190's UGR tables use (transcribed as published, T/R = 2.7 / H/R = 0.6 reads 7.50 there).
  ``"levin"``: Levin's fit of Guth's data as Radiance's glarendx.c evaluates it (sigma the angle
  from the line of sight, tau the angle of the plane through the line of sight and the source
  from the vertical, degrees: p = exp(sigma ((35.2 - 0.31889 tau - 1.22 exp(-2 tau / 9)) 1e-3
  + sigma (21 + 0.26667 tau - 0.002963 tau^2) 1e-5))). Their gap over the table is measured by
  benchmarks/glare.py and bounded by tests/test_glare.py.
* The line of sight is CIE 117's: horizontal, the view's direction projected on the plane
  normal to the scene's up vector (a view looking down at a desk is rated looking ahead); the
  fisheye of the DGP looks along the view itself, as evalglare's picture does.
* L_b = E_ind / pi, cd/m2, E_ind = E_v - E_dir: the vertical illuminance at the eye (normal along
  the line of sight, from the sensor-grid machinery of `radiosity.results.grids`: shadow rays
  plus a gather of the solution) less the luminaires' straight direct light at the eye (their
  mirror images, emitting surfaces and daylight stay in the background).

DGP: `radiosity.results.dgp` (the fisheye, its glare sources, evalglare's rules); the report
gives it where the scene has a ``[sky]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from raytrace.optics.colour import LUMINOUS
from raytrace.optics.frame import look_at_basis

#: CIE 117-1995 Table 4.1, Guth's position index; rows T/R = 0.0, 0.1, ..., 3.0, columns
#: H/R = 0.0, 0.1, ..., 1.9 ('-': no value in the table)
_GUTH_ROWS = (
    "1 1.26 1.53 1.9 2.35 2.86 3.5 4.2 5 6 7 8.1 9.25 10.35 11.7 13.15 14.7 16.2 - -",
    "1.05 1.22 1.46 1.8 2.2 2.75 3.4 4.1 4.8 5.8 6.8 8 9.1 10.3 11.6 13 14.6 16.1 - -",
    "1.12 1.3 1.5 1.8 2.2 2.66 3.18 3.88 4.6 5.5 6.5 7.6 8.75 9.85 11.2 12.7 14 15.7 - -",
    "1.22 1.38 1.6 1.97 2.25 2.7 3.25 3.9 4.6 5.45 6.45 7.4 8.4 9.5 10.85 12.1 13.7 15 - -",
    "1.32 1.47 1.7 1.96 2.35 2.8 3.3 3.9 4.6 5.4 6.4 7.3 8.3 9.4 10.6 11.9 13.2 14.6 16 -",
    "1.43 1.6 1.82 2.1 2.48 2.91 3.4 3.98 4.7 5.5 6.4 7.3 8.3 9.4 10.5 11.75 13 14.4 15.7 -",
    "1.55 1.72 1.98 2.3 2.65 3.1 3.6 4.1 4.8 5.5 6.4 7.35 8.4 9.4 10.5 11.7 13 14.1 15.4 -",
    "1.7 1.88 2.12 2.48 2.87 3.3 3.78 4.3 4.88 5.6 6.5 7.4 8.5 9.5 10.5 11.7 12.85 14 15.2 -",
    "1.82 2 2.32 2.7 3.08 3.5 3.92 4.5 5.1 5.75 6.6 7.5 8.6 9.5 10.6 11.75 12.8 14 15.1 -",
    "1.96 2.2 2.54 2.9 3.3 3.7 4.2 4.75 5.3 6 6.75 7.7 8.7 9.65 10.75 11.8 12.9 14 15 16",
    "2.11 2.4 2.75 3.1 3.5 3.91 4.4 5 5.6 6.2 7 7.9 8.8 9.75 10.8 11.9 12.95 14 15 16",
    "2.3 2.55 2.92 3.3 3.72 4.2 4.7 5.25 5.8 6.55 7.2 8.15 9 9.9 10.95 12 13 14 15 16",
    "2.4 2.75 3.12 3.5 3.9 4.35 4.85 5.5 6.05 6.7 7.5 8.3 9.2 10 11.02 12.1 13.1 14 15 16",
    "2.55 2.9 3.3 3.7 4.2 4.65 5.2 5.7 6.3 7 7.7 8.55 9.35 10.2 11.2 12.25 13.2 14 15 16",
    "2.7 3.1 3.5 3.9 4.35 4.85 5.35 5.85 6.5 7.25 8 8.7 9.5 10.4 11.4 12.4 13.25 14.05 15 16",
    "2.85 3.15 3.65 4.1 4.55 5 5.5 6.2 6.8 7.5 8.2 8.85 9.7 10.55 11.5 12.5 13.3 14.05 15.02 16",
    "2.95 3.4 3.8 4.25 4.75 5.2 5.75 6.3 7 7.65 8.4 9 9.8 10.8 11.75 12.6 13.4 14.2 15.1 16",
    "3.1 3.55 4 4.5 4.9 5.4 5.95 6.5 7.2 7.8 8.5 9.2 10 10.85 11.85 12.75 13.45 14.2 15.1 16",
    "3.25 3.7 4.2 4.65 5.1 5.6 6.1 6.75 7.4 8 8.65 9.35 10.1 11 11.9 12.8 13.5 14.2 15.1 16",
    "3.43 3.86 4.3 4.75 5.2 5.7 6.3 6.9 7.5 8.17 8.8 9.5 10.2 11 12 12.82 13.55 14.2 15.1 16",
    "3.5 4 4.5 4.9 5.35 5.8 6.4 7.1 7.7 8.3 8.9 9.6 10.4 11.1 12 12.85 13.6 14.3 15.1 16",
    "3.6 4.17 4.65 5.05 5.5 6 6.6 7.2 7.82 8.45 9 9.75 10.5 11.2 12.1 12.9 13.7 14.35 15.1 16",
    "3.75 4.25 4.72 5.2 5.6 6.1 6.7 7.35 8 8.55 9.15 9.85 10.6 11.3 12.1 12.9 13.7 14.4 15.15 16",
    "3.85 4.35 4.8 5.25 5.7 6.22 6.8 7.4 8.1 8.65 9.3 9.9 10.7 11.4 12.2 12.95 13.7 14.4 15.2 16",
    "3.95 4.4 4.9 5.35 5.8 6.3 6.9 7.5 8.2 8.8 9.4 10 10.8 11.5 12.25 13 13.75 14.45 15.2 16",
    "4 4.5 4.96 5.4 5.85 6.4 6.95 7.55 8.25 8.85 9.5 10.05 10.85 11.55 12.3 13 13.8 14.5 15.25 16",
    "4.07 4.55 5.05 5.47 5.95 6.46 7 7.65 8.35 8.95 9.55 10.1 10.9 11.6 12.32 13 13.8 14.5 15.25 16",
    "4.1 4.6 5.1 5.53 6 6.5 7.5 7.7 8.4 9 9.6 10.16 10.92 11.63 12.35 13 13.8 14.5 15.25 16",
    "4.15 4.62 5.15 5.56 6.05 6.55 7.08 7.73 8.45 9.05 9.65 10.2 10.95 11.65 12.35 13 13.8 14.5 15.25 16",
    "4.2 4.65 5.17 5.6 6.07 6.57 7.12 7.75 8.5 9.1 9.7 10.23 10.95 11.65 12.35 13 13.8 14.5 15.25 16",
    "4.22 4.67 5.2 5.65 6.12 6.6 7.15 7.8 8.55 9.12 9.7 10.23 10.95 11.65 12.35 13 13.8 14.5 15.25 16",
)
GUTH_TABLE = np.array([[math.nan if v == "-" else float(v) for v in row.split()] for row in _GUTH_ROWS])
GUTH_T_R = np.round(np.arange(31) * 0.1, 10)  # rows
GUTH_H_R = np.round(np.arange(20) * 0.1, 10)  # columns
POSITION_INDEX_METHODS = ("cie117", "levin")

#: gather rays for the vertical illuminance at an eye (one point: cheap, so more than a grid's)
EYE_GATHER_RAYS = 4096



def position_index(directions, forward, up, method: str = "cie117") -> np.ndarray:
    """Guth's position index of sources seen along unit ``directions`` (m, 3) from the eye, the
    line of sight ``forward`` (3,) unit and ``up`` (3,) unit perpendicular to it.

    method : "cie117" (Table 4.1, bilinear; NaN behind the eye, below the line of sight, beyond
        T/R = 3 and at the table's empty cells) or "levin" (Levin's fit, NaN behind the eye).
    Returns (m,) float64.
    """
    d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    f, u = np.asarray(forward, float), np.asarray(up, float)
    side = np.cross(f, u)
    R, H, T = d @ f, d @ u, np.abs(d @ side)
    out = np.full(len(d), np.nan)
    ahead = R > 0
    if method == "levin":
        c = np.clip(R / np.linalg.norm(d, axis=1), -1.0, 1.0)
        sigma = np.degrees(np.arccos(c))
        s = np.sqrt(np.maximum(1.0 - c * c, 0.0))
        cos_tau = np.where(s > 0, np.abs(H) / np.linalg.norm(d, axis=1) / np.maximum(s, 1e-300), 1.0)
        tau = np.degrees(np.arccos(np.clip(cos_tau, 0.0, 1.0)))
        expo = sigma * ((35.2 - 0.31889 * tau - 1.22 * np.exp(-2.0 * tau / 9.0)) * 1e-3
                        + sigma * (21.0 + 0.26667 * tau - 0.002963 * tau * tau) * 1e-5)
        out[ahead] = np.exp(expo[ahead])
        return out
    if method != "cie117":
        raise ValueError(f"method must be one of {POSITION_INDEX_METHODS}, got {method!r}")
    ok = ahead & (H >= 0)
    hr = np.where(ok, H / np.where(ahead, R, 1.0), 0.0)
    tr = np.where(ok, T / np.where(ahead, R, 1.0), 0.0)
    ok &= (hr <= GUTH_H_R[-1]) & (tr <= GUTH_T_R[-1])
    i = np.clip(np.floor(tr * 10 + 1e-9).astype(int), 0, len(GUTH_T_R) - 2)
    j = np.clip(np.floor(hr * 10 + 1e-9).astype(int), 0, len(GUTH_H_R) - 2)
    s, t = tr * 10 - i, hr * 10 - j
    g = GUTH_TABLE
    val = (g[i, j] * (1 - s) * (1 - t) + g[i + 1, j] * s * (1 - t) + g[i, j + 1] * (1 - s) * t
           + g[i + 1, j + 1] * s * t)
    out[ok] = val[ok]  # NaN where a cell used is empty
    return out


@dataclass
class GlareSource:
    """One luminaire in the UGR sum: luminance (cd/m2) toward the eye, solid angle (sr),
    position index, intensity toward the eye (cd), projected luminous area (m2), distance (m)."""

    name: str
    luminance: float
    solid_angle: float
    position_index: float
    intensity: float
    projected_area: float
    distance: float
    direction: tuple = (0.0, 0.0, 0.0)  # unit, from the eye toward the luminaire

    def as_dict(self) -> dict:
        return {"name": self.name, "L": self.luminance, "omega": self.solid_angle,
                "p": self.position_index, "I": self.intensity, "A_p": self.projected_area,
                "distance": self.distance}


@dataclass
class UGRResult:
    """UGR (None where no luminaire contributes or L_b is 0), the sources summed, the
    luminaires left out (no luminous area) and those outside the field or hidden."""

    ugr: float | None
    background_luminance: float
    sources: list = field(default_factory=list)
    left_out: list = field(default_factory=list)
    outside: list = field(default_factory=list)


def ugr_value(luminance, solid_angle, position_index, background_luminance: float) -> float | None:
    """8 log10(0.25 / L_b sum L^2 omega / p^2) over (k,) arrays; None for an empty sum or L_b <= 0."""
    L, w, p = (np.asarray(a, dtype=np.float64) for a in (luminance, solid_angle, position_index))
    total = float(np.sum(L * L * w / (p * p)))
    if not total > 0 or not background_luminance > 0:
        return None
    return 8.0 * math.log10(0.25 / background_luminance * total)


def luminaire_shape(source, luminaire):
    """The `LuminousShape` of a luminaire: ``luminous_size = [w, l]`` (a flat rectangle) where
    the scene gives it, else the photometry's luminous dimensions, else None."""
    from radiosity.scene.photometry.luminous import LuminousShape

    size = getattr(luminaire, "luminous_size", None)
    if size is not None:
        return LuminousShape.rectangle(length=size[1], width=size[0])
    return getattr(getattr(source, "photometry", None), "luminous", None)


def ugr(sources, shapes, eye, forward, up, background_luminance: float, *, method: str = "cie117",
        visible=None) -> UGRResult:
    """UGR at ``eye`` (3,) m looking along unit ``forward`` with unit ``up`` perpendicular to it.

    sources : `raytrace.emitters.PointEmitter`s with a ``name`` (their intensity, frame, colour)
    shapes : one `LuminousShape` or None per source
    background_luminance : L_b, cd/m2
    visible : None or a callable (points (k, 3)) -> (k,) bool, the luminaires seen from the eye
    """
    eye = np.asarray(eye, dtype=np.float64)
    out = UGRResult(ugr=None, background_luminance=float(background_luminance))
    rated = [(s, sh) for s, sh in zip(sources, shapes) if sh is not None]
    out.left_out = [s.name for s, sh in zip(sources, shapes) if sh is None]
    if not rated:
        return out
    pos = np.array([s.position for s, _ in rated], dtype=np.float64)
    v = pos - eye
    r = np.linalg.norm(v, axis=1)
    p = position_index(v / np.maximum(r, 1e-300)[:, None], forward, up, method)
    seen = np.ones(len(rated), bool) if visible is None else np.asarray(visible(pos), bool)
    ok = np.isfinite(p) & seen & (r > 0)
    # toward the eye in each luminaire's frame; the intensity from each source's own table
    # (grouped by table: `PointEmitter.candela` for many luminaires sharing one photometry)
    frames = np.array([np.asarray(s.frame, dtype=np.float64) for s, _ in rated])
    local = np.einsum("kij,kj->ki", frames, -v / np.maximum(r, 1e-300)[:, None])
    intensity = np.zeros(len(rated))
    area = np.zeros(len(rated))
    groups = {}
    for k, (src, shape) in enumerate(rated):
        if ok[k]:
            groups.setdefault((id(src.table), id(shape)), []).append(k)
    for idx in groups.values():
        idx = np.asarray(idx)
        src, shape = rated[idx[0]]
        colour = np.array([np.asarray(rated[k][0].color, dtype=np.float64) @ LUMINOUS for k in idx])
        intensity[idx] = np.asarray(src.table.intensity_dir(local[idx]), dtype=np.float64) * colour
        area[idx] = shape.projected_area(local[idx])
    for k, (src, _) in enumerate(rated):
        if not (ok[k] and area[k] > 0 and intensity[k] > 0):
            out.outside.append(src.name)
            continue
        out.sources.append(GlareSource(name=src.name, luminance=float(intensity[k] / area[k]),
                                       solid_angle=float(area[k] / r[k] ** 2), position_index=float(p[k]),
                                       intensity=float(intensity[k]), projected_area=float(area[k]),
                                       distance=float(r[k]), direction=tuple(v[k] / r[k])))
    if out.sources:
        out.ugr = ugr_value([g.luminance for g in out.sources], [g.solid_angle for g in out.sources],
                            [g.position_index for g in out.sources], background_luminance)
    return out


def visible_from(rays, eye):
    """(points (k, 3)) -> (k,) bool: unoccluded from ``eye`` (shadow rays of a `SceneRays`)."""
    eye = np.asarray(eye, dtype=np.float64)

    def visible(pos):
        d = pos - eye
        dist = np.linalg.norm(d, axis=1)
        blocked = rays.engine.occluded(np.repeat(eye[None], len(pos), 0), d / dist[:, None],
                                       dist * (1 - 1e-6) - rays.offset)
        return ~np.asarray(blocked, bool)

    return visible


# ---------------------------------------------------------------------------------------------
# The report


def line_of_sight(view, up) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(forward, right, up), unit (3,) each: CIE 117's horizontal line of sight, the view's
    direction projected on the plane normal to the scene's ``up``. ValueError where the view
    looks straight up or down."""
    return look_at_basis(np.asarray(view.look_at - view.eye, dtype=np.float64) -
                         (np.asarray(view.look_at - view.eye, dtype=np.float64) @ up) * up, up)


def eye_illuminance(scene, sol, views, *, settings=None, n_rays: int = EYE_GATHER_RAYS,
                    dim: dict | None = None, light=None) -> list:
    """Per view, the `radiosity.results.grids.GridResult` of one sensor point at the eye with its
    normal along the horizontal line of sight (`line_of_sight`): the vertical illuminance, by
    the grids' own shadow rays and gather (``light``: the solution's
    `radiosity.transport.points.PointLight` where the caller has one). views : `View`s that do
    not look straight up or down."""
    from radiosity.results.grids import evaluate_grids
    from radiosity.scene.model import Grid

    eps = 1e-4 * max(scene.unit_scale, 1e-3)
    grids = []
    for v in views:
        f, r, u = line_of_sight(v, scene.up)
        a, b = eps * u, eps * r  # up x right = forward: the grid's normal is the line of sight
        grids.append(Grid(name=v.name, spacing=eps, origin=v.eye - 0.5 * (a + b), u=a, v=b))
    if not grids:
        return []
    return evaluate_grids(replace(scene, grids=grids), sol, n_rays=n_rays, settings=settings, dim=dim, light=light)


def view_ugr(scene, sol, views, settings=None, *, method: str = "cie117", dim: dict | None = None,
             light=None) -> dict:
    """{view name: ``E_v``, ``E_dir``, ``E_ind``, ``L_b``, ``UGR``, ``sources``, ``left_out``,
    ``outside``, ``position_index``, ``line_of_sight``, ``maintenance_factor``} at the eyes of
    ``views`` (`View`s, the scene's or an observer's), or ``error`` where a view has no
    horizontal line of sight or its eye is inside a solid.

    UGR is rated for the installation as new (EN 12464-1: the limits hold in new condition): the
    luminaires' luminances at MF 1 and the background E_ind = (E_v - E_dir) / MF, E_v and E_dir
    the maintained solution's, MF the luminaires' flux-weighted mean (exact for one MF and no
    daylight; daylight in the background is taken back with it). E_v is the maintained value.
    light : the solution's `radiosity.transport.points.PointLight` where the caller has one (its
    rays and its set-up serve the eyes)."""
    from radiosity.scene.maintenance import as_new
    from radiosity.transport.luminaires import make_sources, point_irradiance
    from radiosity.transport.points import SceneRays

    rays = light.rays if light is not None else SceneRays(sol)
    maintained = make_sources(scene, dim=dim)  # the light the solution holds
    sources = make_sources(as_new(scene), dim=dim)  # UGR is rated as new (EN 12464-1)
    # the background's electric light as new: the luminaires' flux-weighted mean MF
    flux = np.array([s.lumens * float(np.asarray(s.color) @ LUMINOUS) for s in sources])
    kept = np.array([s.lumens * float(np.asarray(s.color) @ LUMINOUS) for s in maintained])
    mf = float(kept.sum() / flux.sum()) if flux.sum() > 0 else 1.0
    shapes = [luminaire_shape(s, lum) for s, lum in zip(sources, scene.luminaires)]
    out, rated = {}, []
    for view in views:
        try:
            line_of_sight(view, scene.up)
            rated.append(view)
        except ValueError:
            out[view.name] = {"E_v": None, "UGR": None,
                              "error": "the view looks straight up or down: no horizontal line of sight"}
    points = eye_illuminance(scene, sol, rated, settings=settings, dim=dim, light=light,
                             n_rays=max(EYE_GATHER_RAYS, getattr(settings, "rays", 0) or 0))
    for view in rated:
        g = next((p for p in points if p.name == view.name), None)
        f, _, u = line_of_sight(view, scene.up)
        entry = {"E_v": None, "UGR": None, "line_of_sight": f.tolist()}
        if g is None or len(g.points) == 0:
            entry["error"] = "the eye is inside a solid"
            out[view.name] = entry
            continue
        E_v = float(g.illuminance[0])
        eye = view.eye[None]
        E_dir = sum(float(point_irradiance(s, eye, f[None], rays.engine, rays.offset)[0]
                          * (s.color @ LUMINOUS)) for s in maintained)
        E_ind = max(E_v - E_dir, 0.0) / mf
        res = ugr(sources, shapes, view.eye, f, u, E_ind / math.pi, method=method,
                  visible=visible_from(rays, view.eye))
        entry.update({"E_v": E_v, "E_dir": E_dir, "E_ind": E_ind, "L_b": E_ind / math.pi,
                      "UGR": res.ugr, "position_index": method, "maintenance_factor": mf,
                      "sources": [s.as_dict() for s in res.sources],
                      "left_out": res.left_out, "outside": res.outside})
        out[view.name] = entry
    return out
