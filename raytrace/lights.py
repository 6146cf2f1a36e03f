"""Direct light by shadow rays: the light sources of a scene (`Lights`: emitting triangles
sampled by power then by solid angle or area, point luminaires, and the sun), the one-sample
irradiance estimator `direct_irradiance`, and the per-triangle average
`triangle_direct_irradiance` that the caller subtracts from the solution in ``direct="rays"``
mode (so no light is counted twice).

Every shadow ray follows the rule of `raytrace.panes`: it passes straight through clear panes
(thin, smooth, transmitting) times their Fresnel slab transmittance, and anything else blocks
it. Light that reaches a surface straight from a source through a clear pane is therefore the
shadow rays', and `triangle_direct_irradiance` (the same estimator) subtracts exactly that from
the solution. The sun (`raytrace.sun.SunLight`, ``RenderScene.sun``) is always sampled by its
own ray per point (a direction in its disc), never in the "one" source choice; a participating
medium attenuates its ray to where it leaves the scene's bounds (`scene_bounds`)."""

from __future__ import annotations

import numba
import numpy as np

from .optics.bsdf import lambert_sample_array
from .sampling import mis_weight, sample_triangle
from .emitters import AreaEmitter
from .medium import miss_distance
from .optics.colour import LUMINOUS, luminance
from .panes import PaneShadows
from .scene_arrays import RenderScene
from .spherical import dot3, solid_angle_of, spherical_triangle_sample, sub3
from .tables import grid_shape
from .tracer import RAY_OFFSET, Tracer

#: an emitting triangle subtending more than this solid angle (sr) at a shaded point is sampled
#: uniformly in solid angle (Arvo 1995), a smaller one uniformly in area
SOLID_ANGLE_SAMPLING = 1e-3
#: how many samples the final gather's G cosine rays count as in the heuristic of the emitters'
#: multiple importance sampling (`direct_irradiance` with ``gather``): one, against the one light
#: sample -- pbrt's one light and one BSDF sample. Counted as G (Veach's multi-sample form) they
#: take the emitters wherever their density is comparable to the light sample's, and their
#: hit-or-miss noise then dominates: 16 spp RMSE +36 % on the office against the light sample
#: alone, where counting them as one gives -1 % (and the furnace's 99th-percentile pixel 2 %
#: instead of 58 %; notes/fix-mis.md)
GATHER_MIS_SAMPLES = 1


@numba.njit(cache=True, nogil=True, inline="always")
def _unit(a):  # pragma: no cover - compiled
    ln = np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    if ln == 0.0:
        return (0.0, 0.0, 0.0), 0.0
    return (a[0] / ln, a[1] / ln, a[2] / ln), ln


@numba.njit(cache=True, nogil=True, inline="always")
def _moved_triangle(triangles, motion, k, time):  # pragma: no cover - compiled
    """The vertices of triangle k displaced by its motion at ``time``."""
    sx = motion[k, 0] * time
    sy = motion[k, 1] * time
    sz = motion[k, 2] * time
    v0 = (triangles[k, 0, 0] + sx, triangles[k, 0, 1] + sy, triangles[k, 0, 2] + sz)
    v1 = (triangles[k, 1, 0] + sx, triangles[k, 1, 1] + sy, triangles[k, 1, 2] + sz)
    v2 = (triangles[k, 2, 0] + sx, triangles[k, 2, 1] + sy, triangles[k, 2, 2] + sz)
    return v0, v1, v2


@numba.njit(cache=True, nogil=True, inline="always")
def _solid_angle(o, v0, v1, v2):  # pragma: no cover - compiled
    """The solid angle (sr) the triangle subtends at o (`raytrace.spherical`)."""
    return abs(solid_angle_of(sub3(v0, o), sub3(v1, o), sub3(v2, o)))


