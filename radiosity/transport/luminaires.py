"""Direct light: luminaires (photometric or bare point sources) and emitting surfaces, onto
elements and sensor points, with shadow rays through Embree.

The luminaires' direct irradiance on the elements is the radiosity solve's first shot:
E_i = rho_i * H_direct_i enters the right-hand side. Emitting surfaces stay in the system as
emittance (their light travels through F); for sensor points they are sampled directly by
stratified shadow rays to points on them, so their shadows are soft.

Every light source here is a `raytrace.emitters` emitter, the objects the renderer's shadow
rays evaluate too: a luminaire is a `Source` (a `raytrace.emitters.PointEmitter`: position,
frame, candela table, dimming x colour) and the emitting elements seen by sensor points are one
`raytrace.emitters.AreaEmitter` (`element_emitter`). `point_irradiance` is the emitter's own
shadow segment (`PointEmitter.illuminate_white`) times its visibility.

Luminaire frame: the aim is the photometric nadir (-z of the luminaire); C = 0 (the luminaire's
+x) is the world x axis projected on the plane normal to the aim (world y where the aim is along
x), turned by ``rotation`` degrees about the aim.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numba import njit

from radiosity.scene import tolerances
from radiosity.scene.errors import InputError
from raytrace.emitters import AreaEmitter, Isotropic, PointEmitter
from radiosity.scene.geometry import subtriangle_centroids


@dataclass(frozen=True, kw_only=True)
class Source(PointEmitter):
    """A luminaire of the scene: a `raytrace.emitters.PointEmitter` (position (3,) m, frame
    (3, 3), ``table`` the photometry or an `Isotropic` bare source, ``color`` (3,) = dimming x
    colour per channel) with its name and cache identity. The solve's first shot, the sensor
    grids and the renderer all evaluate this one object.

    photometry : radiosity.scene.photometry.Photometry or None (a bare point source)
    identity : what the direct light depends on besides dimming and colour (a cache key part)
    """

    name: str
    identity: str
    photometry: object = None

    @property
    def scale(self) -> np.ndarray:
        """(3,) dimming times colour per channel (the emitter's ``color``)."""
        return self.color

    @cached_property
    def lumens(self) -> float:
        """Luminous flux of the source, lm, before dimming."""
        return self.luminous_flux()


def luminaire_frame(aim: np.ndarray, rotation_deg: float) -> np.ndarray:
    """(3, 3) rows x, y, z of the luminaire frame: z = -aim, x from world x (or y) turned about aim."""
    z = -aim / np.linalg.norm(aim)
    ref = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = ref - (ref @ z) * z
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    r = math.radians(rotation_deg)
    # turn x and y about the aim (= -z): positive rotation is counter-clockwise seen from above
    # for a downlight, i.e. about +z
    x, y = math.cos(r) * x + math.sin(r) * y, -math.sin(r) * x + math.cos(r) * y
    return np.stack([x, y, z])


def make_sources(scene, *, dim: dict | None = None) -> list[Source]:
    """Sources of the scene's ``[[luminaires]]``; ``dim`` maps names to extra dimming factors."""
    from radiosity.scene.maintenance import source_scale
    from radiosity.scene.photometry import load_photometry

    dim = dict(dim or {})
    unknown = set(dim) - {l.name for l in scene.luminaires}
    if unknown:
        raise InputError(scene.path, "luminaires", f"no luminaire named '{sorted(unknown)[0]}' to dim")
    out = []
    for lum in scene.luminaires:
        frame = luminaire_frame(lum.aim, lum.rotation)
        # IES tilt factors for this mounting (radiosity.scene.photometry.tilt)
        phot = load_photometry(lum.photometry).mounted(frame, scene.up) if lum.photometry is not None else None
        if phot is None and lum.distribution is not None:
            phot = lum.distribution.mounted(frame, scene.up)
        ident = hashlib.sha256()
        ident.update(np.concatenate([lum.position, frame.ravel()]).tobytes())
        if lum.photometry is not None:
            ident.update(lum.photometry.read_bytes())
        elif phot is not None:
            ident.update(np.ascontiguousarray(phot.candela).tobytes())
        else:
            ident.update(repr(float(lum.intensity)).encode())
        # the maintained state (CIE 97 MF) and the spectrum's colour: radiosity.scene.maintenance
        scale = lum.dimming * dim.get(lum.name, 1.0) * lum.color * source_scale(lum)
        table = phot if phot is not None else Isotropic(float(lum.intensity))
        out.append(Source(name=lum.name, position=np.asarray(lum.position, dtype=np.float64),
                          frame=frame, table=table, color=np.asarray(scale, dtype=np.float64),
                          photometry=phot, identity=ident.hexdigest()))
    return out


def _visible(intersector, visibility, origins, dirs, tmax) -> np.ndarray:
    """(m,) fraction of light passing each shadow segment: ``visibility`` (see
    radiosity.transport.specular.transmission: panes let some through) or plain occlusion."""
    if visibility is not None:
        d = dirs / np.linalg.norm(dirs, axis=1)[:, None]
        return visibility(origins, d, tmax)
    return 1.0 - intersector.occluded(origins, dirs, tmax)


def point_irradiance(source: PointEmitter, points, normals, intersector, offset: float, *,
                     visibility=None) -> np.ndarray:
    """Direct irradiance (m,) lux from one point emitter (before its colour/scale) at points
    (m, 3) m with unit normals (m, 3), shadowed by the scene (through panes where
    ``visibility`` says): the emitter's own shadow segments (`PointEmitter.illuminate_white`)
    times their visibility, as the renderer computes it."""
    sr = source.illuminate_white(points, normals, offset)
    out = np.zeros(len(sr.valid))
    idx = np.nonzero(sr.valid & (sr.irradiance[:, 0] > 0))[0]  # no ray where no light would pass
    if len(idx) == 0:
        return out
    seen = _visible(intersector, visibility, sr.origins[idx], sr.directions[idx], sr.tmax[idx])
    out[idx] = seen * sr.irradiance[idx, 0]
    return out


def element_points(mesh, per_side: int = 2):
    """Sample points on every element: the centres of a per_side x per_side sub-grid of each
    quad (per_side^2 sub-triangle centroids of each triangle). Returns ((ne*k, 3) m, k)."""
    v = mesh.vertices
    c = mesh.elem_corners
    a, b, cc = v[c[:, 0]], v[c[:, 1]], v[c[:, 2]]
    d = v[np.maximum(c[:, 3], 0)]
    quad = c[:, 3] >= 0
    n = per_side
    g = (np.arange(n) + 0.5) / n
    s, t = np.meshgrid(g, g, indexing="ij")
    s, t = s.ravel(), t.ravel()
    pq = a[:, None] + s[None, :, None] * (b - a)[:, None] + t[None, :, None] * (d - a)[:, None]
    bary = subtriangle_centroids(n)  # triangles: centroids of the n^2 sub-triangles
    pt = a[:, None] + bary[None, :, 0:1] * (b - a)[:, None] + bary[None, :, 1:2] * (cc - a)[:, None]
    pts = np.where(quad[:, None, None], pq, pt)
    return pts.reshape(-1, 3), n * n


def uncovered_weights(points, normals, intersector, offset: float, k: int) -> np.ndarray:
    """(m,) weights averaging k consecutive points per element over those not covered by
    a solid standing on the surface (the ray along the normal meets a back face first: the
    point lies under a box or inside a wall that touches the surface). An element straddling a
    box's footprint then takes the light of its visible part, not a mix with the dark under the
    box; an element covered at every point gets plain weights (it is hidden anyway)."""
    hits = intersector.intersect(points + offset * normals, normals)
    free = ~(hits.hit & hits.backface)
    w = free.reshape(-1, k).astype(np.float64)
    n = w.sum(axis=1, keepdims=True)
    w = np.where(n > 0, w / np.maximum(n, 1), 1.0 / k)
    return w.ravel()


def element_direct(mesh, sources, intersector, hidden, *, per_side: int = 2,
                   skip=None) -> np.ndarray:
    """Direct irradiance of each source on each element, averaged over sample points: the
    straight light only, every surface (a pane too) casting its shadow. The light by way of
    planar mirrors and panes is the beam tracer's caustic polygons (radiosity.transport.beams),
    exact element averages, one path per light.

    skip : (ne,) bool, elements that take no direct light (panes: what reaches a pane passes
        through it, and is counted where it lands)
    Returns (n_sources, ne) float64 lux, before each source's scale (dimming x colour).
    """
    pts, k = element_points(mesh, per_side)
    normals = np.repeat(mesh.elem_normal, k, axis=0)
    offset = tolerances.SURFACE_OFFSET * mesh.diagonal
    out = np.zeros((len(sources), mesh.n_elements))
    weights = uncovered_weights(pts, normals, intersector, offset, k)
    for i, src in enumerate(sources):
        h = point_irradiance(src, pts, normals, intersector, offset)
        h = (h * weights).reshape(-1, k).sum(axis=1)
        out[i] = np.where(hidden | (skip if skip is not None else False), 0.0, h)
    return out


def element_emitter(vertices, corners, emittance, hidden):
    """The emitting elements (emittance > 0, not hidden) as one `raytrace.emitters.AreaEmitter`
    (a quadrilateral as its triangles (0, 1, 2) and (0, 2, 3)).

    vertices (nv, 3) m; corners (ne, 4) int, -1 in column 3 for a triangle; emittance (ne, 3)
    lm/m2; hidden (ne,) bool. Returns (the emitter, (k,) the element of each of its triangles).
    """
    emitting = np.nonzero((emittance.max(axis=1) > 0) & ~hidden)[0]
    c = corners[emitting]
    quad = np.nonzero(c[:, 3] >= 0)[0]
    tri = vertices[np.concatenate([c[:, :3], c[quad][:, [0, 2, 3]]]).reshape(-1, 3)]
    elem = np.concatenate([emitting, emitting[quad]]).astype(np.int64)
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    keep = np.linalg.norm(cross, axis=1) > 0  # what AreaEmitter would drop, dropped here
    return AreaEmitter(triangles=tri[keep], exitance=emittance[elem[keep]]), elem[keep]


def stratified_emitter_points(emitter: AreaEmitter, element_of, surface_of, *,
                              samples_per_emitter: int = 256, seed=0):
    """Stratified points on an area emitter for soft direct light at sensor points
    (`raytrace.emitters.AreaEmitter.stratified_points`): each emitting surface gets at least
    about ``samples_per_emitter`` points, side^2 on each triangle with side from the surface's
    element count. element_of, surface_of : (k,) the element and surface of each triangle.
    Returns (points (s, 3) m, normals (s, 3), weights (s, 3) = L dA in cd, L = E / pi)."""
    if len(emitter.triangles) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3))
    _, first = np.unique(element_of, return_index=True)
    surfaces = np.asarray(surface_of)[first]  # the surface of each emitting element
    side = max(1, math.ceil(math.sqrt(samples_per_emitter / np.bincount(surfaces)[surfaces].min())))
    return emitter.stratified_points(side, np.random.default_rng(seed))


