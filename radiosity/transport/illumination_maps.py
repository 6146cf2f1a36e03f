"""Illumination maps (Arvo 1986): the luminaires' light by way of glass solids and faceted mirrors.

Which objects (`map_objects`): a *glass solid* is a ``[[surfaces]]`` entry that closes a solid
(a box, a closed mesh: `radiosity.scene.geometry.closed_surfaces`) with a transmitting material
(it refracts with ``ior``, Fresnel at each face, total internal reflection inside); a *faceted
mirror* is an entry whose mirror polygons lie in at least ``MIN_FACET_PLANES`` distinct planes.
Single planar mirrors and panes stay with the beam tracer (`radiosity.transport.beams`): it is
exact there. The beams take the map objects as occluders only (``plan_beams(absorbing=)``) and
the straight shadow rays stop at every pane, a glass solid's faces included, so no light is
counted twice.

Rays (`raytrace.light_tracing`) leave each luminaire toward each object only, stratified over the
cone that holds the object (`object_cone`: the narrower of its bounding sphere's cone and the
cone of its facets, so a lamp inside a reflector's bowl shoots the bowl's side of the sphere
only; directions in the cone of an earlier object are left to that one); each carries
I(direction) x solid angle / rays lm. At the first diffuse surface a ray's flux is counted on
the element it lands on: an element's first-shot light is the flux landing on it over its area
(`IlluminationMaps.element_irradiance`, which finds a refined mesh's elements the same way; the
light the solve reflects, and the element's `Solution.caustic`), so no texel spreads a caustic
across an element's edge. The same flux is splatted bilinearly into
the polygon's *illumination map*: a lattice of nodes ``[solve] map_texel`` apart in the
polygon's plane (`PlaneMap`; 5, 2, 1, 0.5 cm at the draft, balanced, fine and reference
presets). A node's irradiance is its flux over its area, the integral of its bilinear tent over
the polygon (sampled on the polygon's elements), so a uniform irradiance is reproduced exactly
and the map conserves the flux; the map is the detail the display and the render show.

A sensor grid's own map, at the grid's spacing: `radiosity.transport.sensor_maps`.

The maps are saved beside the solution (MAPS_FILE) and shown at texel resolution by
`radiosity.results.map_display` (a VTK point cloud, the render's split elements) and
`radiosity.results.export.map_textures` (glTF textures).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from radiosity.scene import tolerances
from raytrace.optics.colour import LUMINOUS

#: a mirror surface whose polygons lie in at least this many planes is a faceted mirror (maps);
#: with fewer it is planar mirrors (image sources and beams)
MIN_FACET_PLANES = 4
#: rays per luminaire and object: this many per texel of the object's surface area, within
#: [MIN_RAYS, MAX_RAYS] (a cone of directions costs what its object can light, not the sphere)
RAYS_PER_TEXEL = 64
MIN_RAYS = 1 << 17
MAX_RAYS = 1 << 21
#: element sample points per texel side for the node areas and element means
SAMPLES_PER_TEXEL = 2
#: at most this many sample points per element side
MAX_SAMPLES_PER_SIDE = 48
#: seed of the ray stream (the solve and the grids each trace the same rays every run)
SEED = 1986
#: the most nodes one map may have (a receiving polygon or a grid at ``map_texel``): 4e6 nodes
#: hold 128 MB of flux and area
MAX_MAP_NODES = 4_000_000


@dataclass
class MapObject:
    """One object the rays are aimed at: the [[surfaces]] entry, its kind, bounding sphere
    (centre (3,) m, radius m), surface area m2, for glass whether its polygons face inward, and
    its polygons as triangles (k, 3, 3) m (the cone of directions that holds them; None: the
    bounding sphere's cone)."""

    surface: int
    kind: str  # "glass" | "facets"
    centre: np.ndarray
    radius: float
    area: float
    inward: bool = False
    triangles: np.ndarray | None = None


def _normals_areas(polys):
    """(unit normals (k, 3), areas (k,) m2) of polygons; triangles at once, others one by one."""
    from radiosity.scene.geometry import polygon_normal_area

    if all(len(p) == 3 for p in polys):
        tri = np.asarray(polys, dtype=np.float64)
        n = 0.5 * np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        a = np.linalg.norm(n, axis=1)
        return n / np.where(a > 0, a, 1.0)[:, None], a
    na = [polygon_normal_area(p) for p in polys]
    return np.array([n for n, _ in na]).reshape(-1, 3), np.array([a for _, a in na])


def _planes(polys) -> int:
    """How many distinct planes the polygons lie in."""
    n, _ = _normals_areas(polys)
    scale = max(float(np.ptp(np.concatenate(polys), axis=0).max()), 1e-300)
    d = np.einsum("ij,ij->i", n, np.array([p[0] for p in polys])) / scale
    return len(np.unique(np.round(np.column_stack([n, d]), 6), axis=0))


def _triangles(polys) -> np.ndarray:
    """(k, 3, 3) m, the polygons as triangles (a mesh's triangular facets as they are)."""
    from radiosity.scene.geometry import triangulate_polygon

    if all(len(p) == 3 for p in polys):
        return np.asarray(polys, dtype=np.float64).reshape(-1, 3, 3)
    return np.concatenate([np.asarray(p, float)[None] if len(p) == 3 else
                           triangulate_polygon(np.asarray(p, float)) for p in polys])


def _signed_volume(tris: np.ndarray) -> float:
    return float(np.einsum("kj,kj->", tris[:, 0], np.cross(tris[:, 1], tris[:, 2]))) / 6.0


def map_objects(scene) -> list:
    """The scene's glass solids and faceted mirrors (see the module doc), as `MapObject`s."""
    from radiosity.scene.geometry import closed_surfaces
    from radiosity.scene.materials import MIRROR, PANE, material_kinds

    kind = material_kinds(scene.materials)[0]
    closed = closed_surfaces(scene)
    out = []
    for i, s in enumerate(scene.surfaces):
        kinds = kind[np.asarray(s.material_ids, dtype=np.int64)]
        polys = [np.asarray(p, float) for p in s.polygons]
        if not polys:
            continue
        what = None
        if closed[i] and np.any(kinds == PANE):
            what = "glass"
        else:
            mirror = [p for p, k in zip(polys, kinds) if k == MIRROR]
            if mirror and _planes(mirror) >= MIN_FACET_PLANES:
                what = "facets"
        if what is None:
            continue
        pts = np.concatenate(polys)
        centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        radius = float(np.linalg.norm(pts - centre, axis=1).max())
        area = float(_normals_areas(polys)[1].sum())
        tris = _triangles(polys)
        out.append(MapObject(surface=i, kind=what, centre=centre, radius=radius, area=area,
                             inward=what == "glass" and _signed_volume(tris) < 0, triangles=tris))
    return out


def triangle_optics(materials, tri_material, tri_surface, objects):
    """`raytrace.light_tracing.Optics` of triangles with material (nt,) and surface (nt,) ids:
    mirrors (under the material rule) and transmitting materials are specular; a glass solid's
    faces refract, other transmitting triangles are panes."""
    from raytrace.light_tracing import Optics
    from radiosity.scene.materials import MIRROR, PANE, material_kinds

    kind = material_kinds(materials)[0][tri_material]
    spec_m = np.array([m.specular for m in materials], dtype=np.float64)
    trans_m = np.array([m.transmittance for m in materials], dtype=np.float64)
    glass = np.isin(tri_surface, [o.surface for o in objects if o.kind == "glass"])
    inward = np.isin(tri_surface, [o.surface for o in objects if o.kind == "glass" and o.inward])
    mirror = np.where((kind == MIRROR)[:, None] | (kind == PANE)[:, None], spec_m[tri_material], 0.0)
    return Optics(specular=(kind == MIRROR) | (kind == PANE),
                  target=np.isin(tri_surface, [o.surface for o in objects]),
                  normal=None, flip=inward, mirror=mirror,
                  transmittance=np.where((kind == PANE)[:, None], trans_m[tri_material], 0.0),
                  ior=np.array([m.ior for m in materials], dtype=np.float64)[tri_material],
                  thin=(kind == PANE) & ~glass)


def with_normals(optics, triangles):
    """The optics with the right-hand unit normals of ``triangles`` (nt, 3, 3)."""
    from dataclasses import replace

    n = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
    return replace(optics, normal=n)


def ray_count(obj: MapObject, texel: float, per_texel: int = RAYS_PER_TEXEL) -> int:
    """Rays per luminaire toward ``obj``: ``per_texel`` per texel of its surface area, within
    [MIN_RAYS, MAX_RAYS] (see RAYS_PER_TEXEL)."""
    return int(np.clip(per_texel * obj.area / texel**2, MIN_RAYS, MAX_RAYS))


def object_cone(position, obj: MapObject) -> tuple[np.ndarray, float]:
    """(axis (3,), cos of the half-angle) of the cone of directions from ``position`` that holds
    ``obj``: the narrower of its bounding sphere's cone and its triangles' cone (a lamp inside a
    reflector's bounding sphere would otherwise shoot the whole sphere, most of it past the
    bowl)."""
    from raytrace.light_tracing import sphere_cone, triangles_cone

    axis, cos_max = sphere_cone(position, obj.centre, obj.radius)
    if obj.triangles is not None:
        a2, c2 = triangles_cone(position, obj.triangles)
        if c2 > cos_max:
            return a2, c2
    return axis, cos_max


#: rays traced at once (bounds the light paths' arrays: a batch's segments are a few hundred MB
#: at most)
BATCH_RAYS = 1 << 18


def light_path_batches(engine, optics, objects, sources, texel: float, *, max_events: int,
                       offset: float, seed: int = SEED, per_texel: int = RAYS_PER_TEXEL):
    """Light paths of every luminaire toward every object (`raytrace.light_tracing.trace_light`),
    flux in lm per channel (the source's dimming and colour included), in batches of at most
    BATCH_RAYS rays: yields LightPaths. ``ray_count(obj, texel, per_texel)`` rays per
    luminaire and object, stratified over its cone (`object_cone`); directions an earlier
    object's cone holds are left to that object (a ray may still land on any of the objects
    first)."""
    from raytrace.light_tracing import cone_rays, trace_light

    rng = np.random.default_rng(seed)
    for src in sources:
        cones = []
        for obj in objects:
            axis, cos_max = object_cone(src.position, obj)
            d, omega = cone_rays(axis, cos_max, ray_count(obj, texel, per_texel), rng)
            n = len(d)
            for a, c in cones:  # the directions an earlier cone took are that object's
                d = d[d @ a < c]
            cones.append((axis, cos_max))
            for s in range(0, len(d), BATCH_RAYS):
                dd = d[s:s + BATCH_RAYS]
                flux = (src.candela(dd) * omega / n)[:, None] * np.asarray(src.color, float)[None, :]
                o = np.broadcast_to(np.asarray(src.position, float), dd.shape).copy()
                yield trace_light(engine, optics, o, dd, flux, max_events=max_events,
                                  offset=offset, rng=rng)


def trace_sources(engine, optics, objects, sources, texel: float, *, max_events: int,
                  offset: float, seed: int = SEED):
    """`light_path_batches` merged into one LightPaths."""
    from raytrace.light_tracing import LightPaths

    return LightPaths.merge(list(light_path_batches(engine, optics, objects, sources, texel,
                                                    max_events=max_events, offset=offset, seed=seed)))


@dataclass
class PlaneMap:
    """An illumination map over a planar receiver: nodes ``origin + i su u + j sv v``.

    origin (3,) m; u, v (3,) unit axes in the plane; normal (3,) unit (the receiving side);
    step (su, sv) m; shape (nu, nv) nodes; flux (nu, nv, 3) lm splatted; area (nu, nv) m2, the
    integral of each node's bilinear tent over the receiver.
    """

    origin: np.ndarray
    u: np.ndarray
    v: np.ndarray
    normal: np.ndarray
    step: tuple
    shape: tuple
    flux: np.ndarray = None
    area: np.ndarray = None

    def __post_init__(self):
        if self.flux is None:
            self.flux = np.zeros(self.shape + (3,))
        if self.area is None:
            self.area = np.zeros(self.shape)

    def weights(self, points):
        """Bilinear weights of points (m, 3): (flat node indices (m, 4) int64, weights (m, 4))."""
        rel = np.asarray(points, float) - self.origin
        nu, nv = self.shape
        x = np.clip(rel @ self.u / self.step[0], 0.0, nu - 1.0)
        y = np.clip(rel @ self.v / self.step[1], 0.0, nv - 1.0)
        i0 = np.minimum(np.floor(x).astype(np.int64), max(nu - 2, 0))
        j0 = np.minimum(np.floor(y).astype(np.int64), max(nv - 2, 0))
        fx, fy = x - i0, y - j0
        i1, j1 = np.minimum(i0 + 1, nu - 1), np.minimum(j0 + 1, nv - 1)
        idx = np.stack([i0 * nv + j0, i1 * nv + j0, i0 * nv + j1, i1 * nv + j1], axis=1)
        w = np.stack([(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy], axis=1)
        return idx, w

    def splat(self, points, flux) -> None:
        """Add flux (m, 3) lm at points (m, 3) m into the nodes."""
        idx, w = self.weights(points)
        flat = self.flux.reshape(-1, 3)
        for c in range(3):
            np.add.at(flat[:, c], idx.ravel(), (w * np.asarray(flux)[:, c:c + 1]).ravel())

    def add_area(self, points, areas) -> None:
        """Add sample points (m, 3) of areas (m,) m2 into the node areas."""
        idx, w = self.weights(points)
        np.add.at(self.area.reshape(-1), idx.ravel(), (w * np.asarray(areas)[:, None]).ravel())

    @property
    def irradiance(self) -> np.ndarray:
        """(nu, nv, 3) lux at the nodes (0 where a node has no area)."""
        a = self.area[..., None]
        return np.where(a > 0, self.flux / np.where(a > 0, a, 1.0), 0.0)

    @property
    def unplaced(self) -> np.ndarray:
        """(3,) lm splatted on nodes without area (not carried to any element)."""
        return self.flux[self.area <= 0].sum(axis=0)

    def sample(self, points) -> np.ndarray:
        """(m, 3) lux, the bilinear interpolation of the node irradiance at points (m, 3)."""
        idx, w = self.weights(points)
        e = self.irradiance.reshape(-1, 3)
        return np.einsum("mk,mkc->mc", w, e[idx])

    def node_points(self) -> np.ndarray:
        """(nu * nv, 3) m, the node positions (row-major, as the flat indices)."""
        nu, nv = self.shape
        i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
        return (self.origin + (i.ravel() * self.step[0])[:, None] * self.u
                + (j.ravel() * self.step[1])[:, None] * self.v)


def _plane_map(points, normal, texel: float) -> PlaneMap:
    """A map whose node lattice covers points (m, 3) lying in the plane of ``normal``."""
    from raytrace.optics.frame import frame_from_normal

    t, b = frame_from_normal(np.asarray(normal, float)[None])
    u, v = t[0], b[0]
    cu, cv = points @ u, points @ v
    lo_u, lo_v = cu.min(), cv.min()
    nu = max(2, int(math.ceil((cu.max() - lo_u) / texel - 1e-9)) + 1)
    nv = max(2, int(math.ceil((cv.max() - lo_v) / texel - 1e-9)) + 1)
    origin = lo_u * u + lo_v * v + float(points[0] @ normal) * np.asarray(normal, float)
    return PlaneMap(origin=origin, u=u, v=v, normal=np.asarray(normal, float),
                    step=(texel, texel), shape=(nu, nv))


def _element_samples(mesh, elems, texel: float):
    """Sample points of elements (indices): (points (m, 3), area (m,) m2, element (m,))."""
    from radiosity.transport.luminaires import element_points

    side = int(np.clip(math.ceil(SAMPLES_PER_TEXEL * math.sqrt(mesh.elem_area[elems].max()) / texel),
                       1, MAX_SAMPLES_PER_SIDE))
    pts, k = element_points(SimpleNamespace(vertices=mesh.vertices, elem_corners=mesh.elem_corners[elems]), side)
    return pts, np.repeat(mesh.elem_area[elems] / k, k), np.repeat(elems, k)


@dataclass(frozen=True)
class Landings:
    """Where the maps' rays landed, as traced: points (h, 3) m on the receiving polygons, their
    unit normals (h, 3), flux (h, 3) lm."""

    points: np.ndarray
    normals: np.ndarray
    flux: np.ndarray


def landing_elements(mesh, landings: Landings) -> np.ndarray:
    """(h,) int64, the element of ``mesh`` each landing point lies on (-1 where none does): a
    ray down the normal from a surface offset above the point, as far as a surface offset
    below it (either side of the polygon), so a refined mesh's new elements find their own."""
    from raytrace.intersect import Intersector

    out = np.full(len(landings.points), -1, dtype=np.int64)
    if len(out) == 0:
        return out
    tris, tri_elem = mesh.element_triangles()
    engine = Intersector(tris)
    off = tolerances.SURFACE_OFFSET * max(mesh.diagonal, 1e-9)
    for side in (1.0, -1.0):
        todo = np.flatnonzero(out < 0)
        if len(todo) == 0:
            break
        n = side * landings.normals[todo]
        hit = engine.intersect(landings.points[todo] + off * n, -n, tmax=2.0 * off)
        found = hit.hit
        out[todo[found]] = tri_elem[hit.triangle[found]]
    return out


@dataclass
class IlluminationMaps:
    """The maps of a solve: {polygon index: PlaneMap}, the texel size (m) and, as traced (not
    saved with the maps), where the rays landed (`Landings`, or None)."""

    texel: float
    maps: dict = field(default_factory=dict)
    landings: Landings | None = None

    def element_irradiance(self, mesh) -> np.ndarray:
        """(ne, 3) lux on ``mesh``'s elements (the solve's, or a refinement of its polygons): the
        flux landing on each element over its area, counted where the rays land (no texel's
        spread across an element's edge); for maps read back without their landings, each
        element's mean of its polygon's map. 0 off the maps."""
        if self.landings is not None:
            elem = landing_elements(mesh, self.landings)
            acc = np.zeros((mesh.n_elements, 3))
            on = elem >= 0
            np.add.at(acc, elem[on], self.landings.flux[on])
            return acc / mesh.elem_area[:, None]
        out = np.zeros((mesh.n_elements, 3))
        poly = mesh.patch_polygon[mesh.elem_patch]
        for p, m in self.maps.items():
            elems = np.flatnonzero(poly == p)
            if len(elems) == 0:
                continue
            pts, a, e = _element_samples(mesh, elems, self.texel)
            acc = np.zeros((mesh.n_elements, 3))
            np.add.at(acc, e, m.sample(pts) * a[:, None])
            out[elems] = acc[elems] / mesh.elem_area[elems, None]
        return out

    def total_flux(self) -> np.ndarray:
        """(3,) lm splatted into the maps."""
        return sum((m.flux.reshape(-1, 3).sum(axis=0) for m in self.maps.values()), np.zeros(3))

    def arrays(self) -> dict:
        """The maps as plain arrays (for an npz): ``texel``, ``polygons`` (p,) and per map k
        ``k_frame`` (4, 3: origin, u, v, normal) m, ``k_step`` (2,) m, ``k_flux`` (nu, nv, 3)
        lm, ``k_area`` (nu, nv) m2."""
        out = {"texel": np.array(self.texel), "polygons": np.array(sorted(self.maps), dtype=np.int64)}
        for p, m in self.maps.items():
            out[f"{p}_frame"] = np.stack([m.origin, m.u, m.v, m.normal])
            out[f"{p}_step"] = np.array(m.step, dtype=np.float64)
            out[f"{p}_flux"] = m.flux
            out[f"{p}_area"] = m.area
        return out

    @classmethod
    def from_arrays(cls, data) -> "IlluminationMaps":
        """The inverse of `arrays` (a mapping of arrays, e.g. an open npz)."""
        out = cls(texel=float(data["texel"]))
        for p in np.asarray(data["polygons"]).tolist():
            f = np.asarray(data[f"{p}_frame"], dtype=np.float64)
            flux = np.asarray(data[f"{p}_flux"], dtype=np.float64)
            out.maps[int(p)] = PlaneMap(origin=f[0], u=f[1], v=f[2], normal=f[3],
                                        step=tuple(np.asarray(data[f"{p}_step"]).tolist()),
                                        shape=flux.shape[:2], flux=flux,
                                        area=np.asarray(data[f"{p}_area"], dtype=np.float64))
        return out


#: the file beside solution.npz that keeps the maps at texel resolution
MAPS_FILE = "illumination_maps.npz"


def maps_writer(maps: IlluminationMaps):
    """A writer(tmp_path, run_id) of MAPS_FILE for `radiosity.results.solution.Solution.save`."""

    def write(tmp, run_id):
        with open(tmp, "wb") as f:
            np.savez_compressed(f, run_id=np.array(run_id), **maps.arrays())

    return write


def load_maps(out_dir, run_id) -> IlluminationMaps | None:
    """The maps saved with the solution of ``run_id`` in ``out_dir``; None where there are none
    (or the file is from another run)."""
    from pathlib import Path

    path = Path(out_dir) / MAPS_FILE
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            if run_id is None or str(data["run_id"]) != str(run_id):
                return None
            return IlluminationMaps.from_arrays(data)
    except (ValueError, OSError, KeyError):
        return None


def polygon_maps(mesh, tri_patch, paths, texel: float) -> IlluminationMaps:
    """Splat the diffuse hits of ``paths`` (triangles of ``mesh.patch_triangles()``, whose patch
    is ``tri_patch``) into one map per receiving polygon; node areas from the polygon's elements."""
    out = IlluminationMaps(texel=texel)
    if len(paths.triangle) == 0:
        return out
    patch = tri_patch[paths.triangle]
    out.landings = Landings(points=paths.points, normals=mesh.patch_normal[patch], flux=paths.flux)
    poly = mesh.patch_polygon[patch]
    elem_poly = mesh.patch_polygon[mesh.elem_patch]
    for p in np.unique(poly):
        sel = poly == p
        elems = np.flatnonzero(elem_poly == p)
        normal = mesh.patch_normal[patch[sel][0]]
        corners = mesh.elem_corners[elems]
        verts = mesh.vertices[corners[corners >= 0]]
        m = _plane_map(verts, normal, texel)
        pts, a, _ = _element_samples(mesh, elems, texel)
        m.add_area(pts, a)
        m.splat(paths.points[sel], paths.flux[sel])
        out.maps[int(p)] = m
    return out


@dataclass
class MapsResult:
    """What the pipeline's stage returns: element irradiance (ne, 3) lux, the maps, the summary
    record (rays, caustic flux lm, ...)."""

    irradiance: np.ndarray
    maps: IlluminationMaps
    record: dict


def scene_triangles(scene):
    """The scene's polygons as triangles: ((nt, 3, 3) m, material (nt,), surface (nt,) int64)."""
    from radiosity.scene.geometry import triangulate_polygon

    tris, mat, surf = [], [], []
    for s in scene.surfaces:
        for poly, mid in zip(s.polygons, s.material_ids):
            p = np.asarray(poly, float)
            t = p[None] if len(p) == 3 else triangulate_polygon(p)  # a mesh's facets are triangles
            tris.append(t)
            mat += [int(mid)] * len(t)
            surf += [s.index] * len(t)
    return np.concatenate(tris), np.array(mat, dtype=np.int64), np.array(surf, dtype=np.int64)


def tracer(scene, triangles, tri_material, tri_surface, objects):
    """(Intersector, Optics, offset m) for light rays through triangles (nt, 3, 3) m with their
    material and surface ids (nt,)."""
    from raytrace.intersect import Intersector

    engine = Intersector(triangles)
    optics = with_normals(triangle_optics(scene.materials, tri_material, tri_surface, objects), triangles)
    diag = float(np.linalg.norm(np.ptp(triangles.reshape(-1, 3), axis=0)))
    return engine, optics, tolerances.SURFACE_OFFSET * diag


def trace_scene(scene, triangles, tri_material, tri_surface, objects, sources, settings):
    """The light paths of the luminaires ``sources`` by way of ``objects`` through the scene's
    triangles (nt, 3, 3) m with their material and surface ids (nt,), ``settings.map_texel``
    setting the rays per object (`ray_count`). Returns (LightPaths, the Intersector over the
    triangles)."""
    engine, optics, offset = tracer(scene, triangles, tri_material, tri_surface, objects)
    paths = trace_sources(engine, optics, objects, sources, settings.map_texel,
                          max_events=2 * settings.specular_depth, offset=offset)
    return paths, engine


def check_texels(scene, texel: float) -> None:
    """Raise InputError (``solve.map_texel``) where a map of a polygon of the scene would have
    more than MAX_MAP_NODES nodes."""
    from radiosity.scene.errors import InputError
    from radiosity.scene.geometry import plane_frame, to_plane

    extents = []
    for s in scene.surfaces:
        for p in s.polygons:
            q = to_plane(np.asarray(p, float), plane_frame(np.asarray(p, float)))
            extents.append((np.ptp(q, axis=0) * math.sqrt(2), s.label))  # any in-plane axes
    for ext, label in extents:
        nodes = float(np.prod(ext / texel + 2))
        if nodes > MAX_MAP_NODES:
            raise InputError(scene.path, "solve.map_texel",
                             f"{texel:g} m gives {nodes:.3g} texels on {label} (at most "
                             f"{MAX_MAP_NODES:.0e}): use a larger texel")


def first_shot(scene, mesh, sources, settings, objects=None) -> MapsResult | None:
    """The maps' first-shot light on ``mesh``'s elements; None where the scene has no glass
    solid or faceted mirror (or no luminaire). The rays are traced through the mesh's patches
    (``specular_depth`` passes through a solid: twice as many specular events); an element's
    light is the flux landing on it over its area (`IlluminationMaps.element_irradiance`), the
    polygons' maps (`polygon_maps`, ``map_texel``) its detail for display."""
    objects = map_objects(scene) if objects is None else objects
    if not objects or not sources:
        return None
    check_texels(scene, settings.map_texel)
    triangles, tri_patch = mesh.patch_triangles()
    paths, _ = trace_scene(scene, triangles, mesh.patch_material[tri_patch],
                           mesh.patch_surface[tri_patch], objects, sources, settings)
    texel = settings.map_texel
    maps = polygon_maps(mesh, tri_patch, paths, texel)
    H = maps.element_irradiance(mesh)
    record = {"rays": int(paths.rays), "objects": [{"surface": scene.surfaces[o.surface].label,
                                                    "kind": o.kind} for o in objects],
              "texel_m": texel, "maps": len(maps.maps),
              "aimed_lm": float(paths.aimed_flux @ LUMINOUS),
              "caustic_lm": float(paths.flux.sum(axis=0) @ LUMINOUS),
              "elements_lm": float((H @ LUMINOUS) @ mesh.elem_area),
              "unplaced_lm": float(sum((m.unplaced for m in maps.maps.values()), np.zeros(3)) @ LUMINOUS),
              "dropped_lm": float(paths.lost_flux @ LUMINOUS)}
    return MapsResult(irradiance=H, maps=maps, record=record)


def skip_reason(scene) -> str:
    """Why the stage does not run (the summary's "skipped" entry)."""
    if not scene.luminaires:
        return "no luminaires in the scene"
    return (f"no glass solid (a closed surface with a transmitting material) or faceted mirror "
            f"(mirror polygons in {MIN_FACET_PLANES} or more planes) in the scene")


def grid_map(origin, u, v, texel: float) -> PlaneMap:
    """A map over the rectangle origin + [0, 1] u + [0, 1] v, nodes on its corners, node areas
    the tents' exact integrals over it (quarter cells at corners, half along edges)."""
    lu, lv = float(np.linalg.norm(u)), float(np.linalg.norm(v))
    nu, nv = max(2, int(math.ceil(lu / texel)) + 1), max(2, int(math.ceil(lv / texel)) + 1)
    su, sv = lu / (nu - 1), lv / (nv - 1)
    n = np.cross(u, v)
    m = PlaneMap(origin=np.asarray(origin, float), u=np.asarray(u, float) / lu,
                 v=np.asarray(v, float) / lv, normal=n / np.linalg.norm(n), step=(su, sv),
                 shape=(nu, nv))
    wu = np.full(nu, su)
    wu[[0, -1]] *= 0.5
    wv = np.full(nv, sv)
    wv[[0, -1]] *= 0.5
    m.area = np.outer(wu, wv)
    return m