@numba.njit(cache=True, nogil=True)
def _area_samples(p, n, u2, u1, cdf, ltri, prob, larea, lnormal, triangles, motion, time,
                  emitted, offset, omega_min, origin, dirs, tmax, contrib, pdf, valid):  # pragma: no cover
    """One area-emitter sample per point: the emitting triangle by its power (``cdf`` over
    ``ltri``, probabilities ``prob``), then a point on it -- uniform in the solid angle it
    subtends where that exceeds ``omega_min`` (sr; near the triangle, where the area
    density's 1/r^2 would make the variance unbounded), else uniform in area. Writes the shadow
    ray (origin lifted along n, unit direction, length to the emitter), the irradiance it
    brings if unblocked: Le cos_x Omega / prob, or Le cos_x cos_y / r^2 area / prob, and the
    density of its direction within the area group, pdf (1/sr: prob / Omega, or
    prob r^2 / (area cos_y); `_area_pdf` evaluates the same density for any direction); valid =
    the point sees the emitter's front."""
    total = cdf[cdf.shape[0] - 1]
    nl = cdf.shape[0]
    for i in range(p.shape[0]):
        valid[i] = False
        x = u1[i] * total
        lo = 0
        hi = nl - 1
        while lo < hi:  # first index with cdf > x
            mid = (lo + hi) // 2
            if cdf[mid] > x:
                hi = mid
            else:
                lo = mid + 1
        j = lo
        k = ltri[j]
        o = (p[i, 0] + offset * n[i, 0], p[i, 1] + offset * n[i, 1], p[i, 2] + offset * n[i, 2])
        v0, v1, v2 = _moved_triangle(triangles, motion, k, time[i])
        ln = (lnormal[j, 0], lnormal[j, 1], lnormal[j, 2])
        height = (o[0] - v0[0]) * ln[0] + (o[1] - v0[1]) * ln[1] + (o[2] - v0[2]) * ln[2]
        if not height > 0.0:
            continue  # behind the one-sided emitter
        # the solid angle decides the strategy
        omega = _solid_angle(o, v0, v1, v2)
        if omega > omega_min:
            w, omega = spherical_triangle_sample(o, v0, v1, v2, u2[i, 0], u2[i, 1])
            if omega <= 0.0:
                continue
            cos_y = -dot3(w, ln)
            if cos_y <= 0.0:
                continue
            r = height / cos_y  # distance to the emitter's plane along w
            cos_x = w[0] * n[i, 0] + w[1] * n[i, 1] + w[2] * n[i, 2]
            g = omega / prob[j]
            dens = prob[j] / omega
        else:
            a = (v0[0] - o[0], v0[1] - o[1], v0[2] - o[2])
            b = (v1[0] - o[0], v1[1] - o[1], v1[2] - o[2])
            c = (v2[0] - o[0], v2[1] - o[1], v2[2] - o[2])
            su = np.sqrt(u2[i, 0])
            b1 = su * (1.0 - u2[i, 1])
            b2 = su * u2[i, 1]
            wx = b[0] * b1 + c[0] * b2 + a[0] * (1.0 - b1 - b2)
            wy = b[1] * b1 + c[1] * b2 + a[1] * (1.0 - b1 - b2)
            wz = b[2] * b1 + c[2] * b2 + a[2] * (1.0 - b1 - b2)
            r2 = wx * wx + wy * wy + wz * wz
            r = np.sqrt(r2)
            if not r > 0.0:
                continue
            w = (wx / r, wy / r, wz / r)
            cos_y = -dot3(w, ln)
            cos_x = w[0] * n[i, 0] + w[1] * n[i, 1] + w[2] * n[i, 2]
            if cos_y <= 0.0:
                continue
            g = cos_y / r2 * larea[j] / prob[j]
            dens = prob[j] * r2 / (larea[j] * cos_y)
        if cos_x <= 0.0 or not r > 2.0 * offset:
            continue
        g *= cos_x
        origin[i, 0] = o[0]
        origin[i, 1] = o[1]
        origin[i, 2] = o[2]
        dirs[i, 0] = w[0]
        dirs[i, 1] = w[1]
        dirs[i, 2] = w[2]
        tmax[i] = r - 2.0 * offset
        for ch in range(3):
            contrib[i, ch] = emitted[k, ch] * g
        pdf[i] = dens
        valid[i] = True


