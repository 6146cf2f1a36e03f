"""Daylight coefficients: per sky patch, the illuminance it gives every sensor point, direct and
by way of the room's surfaces, so that an hour's illuminance is one matrix product with the
hour's patch luminances (Tregenza and Waters 1983; the radiosity form of Radiance's two-phase
method).

The steps, for a sky split into n patches (`radiosity.daylight.patches`) plus the ground:

1. First shot. From every element, ``rays`` stratified cosine-weighted rays from random points
   on it; a ray that leaves the scene (through a gap, or through panes with their Fresnel slab
   transmittance, `radiosity.transport.specular.transmission`) lands in the patch its
   direction falls in, or on the ground below the horizon. With a patch of unit luminance,
   the element's irradiance is pi / rays times the transmittance summed over its rays into
   that patch: D (ne, n + 1) lux per cd/m2.
2. One radiosity solve per patch, all at once, by the solve's own stages: the mesh
   (`radiosity.mesh.build.build_mesh`), its form factors from the same cache
   (`radiosity.formfactors.stage.form_factors`) and the same patch system
   (`radiosity.transport.system.solve`: (I - rho K) B = rho D_patch, mirrors' primed unknowns)
   with one white right-hand side per patch and colour channel. Up to
   `radiosity.transport.system.DENSE_LIMIT` patches it is factored once per colour (LU);
   beyond, Gauss-Seidel runs on three columns at a time. Element irradiance H = F B + D,
   reflected radiosity rho H, per channel.
3. At each sensor point (`radiosity.transport.sensors.grid_points`): the direct part (the sky
   component and the externally reflected one, from the ground) by the grids' own sampler of
   the sky through the openings (`radiosity.transport.sky.sky_irradiance` with the patches
   handed in as a `radiosity.transport.sky.PatchSky`: each opening sampled over its solid angle
   by Arvo's spherical triangles, the other directions by stratified cosine-weighted rays
   where the point is not inside a closed shell), and the interreflected part through a gather operator G (k, ne), built once: the
   stratified cosine-weighted gather of `radiosity.transport.points.gather_indirect` as a
   matrix (its hits, through mirrors and panes by ray trees, are the same for every patch), so
   the indirect coefficients are G rho H.

The result keeps, per grid, ``direct`` and ``indirect`` (k, n + 1) in lux per cd/m2 of the
patch (luminous: the channels combined with LUMINOUS); the annual loop
(`radiosity.daylight.annual`) applies the sun's own shadow rays for its direct part and its
nearest patches for the interreflected part.

Frames: patches live in a local frame (x east, y north, z up); `local_to_scene` turns it into
the scene's (``up`` and ``north``, degrees from the scene's +y axis to north, clockwise seen
from above, as `[site] north` defines it).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from radiosity.transport.system import DENSE_LIMIT
from raytrace.optics.colour import LUMINOUS

#: rays traced per batch
RAY_BATCH = 1 << 20


def local_to_scene(up, north: float = 0.0) -> np.ndarray:
    """(3, 3) R with columns east, north, up in scene coordinates: scene = R @ local; the
    frame of `radiosity.scene.daylight_tables.Site.basis` (north: degrees from the scene's +y axis,
    clockwise seen from above; a y-up scene takes -z, glTF's forward, for +y)."""
    from radiosity.scene.daylight_tables import Site

    return Site(up=np.asarray(up, dtype=np.float64), north=float(north)).basis().T


@dataclass
class DaylightCoefficients:
    """Per grid: points (k, 3) m, normals (k, 3), ``direct`` and ``indirect`` (k, n + 1) lux per
    cd/m2 (columns: the sky patches, then the ground); ``frame`` (3, 3) local (E, N, up) to
    scene; ``element`` (ne, n + 1) the elements' total (first shot + interreflected) luminous
    irradiance per cd/m2, for inspection; ``stats`` counts and timings; ``rays`` the mesh's
    SceneRays (the sun's shadow rays use it)."""

    patches: object
    frame: np.ndarray
    names: list
    points: list
    normals: list
    direct: list
    indirect: list
    shape: list = field(default_factory=list)
    element: np.ndarray | None = None
    stats: dict = field(default_factory=dict)
    rays: object = None  # radiosity.transport.points.SceneRays over the mesh, for the sun's rays

    def illuminance(self, g: int, sky, sun_patches=None) -> np.ndarray:
        """(h, k) lux at grid ``g`` for hourly luminances ``sky`` (h, n + 1) cd/m2 (patches and
        ground), plus ``sun_patches`` (h, n + 1) the sun spread over its nearest patches, which
        only the interreflected part takes (the sun's direct part is traced on its own)."""
        out = sky @ (self.direct[g] + self.indirect[g]).T
        if sun_patches is not None:
            out += sun_patches @ self.indirect[g].T
        return out


def sky_columns(dirs, frame, patches) -> np.ndarray:
    """(m,) column of each unit scene direction (m, 3): its patch, or n for the ground."""
    local = dirs @ frame  # scene -> local: R^T d, as rows
    idx = patches.index(local)
    return np.where(idx >= 0, idx, patches.n)


def _cosine_dirs(normals, m, side, rng):
    """(len(normals) * side^2, 3) stratified cosine-weighted directions about each normal."""
    from raytrace.optics.frame import frame_from_normal
    from raytrace.sampling import cosine_hemisphere

    n = side * side
    cells = np.arange(n)
    u1 = ((cells % side)[None] + rng.random((m, n))) / side
    u2 = ((cells // side)[None] + rng.random((m, n))) / side
    local = cosine_hemisphere(u1.ravel(), u2.ravel()).reshape(m, n, 3)
    t, b = frame_from_normal(normals)
    d = local[..., 0:1] * t[:, None] + local[..., 1:2] * b[:, None] + local[..., 2:3] * normals[:, None]
    return d.reshape(-1, 3)


def sky_transmittance(rays, origins, dirs) -> np.ndarray:
    """(m,) fraction of each ray (unit dirs) that leaves the scene: 1 in the open, the panes'
    Fresnel transmittance through glass, 0 where something opaque (or a mirror) is in the way."""
    vis = rays.visibility()
    if vis is not None:
        return vis(origins, dirs, np.full(len(origins), np.inf))
    hits = rays.engine.intersect(origins, dirs)
    return (~hits.hit).astype(np.float64)


def sky_coefficients(owner_points, owner_normals, rays, patches, frame, n_rays, rng,
                     *, owner_of=None, n_owners=None) -> np.ndarray:
    """(n_owners, n + 1) first-shot irradiance, lux per cd/m2 of each patch (and the ground),
    estimated by stratified cosine-weighted rays: pi / rays times the transmittance of the
    rays that leave the scene into each patch.

    owner_points : callable (i0, i1, per, rng) -> (count, per, 3) ray origins for owners
        i0..i1 (points on the elements, or the sensor points repeated); owner_normals (n_owners, 3).
    """
    n_owners = len(owner_normals) if n_owners is None else n_owners
    side = max(1, int(math.isqrt(n_rays)))
    per = side * side
    ncol = patches.n + 1
    out = np.zeros((n_owners, ncol))
    step = max(1, RAY_BATCH // per)
    for i0 in range(0, n_owners, step):
        i1 = min(n_owners, i0 + step)
        nn = owner_normals[i0:i1]
        pts = owner_points(i0, i1, per, rng)  # (m, per, 3)
        dirs = _cosine_dirs(nn, i1 - i0, side, rng)
        origins = (pts + rays.offset * nn[:, None, :]).reshape(-1, 3)
        T = sky_transmittance(rays, origins, dirs)
        col = sky_columns(dirs, frame, patches)
        owner = np.repeat(np.arange(i1 - i0), per)
        keep = T > 0
        acc = np.bincount(owner[keep] * ncol + col[keep], weights=T[keep], minlength=(i1 - i0) * ncol)
        out[i0:i1] = acc.reshape(i1 - i0, ncol) * (math.pi / per)
    return out


def element_sampler(sol):
    """owner_points for the elements of a mesh (anything with ``vertices`` and
    ``elem_corners``): uniform random points on each element (its fan triangles, picked in
    proportion to their areas)."""
    from raytrace.sampling import sample_triangle

    c = sol.elem_corners
    v = sol.vertices
    quad = c[:, 3] >= 0
    a0, b0, c0 = v[c[:, 0]], v[c[:, 1]], v[c[:, 2]]
    d0 = v[np.where(quad, c[:, 3], c[:, 2])]
    area1 = 0.5 * np.linalg.norm(np.cross(b0 - a0, c0 - a0), axis=1)
    area2 = np.where(quad, 0.5 * np.linalg.norm(np.cross(c0 - a0, d0 - a0), axis=1), 0.0)
    frac2 = area2 / np.maximum(area1 + area2, 1e-300)

    def sample(i0, i1, per, rng):
        m = i1 - i0
        second = rng.random((m, per)) < frac2[i0:i1, None]
        p0 = np.repeat(a0[i0:i1], per, axis=0)
        p1 = np.where(second.reshape(-1, 1), np.repeat(c0[i0:i1], per, axis=0), np.repeat(b0[i0:i1], per, axis=0))
        p2 = np.where(second.reshape(-1, 1), np.repeat(d0[i0:i1], per, axis=0), np.repeat(c0[i0:i1], per, axis=0))
        u = rng.random((2, m * per))
        return sample_triangle(p0, p1, p2, u[0], u[1]).reshape(m, per, 3)

    return sample


def point_sampler(points):
    """owner_points for sensor points: each point repeated."""

    def sample(i0, i1, per, rng):
        return np.repeat(points[i0:i1, None, :], per, axis=1)

    return sample


def gather_operator(points, normals, rays, n_rays, *, seed=0, specular_depth=4, specular_threshold=1e-3):
    """G (k, ne) scipy CSR float64: the indirect irradiance at sensor points is G (B - E), the
    stratified cosine-weighted gather of `radiosity.transport.points.gather_indirect` (through
    mirrors and panes by ray trees) kept as the weights of the elements its rays land on."""
    from scipy.sparse import coo_matrix

    k = len(points)
    ne = len(rays.normals)
    side = max(1, int(math.isqrt(n_rays)))
    n = side * side
    rng = np.random.default_rng(seed)
    rows, cols, vals = [], [], []
    step = max(1, RAY_BATCH // n)
    for s in range(0, k, step):
        p, nn = points[s:s + step], normals[s:s + step]
        m = len(p)
        dirs = _cosine_dirs(nn, m, side, rng)
        origins = np.repeat(p + rays.offset * nn, n, axis=0)
        if rays.spec is not None:
            from radiosity.formfactors.ray_trees import trace_tree

            owner = np.repeat(np.arange(m), n)
            r, e, w, _ = trace_tree(rays.engine, rays.tri_elem, rays.normals, rays.spec, origins, dirs,
                                    owner, 1.0 / n, rays.offset, specular_depth, specular_threshold,
                                    deposit="radiance")
        else:
            hits = rays.engine.intersect(origins, dirs)
            ok = hits.hit & ~hits.backface
            r = np.repeat(np.arange(m), n)[ok]
            e = rays.tri_elem[hits.triangle[ok]]
            w = np.full(len(r), 1.0 / n)
        rows.append(r + s)
        cols.append(e)
        vals.append(w)
    G = coo_matrix((np.concatenate(vals) if vals else np.zeros(0),
                    (np.concatenate(rows) if rows else np.zeros(0, int),
                     np.concatenate(cols) if cols else np.zeros(0, int))), shape=(k, ne))
    return G.tocsr()


def solve_columns(mesh, ff, rho_m, spec, D, settings, *, tolerance=1e-6):
    """Reflected element radiosity (3, ne, m) lm/m2 and irradiance (3, ne, m) lux for m
    right-hand sides: D (ne, m) the elements' first-shot irradiance (lux), white light.

    The solve's own patch system (`radiosity.transport.system.solve`), the first shot each
    column in each colour channel (channels [red columns, green columns, blue columns]), no
    emission: LU factors up to `radiosity.transport.system.DENSE_LIMIT` patches, else
    Gauss-Seidel to ``tolerance``; hidden elements take no part."""
    from dataclasses import replace

    from radiosity.transport import system

    m = D.shape[1]
    dense = mesh.n_patches <= system.DENSE_LIMIT
    st = replace(settings, method="lu" if dense else "gauss-seidel", tolerance=tolerance)
    rho = np.repeat(rho_m, m, axis=1)  # (nm, 3 m): each colour's reflectance over its m columns
    H, B, _ = system.solve(mesh, ff, system.Shot(direct=np.tile(D, (1, 3))),
                           system.Materials(rho=rho, emittance=np.zeros_like(rho), spec=spec), st)
    return B.reshape(len(D), 3, m).transpose(1, 0, 2), H.reshape(len(D), 3, m).transpose(1, 0, 2)


def point_coefficients(points, normals, rays, openings, patches, frame, n_rays: int, *, seed: int = 0) -> np.ndarray:
    """(k, n + 1) the sky's first shot at sensor points (k, 3) with unit normals (k, 3), lux per
    cd/m2 of each patch (and the ground): `radiosity.transport.sky.sky_irradiance` over the
    openings (``openings``: `radiosity.transport.sky.Openings` with the scene's portals) with
    ``n_rays`` a point over the openings and as many outside them, through gaps and panes."""
    from radiosity.transport.sky import PatchSky, sky_irradiance

    table = PatchSky(columns=lambda d: sky_columns(d, frame, patches), n=patches.n + 1)
    free, panes = sky_irradiance(points, normals, table, openings, n_rays, portal_rays=n_rays, seed=seed)
    return free + panes


def daylight_coefficients(scene, patches, settings=None, *, frame=None, element_rays=256,
                          point_rays=1024, gather_rays=None, seed=0, use_cache=True, log=None,
                          backend=None, portals: bool = True) -> DaylightCoefficients:
    """Daylight coefficients of every ``[[grids]]`` entry of ``scene`` (see the module doc).

    patches : radiosity.daylight.patches.SkyPatches; frame : (3, 3) local-to-scene rotation
    (default: `local_to_scene(scene.up, north)` with `[site] north` where the scene has one);
    element_rays, point_rays : sky rays per element and per sensor point; gather_rays : the
    points' gather rays (default: settings.rays); portals : the points' sky through the
    openings by their solid angles (`point_coefficients`; False: by stratified hemisphere rays
    alone, the method before, for comparison).
    """
    from radiosity.formfactors.stage import form_factors, resolve_backend
    from radiosity.mesh.build import build_mesh
    from radiosity.mesh.envelope import scene_envelope
    from radiosity.scene.materials import has_specular, specular_patches
    from radiosity.scene.settings import settings_for
    from radiosity.transport.points import SceneRays
    from radiosity.transport.sensors import grid_points
    from radiosity.transport.system import scene_materials

    say = log or (lambda msg: None)
    t = {}
    settings = settings if settings is not None else settings_for(scene)
    frame = local_to_scene(scene.up, float(getattr(scene.site, "north", 0.0) or 0.0)) if frame is None else frame
    t0 = time.perf_counter()
    mesh = build_mesh(scene, settings.max_patch_area, settings.max_element_area)
    t["meshing"] = time.perf_counter() - t0
    say(f"meshed: {mesh.n_patches} patches, {mesh.n_elements} elements")

    t0 = time.perf_counter()
    spec = specular_patches(scene.materials, mesh.patch_material) if has_specular(scene.materials) else None
    ff, ff_record = form_factors(mesh, settings, backend=resolve_backend(backend or settings.backend),
                                 specular=spec, use_cache=use_cache)
    cached = ff_record["cached"]
    t["form_factors"] = time.perf_counter() - t0
    say(f"form factors: {ff.backend} ({'cached' if cached else ff.renderer})")

    mats = scene.materials
    rho_m = scene_materials(mats).rho
    ne = mesh.n_elements
    espec = specular_patches(mats, mesh.elem_material) if spec is not None else None
    rays = SceneRays.of_mesh(mesh, espec)
    rng = np.random.default_rng(seed)

    t0 = time.perf_counter()
    D = sky_coefficients(element_sampler(mesh), mesh.elem_normal, rays, patches, frame, element_rays, rng)
    D[ff.hidden] = 0.0
    if espec is not None:
        from radiosity.scene.materials import PANE

        D[espec.kind == PANE] = 0.0  # a pane has no diffuse surface to receive light
    t["element_sky_rays"] = time.perf_counter() - t0
    say(f"sky rays: {element_rays} per element into {patches.n} patches and the ground")

    t0 = time.perf_counter()
    refl, H = solve_columns(mesh, ff, rho_m, spec, D, settings, tolerance=min(settings.tolerance, 1e-5))
    t["solve"] = time.perf_counter() - t0
    dense = mesh.n_patches <= DENSE_LIMIT
    say(f"solved {D.shape[1]} right-hand sides ({'LU' if dense else 'iterated'})")

    t0 = time.perf_counter()
    depth, threshold = int(settings.specular_depth), float(settings.specular_threshold)
    names, pts_l, nrm_l, dir_l, ind_l, shapes = [], [], [], [], [], []
    envelope = scene_envelope(scene)
    openings = None
    if portals:
        from radiosity.transport.portals import scene_portals
        from radiosity.transport.sky import Openings

        openings = Openings(rays.engine, rays.tri_elem, rays.normals, rays.spec, rays.offset,
                            scene_portals(scene, rays.engine, envelope))
    for g, grid in enumerate(scene.grids):
        pts, normal, shape, index, axes = grid_points(grid, rays, scene.up, scene.path, envelope=envelope)
        normals = np.tile(normal, (len(pts), 1))
        if portals:
            direct = point_coefficients(pts, normals, rays, openings, patches, frame, point_rays, seed=seed + 2 + g)
        else:
            direct = sky_coefficients(point_sampler(pts), normals, rays, patches, frame, point_rays, rng)
        G = gather_operator(pts, normals, rays, gather_rays or settings.rays, seed=seed + 1,
                            specular_depth=depth, specular_threshold=threshold)
        indirect = sum(LUMINOUS[c] * np.asarray(G @ refl[c]) for c in range(3))
        names.append(grid.name)
        pts_l.append(pts)
        nrm_l.append(normals)
        dir_l.append(direct)
        ind_l.append(indirect)
        shapes.append((shape, index, axes))
    t["grids"] = time.perf_counter() - t0
    element = np.tensordot(LUMINOUS, H, axes=1)
    stats = {"patches": mesh.n_patches, "elements": ne, "sky_patches": patches.n, "mf": patches.mf,
             "element_rays": element_rays, "point_rays": point_rays,
             "point_sampler": "openings by solid angle" if portals else "hemisphere rays",
             "gather_rays": int(gather_rays or settings.rays),
             "form_factors": {"backend": ff.backend, "cached": cached},
             "solver": "LU" if dense else "gauss-seidel",
             "timings": t}
    return DaylightCoefficients(patches=patches, frame=frame, names=names, points=pts_l,
                                normals=nrm_l, direct=dir_l, indirect=ind_l, shape=shapes,
                                element=element, stats=stats, rays=rays)