def area_irradiance(points, normals, samples, intersector, offset: float, *, chunk: int = 1 << 20,
                    visibility=None):
    """Direct irradiance (m, 3) lux at sensor points from emitter samples (see stratified_emitter_points):
    sum over samples of L dA cos_r cos_e / d^2, shadowed."""
    spts, snrm, sw = samples
    out = np.zeros((len(points), 3))
    for s, _, seen in shadowed_kernel(points, normals, spts, snrm, intersector, offset,
                                      chunk=chunk, visibility=visibility):
        out[s] = seen @ sw
    return out


def shadowed_kernel(points, normals, targets, target_normals, intersector, offset: float, *,
                    chunk: int = 1 << 20, visibility=None):
    """The point-to-point kernel cos_r cos_e / d^2 (1/m2) from points (m, 3) with unit normals
    to targets (k, 3) facing ``target_normals`` (k, 3), unshadowed and shadowed, in blocks of
    points: yields (slice of the points, g (b, k), g times the light shadow rays pass (b, k)).
    The rays leave each point ``offset`` m along its normal (`_visible`: through panes where
    ``visibility`` says). The kernel and the rays of the pairs it joins are compiled
    (`_kernel_block`)."""
    m, k = len(points), len(targets)
    if m == 0 or k == 0:
        return
    points = np.ascontiguousarray(points, dtype=np.float64)
    normals = np.ascontiguousarray(normals, dtype=np.float64)
    targets = np.ascontiguousarray(targets, dtype=np.float64)
    target_normals = np.ascontiguousarray(target_normals, dtype=np.float64)
    per = max(1, chunk // k)
    for start in range(0, m, per):
        s = slice(start, start + per)
        b = len(points[s])
        g = np.empty((b, k))
        count = _kernel_block(points[s], normals[s], targets, target_normals, float(offset), g)
        seen = g.copy()
        if count:
            origins = np.empty((count, 3))
            dirs = np.empty((count, 3))
            tmax = np.empty(count)
            flat = np.empty(count, np.int64)
            _kernel_rays(points[s], normals[s], targets, float(offset), g, origins, dirs, tmax, flat)
            seen.reshape(-1)[flat] *= _visible(intersector, visibility, origins, dirs, tmax)
        yield s, g, seen


@njit(cache=True)
def _kernel_block(points, normals, targets, target_normals, offset, g):  # pragma: no cover - compiled
    """g (b, k) = cos_r cos_e / d^2 where both cosines are positive, else 0, from the points lifted
    ``offset`` along their normals; returns how many pairs are positive."""
    count = 0
    for i in range(points.shape[0]):
        px = points[i, 0] + offset * normals[i, 0]
        py = points[i, 1] + offset * normals[i, 1]
        pz = points[i, 2] + offset * normals[i, 2]
        for j in range(targets.shape[0]):
            vx, vy, vz = targets[j, 0] - px, targets[j, 1] - py, targets[j, 2] - pz
            d2 = vx * vx + vy * vy + vz * vz
            dist = np.sqrt(d2)
            cos_r = (vx * normals[i, 0] + vy * normals[i, 1] + vz * normals[i, 2]) / dist
            cos_e = -(vx * target_normals[j, 0] + vy * target_normals[j, 1] + vz * target_normals[j, 2]) / dist
            if cos_r > 0 and cos_e > 0:
                g[i, j] = cos_r * cos_e / d2
                count += 1
            else:
                g[i, j] = 0.0
    return count


@njit(cache=True)
def _kernel_rays(points, normals, targets, offset, g, origins, dirs, tmax, flat):  # pragma: no cover - compiled
    """The shadow rays of the pairs with g > 0, in row-major order: origins (c, 3), directions
    (point to target, not normalised), tmax (c,) m and the flat index of each pair in g."""
    c = 0
    k = targets.shape[0]
    for i in range(points.shape[0]):
        px = points[i, 0] + offset * normals[i, 0]
        py = points[i, 1] + offset * normals[i, 1]
        pz = points[i, 2] + offset * normals[i, 2]
        for j in range(k):
            if g[i, j] > 0:
                vx, vy, vz = targets[j, 0] - px, targets[j, 1] - py, targets[j, 2] - pz
                origins[c, 0], origins[c, 1], origins[c, 2] = px, py, pz
                dirs[c, 0], dirs[c, 1], dirs[c, 2] = vx, vy, vz
                tmax[c] = np.sqrt(vx * vx + vy * vy + vz * vz) * (1 - 1e-6) - offset
                flat[c] = i * k + j
                c += 1