@numba.njit(cache=True, nogil=True)
def _area_pdf(o, n, y, rows, ltri, prob, larea, lnormal, triangles, motion, time, offset,
              omega_min, out):  # pragma: no cover - compiled
    """The density (1/sr, within the area group) with which `_area_samples` draws the direction
    from the lifted origins o (m, 3) (normals n (m, 3)) to the points y (m, 3) on the emitting
    triangles of area-group rows ``rows`` (m,): prob / Omega where the triangle subtends more
    than omega_min at o, else prob r^2 / (area cos_y); 0 where `_area_samples` would not
    draw it (behind the emitter or the receiver, or within 2 offset)."""
    for i in range(o.shape[0]):
        out[i] = 0.0
        j = rows[i]
        if j < 0:
            continue
        k = ltri[j]
        oi = (o[i, 0], o[i, 1], o[i, 2])
        v0, v1, v2 = _moved_triangle(triangles, motion, k, time[i])
        ln = (lnormal[j, 0], lnormal[j, 1], lnormal[j, 2])
        height = (oi[0] - v0[0]) * ln[0] + (oi[1] - v0[1]) * ln[1] + (oi[2] - v0[2]) * ln[2]
        if not height > 0.0:
            continue
        w, r = _unit((y[i, 0] - oi[0], y[i, 1] - oi[1], y[i, 2] - oi[2]))
        cos_y = -dot3(w, ln)
        cos_x = w[0] * n[i, 0] + w[1] * n[i, 1] + w[2] * n[i, 2]
        if cos_y <= 0.0 or cos_x <= 0.0 or not r > 2.0 * offset:
            continue
        omega = _solid_angle(oi, v0, v1, v2)
        if omega > omega_min:
            out[i] = prob[j] / omega
        else:
            out[i] = prob[j] * r * r / (larea[j] * cos_y)


def scene_bounds(scene: RenderScene) -> tuple[np.ndarray, np.ndarray]:
    """(lo (3,), hi (3,)) metres: the bounding box of the scene's triangles (over their motion);
    where an unbounded medium ends for a ray that leaves the scene."""
    if not len(scene.triangles):
        return -np.ones(3), np.ones(3)
    pts = np.concatenate([scene.triangles.reshape(-1, 3),
                          (scene.triangles + scene.motion[:, None, :]).reshape(-1, 3)])
    return pts.min(axis=0), pts.max(axis=0)


class Lights:
    """The light sources of a scene for shadow rays: the emitting triangles (one group, sampled
    by area within it: a triangle in proportion to its power, a point uniform on it), the
    point luminaires and the sun (``scene.sun``, a `raytrace.sun.SunLight` or None; always
    sampled, by its own ray, outside the choice below).

    sampling "all": per hit one shadow ray to the area group and one to every point luminaire
    (Cook's shadow ray per light; no noise from the point sources). "one": one shadow ray per
    hit, to one source chosen in proportion to its luminous flux (the area group counts as one
    source with the emitters' total flux), so the cost does not grow with the number of
    luminaires; the stratified choice splits a pixel's N samples over the sources in proportion.
    """

    def __init__(self, scene: RenderScene, sampling: str = "all"):
        self.sampling = sampling
        # the emitting triangles as one raytrace.emitters.AreaEmitter (exitance = pi Le)
        y = scene.emitted @ LUMINOUS
        tri = np.flatnonzero(y > 0)
        v = scene.triangles[tri]
        tri = tri[np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1) > 0]
        self.area_emitter = AreaEmitter(scene.triangles[tri], np.pi * scene.emitted[tri])
        self.tri = np.ascontiguousarray(tri, dtype=np.int64)
        self.area = np.ascontiguousarray(self.area_emitter.area)
        self.normal = np.ascontiguousarray(self.area_emitter.normal)
        self.prob = np.ascontiguousarray(self.area_emitter.prob)  # within the area group
        self.cdf = np.ascontiguousarray(self.area_emitter.cdf)
        #: (nt,) int64: each scene triangle's row in the area group, -1 where it does not emit
        self.light_row = np.full(len(scene.triangles), -1, dtype=np.int64)
        self.light_row[self.tri] = np.arange(self.tri.size)
        power = np.atleast_1d(luminance(self.area_emitter.flux()))
        # point luminaires: raytrace.emitters.PointEmitter, chosen by luminous flux
        lum = [float(luminance(light.flux())) for light in scene.point_lights]
        self.points = tuple(light for light, f in zip(scene.point_lights, lum) if f > 0)
        flux = np.array([power.sum()] + [f for f in lum if f > 0])
        total = flux.sum()
        #: probabilities of [area group, point light 0, 1, ...]
        self.choice = flux / total if total > 0 else flux
        self.choice_cdf = np.cumsum(self.choice)
        #: the sun (`raytrace.sun.SunLight`) or None; not one of the ``choice`` sources
        self.sun = scene.sun if scene.sun is not None and np.any(scene.sun.illuminance > 0) else None
        #: (lo (3,), hi (3,)) m: where the sun's shadow rays leave an unbounded medium
        self.bounds = scene_bounds(scene)
        self._scene = scene
        self._shadows = None

    @property
    def area_pick(self) -> float:
        """The probability that a shadow ray goes to the area group: 1 with ``sampling="all"``,
        the group's flux share with "one"."""
        return float(self.choice[0]) if self.sampling == "one" and len(self.choice) else 1.0

    def area_pdf(self, origins, normals, triangles, points, time=None, offset: float = 0.0,
                 omega_min: float = SOLID_ANGLE_SAMPLING) -> np.ndarray:
        """(m,) 1/sr: the density with which `direct_irradiance`'s area-emitter sample draws the
        direction from the lifted origins (m, 3) m (receiver normals (m, 3)) to the points
        (m, 3) m on the scene triangles ``triangles`` (m,) int64 (0 where a triangle does not
        emit): the choice of the area group (`area_pick`), of the triangle by its power, and of
        the direction (uniform in its solid angle, or in its area). The other strategy of a
        multiple importance sampling (a gather or cosine ray that meets an emitter) weights its
        light by this density. time : (m,) or None (static); offset : m, the render's."""
        m = len(origins)
        out = np.zeros(m)
        if not m or not self.tri.size:
            return out
        tri = np.asarray(triangles, dtype=np.int64)
        rows = np.where(tri >= 0, self.light_row[np.maximum(tri, 0)], -1)
        tarr = np.zeros(m) if time is None else np.ascontiguousarray(time, dtype=np.float64)
        sc = self._scene
        _area_pdf(np.ascontiguousarray(origins, dtype=np.float64), np.ascontiguousarray(normals, dtype=np.float64),
                  np.ascontiguousarray(points, dtype=np.float64), np.ascontiguousarray(rows), self.tri, self.prob,
                  self.area, self.normal, sc.triangles, sc.motion, tarr, float(offset), float(omega_min), out)
        return out * self.area_pick

    @property
    def any(self) -> bool:
        """True where the scene has any source for shadow rays (the sun included)."""
        return bool(self.tri.size or self.points or self.sun is not None)

    @property
    def chosen(self) -> bool:
        """True where the scene has a source of the ``choice`` (an emitting triangle or a point
        luminaire), the sun left out."""
        return bool(self.tri.size or self.points)

    def shadows(self, tracer: Tracer, offset: float) -> PaneShadows:
        """The scene's `raytrace.panes.PaneShadows` for this tracer and offset (built once)."""
        sh = self._shadows
        if sh is None or sh.tracer is not tracer or sh.offset != float(offset):
            sh = self._shadows = PaneShadows(self._scene, tracer, offset)
        return sh


def direct_irradiance(scene: RenderScene, lights: Lights, tracer: Tracer, p, n, time, u2, u1, offset,
                      omega_min: float = SOLID_ANGLE_SAMPLING, known=None, transmittance=None, *,
                      gather: bool = False, u_bsdf=None):
    """Direct irradiance at points p (m, 3) with unit normals n (m, 3) on their lit side: one
    shadow ray per point to the sources of the choice -- u1 (m,) chooses the source (`Lights`)
    and, for the area group, the emitting triangle; u2 (m, 2) the point on it -- and, with a
    sun, one more toward a direction in its disc (from u2 too). An unbiased estimate of the
    irradiance from all sources. Every shadow ray passes clear panes by their slab
    transmittance (`raytrace.panes.PaneShadows`; no clear pane: one occlusion query).

    Area emitters by multiple importance sampling (Veach 1997; `raytrace.sampling.mis_weight`):
    the light sample above is one strategy, cosine-distributed rays from the point that meet an
    emitter's front the other, each weighted by the heuristic over the two densities
    (`Lights.area_pdf`; the cosine density cos / pi), so neither has unbounded variance (the
    light sample next to a large emitter, the cosine ray toward a small one).

    * ``u_bsdf`` (m, 2) in [0, 1): this function traces one cosine-distributed ray per point
      (through clear panes, as the shadow rays) and adds pi Le T w_bsdf where it meets an
      emitter (``direct="rays"`` and `triangle_direct_irradiance`);
    * ``gather`` True: the caller traces the cosine rays (the two-pass modes' final gather: G
      per point, each of weight rho / G) and adds the emission they meet weighted by
      ``mis_weight(GATHER_MIS_SAMPLES, cos / pi, 1, Lights.area_pdf)``; here the light sample is
      weighted by the complement, ``mis_weight(1, p_light, GATHER_MIS_SAMPLES, cos / pi)``.
    Neither: the light sample alone (weight 1). Point luminaires and the sun's disc are sampled
    by their shadow rays alone (weight 1): no ray of the render meets a point source, and the
    sky's table does not hold the sun's disc.

    time : (m,) or None (static). known : (m, 1 + points) int8 or None, per point and source
    ([area group, point light 0, 1, ...]) 1 = visible, 0 = hidden, -1 = unknown: no shadow ray
    is traced where it is known (Jensen's shadow photons, `raytrace.photons.maps.ShadowMap`);
    it is not used where the scene has clear panes (a pane's transmittance along the ray is not
    known from the photons), nor for the sun.
    transmittance : None, or a callable (origins (k, 3), unit
    directions (k, 3), lengths (k,)) -> (k, 3) that attenuates each unblocked shadow segment (a
    participating medium: `raytrace.medium.Medium.transmittance`); the sun's segments end where
    they leave the scene's bounds.
    Returns (E (m, 3) lux, shadow and cosine rays traced).
    """
    m = len(p)
    E = np.zeros((m, 3))
    rays = 0
    if not m or not lights.any:
        return E, rays
    if gather and u_bsdf is not None:
        raise ValueError("direct_irradiance: either the caller's gather rays or its own cosine ray, not both")
    n_bsdf = GATHER_MIS_SAMPLES if gather else (1 if u_bsdf is not None else 0)
    p = np.ascontiguousarray(p)
    n = np.ascontiguousarray(n)
    u1 = np.ascontiguousarray(u1, dtype=np.float64)
    u2 = np.ascontiguousarray(u2, dtype=np.float64)
    tarr = np.zeros(m) if time is None else np.ascontiguousarray(time, dtype=np.float64)
    shadows = lights.shadows(tracer, offset)
    if shadows.any:
        known = None
    if lights.sampling == "one":
        src = np.minimum(np.searchsorted(lights.choice_cdf, u1 * lights.choice_cdf[-1], side="right"),
                         len(lights.choice) - 1)
        pick = [lights.choice[0]] + [lights.choice[j] for j in range(1, len(lights.choice))]
    else:
        src = None
        pick = [1.0] * len(lights.choice)
    if not lights.tri.size:
        area_rows = np.zeros(0, np.int64)
    else:
        area_rows = np.arange(m) if src is None else np.flatnonzero(src == 0)
    if area_rows.size:
        pa = pick[0]
        ua = np.minimum(u1[area_rows] / pa, np.nextafter(1.0, 0.0))  # stratified within the group
        k = area_rows.size
        origin = np.empty((k, 3))
        dirs = np.empty((k, 3))
        tmax = np.empty(k)
        contrib = np.empty((k, 3))
        pdf = np.empty(k)
        valid = np.empty(k, dtype=np.bool_)
        _area_samples(p[area_rows], n[area_rows], np.ascontiguousarray(u2[area_rows]), ua,
                      lights.cdf, lights.tri, lights.prob, lights.area, lights.normal,
                      scene.triangles, scene.motion, tarr[area_rows], scene.emitted, float(offset),
                      float(omega_min), origin, dirs, tmax, contrib, pdf, valid)
        ok = np.flatnonzero(valid)
        if ok.size:
            T, nr = _shadow(shadows, origin[ok], dirs[ok], tmax[ok],
                            None if time is None else tarr[area_rows[ok]],
                            None if known is None else known[area_rows[ok], 0])
            rays += nr
            lit = np.flatnonzero(T.max(axis=1) > 0)
            ok, T = ok[lit], T[lit]
            att = 1.0 if transmittance is None else transmittance(origin[ok], dirs[ok], tmax[ok])
            w = 1.0
            if n_bsdf:
                cos_x = np.einsum("ij,ij->i", dirs[ok], n[area_rows[ok]])
                w = mis_weight(1, pdf[ok] * pa, n_bsdf, cos_x / np.pi)[:, None]
            E[area_rows[ok]] += contrib[ok] / pa * T * att * w
    if u_bsdf is not None and lights.tri.size:
        Eb, nr = _cosine_emitter_rays(scene, lights, shadows, p, n, tarr, np.ascontiguousarray(u_bsdf, dtype=np.float64),
                                      offset, omega_min, None if time is None else tarr, transmittance)
        E += Eb
        rays += nr
    for j, light in enumerate(lights.points, start=1):
        rows = np.arange(m) if src is None else np.flatnonzero(src == j)
        if not rows.size:
            continue
        # the emitter's own shadow segments (the first shot's `point_irradiance` uses the same)
        sr = light.illuminate(p[rows], n[rows], float(offset))
        ok = np.flatnonzero(sr.valid)
        if ok.size:
            T, nr = _shadow(shadows, sr.origins[ok], sr.directions[ok], sr.tmax[ok],
                            None if time is None else tarr[rows[ok]],
                            None if known is None else known[rows[ok], j])
            rays += nr
            lit = np.flatnonzero(T.max(axis=1) > 0)
            ok, T = ok[lit], T[lit]
            att = 1.0 if transmittance is None else transmittance(sr.origins[ok], sr.directions[ok], sr.tmax[ok])
            E[rows[ok]] += sr.irradiance[ok] / pick[j] * T * att
    if lights.sun is not None:
        Es, nr = sun_irradiance(lights, shadows, p, n, u2, offset, None if time is None else tarr,
                                transmittance)
        E += Es
        rays += nr
    return E, rays


def _cosine_emitter_rays(scene, lights, shadows, p, n, tarr, u, offset, omega_min, time, transmittance):
    """The cosine-ray strategy of `direct_irradiance`'s multiple importance sampling: one
    cosine-distributed ray per point p (m, 3) (normal n (m, 3), directions from u (m, 2)),
    followed through clear panes; where it meets the front of an emitting triangle it brings
    pi Le T_panes T_medium times ``mis_weight(1, cos / pi, 1, Lights.area_pdf)``.
    Returns (E (m, 3) lux, rays traced)."""
    m = len(p)
    E = np.zeros((m, 3))
    w = lambert_sample_array(n, u)
    o = p + float(offset) * n
    tri, th, back, T = shadows.through(o, w, np.inf, time)
    hit = np.flatnonzero((tri >= 0) & ~back)
    hit = hit[lights.light_row[tri[hit]] >= 0]
    if hit.size:
        y = o[hit] + th[hit, None] * w[hit]
        p_l = lights.area_pdf(o[hit], n[hit], tri[hit], y, tarr[hit], offset, omega_min)
        cos_x = np.einsum("ij,ij->i", w[hit], n[hit])
        wt = mis_weight(1, cos_x / np.pi, 1, p_l)
        att = 1.0 if transmittance is None else transmittance(o[hit], w[hit], th[hit])
        E[hit] = np.pi * scene.emitted[tri[hit]] * T[hit] * att * wt[:, None]
    return E, m


def sun_irradiance(lights: Lights, shadows: PaneShadows, p, n, u2, offset, time=None, transmittance=None):
    """The sun's share of `direct_irradiance`: per point p (m, 3) with unit normal n (m, 3) one
    direction w in the sun's disc (u2 (m, 2) in [0, 1)), E = sun.irradiance(n, w) times what the
    shadow ray toward w lets through (clear panes, to infinity) times ``transmittance`` (the
    medium's, over the ray's length to the scene's bounds). Returns (E (m, 3) lux, rays)."""
    sun = lights.sun
    m = len(p)
    E = np.zeros((m, 3))
    w = sun.directions(u2)
    Es = sun.irradiance(n, w)
    ok = np.flatnonzero(Es.max(axis=1) > 0)
    if not ok.size:
        return E, 0
    o = p[ok] + float(offset) * n[ok]
    T = shadows.transmittance(o, w[ok], np.full(ok.size, np.inf), None if time is None else time[ok])
    if transmittance is not None:
        lit = np.flatnonzero(T.max(axis=1) > 0)
        length = miss_distance(o[lit], w[ok[lit]], np.full(lit.size, np.inf), *lights.bounds)
        T[lit] *= transmittance(o[lit], w[ok[lit]], length)
    E[ok] = Es[ok] * T
    return E, int(ok.size)


def _shadow(shadows: PaneShadows, o, d, tmax, time, known):
    """(m, 3) shadow-segment transmittances (`PaneShadows.transmittance`), traced only where
    ``known`` (m,) int8 is -1 (or None; 0 = blocked, 1 = clear); returns (T, rays traced)."""
    if known is None:
        return shadows.transmittance(o, d, tmax, time), len(o)
    T = np.repeat(np.where(known == 0, 0.0, 1.0)[:, None], 3, axis=1)
    todo = np.flatnonzero(known < 0)
    if todo.size:
        T[todo] = shadows.transmittance(o[todo], d[todo], tmax[todo], None if time is None else time[todo])
    return T, int(todo.size)


def triangle_direct_irradiance(scene: RenderScene, triangles=None, *, points: int = 16,
                               light_samples: int = 4, seed: int = 0, tracer: Tracer | None = None,
                               threads=None, solid_angle_min: float = SOLID_ANGLE_SAMPLING) -> np.ndarray:
    """Direct irradiance averaged over triangles, lux (the H_direct that ``direct="rays"``
    subtracts from the solution): ``points`` stratified points per triangle times
    ``light_samples`` light samples each (stratified over the triangle's points), through the
    same estimator as the render's ``direct="rays"`` -- the emitters' (a light sample and a
    cosine ray, by multiple importance sampling), the luminaires' and the sun's light that
    arrives straight or through clear panes.

    triangles : (k,) int64 indices into scene.triangles (None: all), at time 0
    solid_angle_min : sr, emitters subtending more are sampled by solid angle, the rest by area
    Returns (k, 3) float64, lux on the front side of each triangle.
    """
    idx = np.arange(len(scene.triangles)) if triangles is None else np.asarray(triangles, dtype=np.int64)
    out = np.zeros((len(idx), 3))
    lights = Lights(scene)
    if not lights.any or not len(idx):
        return out
    tracer = tracer or Tracer(scene.triangles, scene.motion, threads=threads)
    rng = np.random.default_rng(seed)
    nsamp = points * light_samples
    gx, gy = grid_shape(points)
    lx, ly = grid_shape(nsamp)
    offset = RAY_OFFSET * scene.diagonal
    tri = scene.triangles[idx]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normal = cross / np.maximum(np.linalg.norm(cross, axis=1), 1e-300)[:, None]
    top = np.nextafter(1.0, 0.0)
    chunk = max(1, (1 << 20) // nsamp)
    cell = np.arange(nsamp) % points
    for a in range(0, len(idx), chunk):
        sl = slice(a, min(a + chunk, len(idx)))
        k = sl.stop - sl.start
        pu = np.empty((k, nsamp, 2))  # a jittered gx x gy grid per triangle (light_samples times)
        pu[..., 0] = (cell // gy + rng.random((k, nsamp))) / gx
        pu[..., 1] = (cell % gy + rng.random((k, nsamp))) / gy
        perm = np.argsort(rng.random((k, nsamp)), axis=1)  # light points: lx x ly strata, permuted
        lu = np.empty((k, nsamp, 2))
        lu[..., 0] = (perm // ly + rng.random((k, nsamp))) / lx
        lu[..., 1] = (perm % ly + rng.random((k, nsamp))) / ly
        lc = (np.argsort(rng.random((k, nsamp)), axis=1) + rng.random((k, nsamp))) / nsamp
        perm = np.argsort(rng.random((k, nsamp)), axis=1)  # the cosine rays: lx x ly strata, permuted
        bu = np.empty((k, nsamp, 2))
        bu[..., 0] = (perm // ly + rng.random((k, nsamp))) / lx
        bu[..., 1] = (perm % ly + rng.random((k, nsamp))) / ly
        pu, lu, lc, bu = np.minimum(pu, top), np.minimum(lu, top), np.minimum(lc, top), np.minimum(bu, top)
        t = tri[sl]
        v = [np.repeat(t[:, c], nsamp, axis=0) for c in range(3)]
        p = sample_triangle(v[0], v[1], v[2], pu[..., 0].ravel(), pu[..., 1].ravel())
        nn = np.repeat(normal[sl], nsamp, axis=0)
        E, _ = direct_irradiance(scene, lights, tracer, p, nn, None, lu.reshape(-1, 2), lc.ravel(), offset,
                                 solid_angle_min, u_bsdf=bu.reshape(-1, 2) if lights.tri.size else None)
        out[sl] = E.reshape(k, nsamp, 3).mean(axis=1)
    return out
