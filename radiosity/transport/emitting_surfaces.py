"""Direct light from emitting surfaces onto elements: the exact unoccluded form factor of each
emitting polygon, times the fraction of it that shadow rays find visible.

A hemicube sees a small bright emitter (the Cornell box's light, a luminous panel far away) as a
handful of pixels, so each receiver's share of it is off by the pixels its outline happens to
cover: several per cent per element, and a bias in the total, since the errors of a regular mesh
are correlated. Ray-cast rows are noisy the same way. The first bounce from emitters carries most
of the light and all of its sharpest gradients, so it is computed here as the luminaires' is
(`radiosity.transport.luminaires`):

    H_e = E_q * (1 / M) sum_points F(x, q) * V(x, q)

* F(x, q): the point-to-polygon form factor by Lambert's contour integral, exact at any
  distance (no 1 / r^2 blow-up next to the emitter), the polygon clipped to the receiver's
  hemisphere first (`radiosity.formfactors.analytic.point_to_polygon`);
* V(x, q): visibility, sum_k g_k v_k / sum_k g_k over K stratified points of the polygon, g_k the
  unoccluded point-to-point kernel cos cos / d^2 dA and v_k a shadow ray (1 = unblocked);
* M stratified points per element (`radiosity.transport.luminaires.element_points`), so a penumbra across an
  element is averaged over it; points under a solid standing on the element are left out of
  its average (`radiosity.transport.luminaires.uncovered_weights`).

The radiosity system then solves for the *reflected* radiosity R = B - E, with source
rho * (direct light of luminaires and emitters), and B = E + R: the form factors carry only
reflected light, which is smooth. Scenes with a large emitter keep the emitters in the form
factors (see SMALL_EMITTER_FRACTION).

In scenes with planar mirrors and panes (`EmitterSet` carries them) the emitters' light by way
of them is cast here too, so the extended form factors again carry only reflected light:

* through panes: V(x, q) counts each target's shadow ray with the Fresnel slab transmittance of
  the panes it crosses (`radiosity.transport.specular.transmission`), the clear part staying
  direct and the part through glass going to the caustic;
* by way of mirrors and pane reflections: image emitters clipped to the reflectors' outlines
  (`radiosity.transport.image_emitters`), to ``specular_depth`` reflections, all caustic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from radiosity.scene import tolerances
from raytrace.emitters import AreaEmitter

#: stratified points per element side (M = 4 points) and shadow-ray targets per emitting polygon
POINTS_PER_SIDE = 2
VISIBILITY_SAMPLES = 64
#: beyond this many shadow rays the emitters stay in the form factors (a large emitting mesh)
RAY_BUDGET = 200_000_000
#: emitters are cast by shadow rays when each emitting polygon is at most this fraction of the
#: scene's surface area: a large one (a luminous ceiling, a furnace room's walls) fills many
#: hemicube pixels and is no aliasing problem, and 64 targets over it would resolve its
#: shadows coarsely
SMALL_EMITTER_FRACTION = 0.02


@dataclass(frozen=True)
class EmittingPolygon:
    """One emitting polygon: outline (k, 3) m counter-clockwise from its lit side, unit normal
    (3,), emittance (3,) lm/m2, its visibility targets: points (K, 3) m and areas (K,) m2, and
    the polygon as a `raytrace.emitters.AreaEmitter` (its triangles, Lambertian), the emitter
    interface the sensor grids and the renderer use: ``emitter.flux()`` is its (3,) lm."""

    outline: np.ndarray
    normal: np.ndarray
    emittance: np.ndarray
    points: np.ndarray
    areas: np.ndarray

    @cached_property
    def emitter(self) -> AreaEmitter:
        """The polygon's triangles as a Lambertian `raytrace.emitters.AreaEmitter`."""
        from radiosity.scene.geometry import triangulate_polygon

        triangles = triangulate_polygon(self.outline, self.normal)
        return AreaEmitter(triangles, np.tile(self.emittance, (len(triangles), 1)))


def emitting_polygons(scene, *, samples: int = VISIBILITY_SAMPLES, seed: int = 0) -> list:
    """The scene's emitting polygons (emittance > 0), each with ``samples`` stratified targets."""
    from radiosity.scene.geometry import polygon_normal_area, triangulate_polygon

    rng = np.random.default_rng(seed)
    out = []
    for s in scene.surfaces:
        for poly, mid in zip(s.polygons, s.material_ids):
            emit = np.asarray(scene.materials[mid].emittance, dtype=np.float64)
            if not np.any(emit > 0):
                continue
            poly = np.asarray(poly, dtype=np.float64)
            normal, _ = polygon_normal_area(poly)
            pts, areas = _stratified_points(triangulate_polygon(poly), samples, rng)
            out.append(EmittingPolygon(outline=poly, normal=normal, emittance=emit,
                                       points=pts, areas=areas))
    return out


def all_small(emitters, scene_area: float) -> bool:
    """Whether every emitting polygon is at most SMALL_EMITTER_FRACTION of ``scene_area`` m2."""
    return all(float(e.emitter.area.sum()) <= SMALL_EMITTER_FRACTION * scene_area for e in emitters)


def _stratified_points(triangles, samples: int, rng):
    """About ``samples`` points over triangles, each triangle getting a share by area, as jittered
    points on its n x n similar sub-triangles. Returns (points (K, 3), areas (K,) m2)."""
    tri = np.array(triangles, dtype=np.float64).reshape(-1, 3, 3)
    tri_area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    pts, areas = [], []
    for t, a in zip(tri, tri_area):
        if a <= 0:
            continue
        n = max(1, int(round(math.sqrt(samples * a / tri_area.sum()))))
        for i in range(n):
            for j in range(n - i):
                for upper in (False, True):
                    if upper and i + j >= n - 1:
                        continue
                    # a random point in the sub-triangle (i, j, upper) of the n x n lattice
                    r1, r2 = rng.random(2)
                    if r1 + r2 > 1:
                        r1, r2 = 1 - r1, 1 - r2
                    if upper:
                        u, v = (i + 1 - r1) / n, (j + 1 - r2) / n
                    else:
                        u, v = (i + r1) / n, (j + r2) / n
                    pts.append(t[0] + u * (t[1] - t[0]) + v * (t[2] - t[0]))
                    areas.append(a / (n * n))
    return np.array(pts), np.array(areas)


def point_factors(points: np.ndarray, normals: np.ndarray, emitter: EmittingPolygon) -> np.ndarray:
    """(m,) unoccluded form factors from points (m, 3) m with unit normals (m, 3) to the
    emitter (Lambert's contour integral over the polygon clipped to each point's hemisphere,
    `radiosity.formfactors.analytic.point_to_polygon`); 0 behind it: it emits from its front."""
    from radiosity.formfactors.analytic import point_to_polygon

    if len(points) == 0:
        return np.zeros(0)
    return point_to_polygon(points, normals, emitter.outline)


def visible_fraction(points, normals, emitter: EmittingPolygon, intersector, offset: float,
                     *, chunk: int = 1 << 21, visibility=None) -> np.ndarray:
    """(m,) kernel-weighted fraction of the emitter's targets that shadow rays reach from each
    point (1 where none of them lies in the point's hemisphere: nothing to block); through
    panes where ``visibility`` (`radiosity.transport.specular.transmission`) says."""
    from radiosity.transport.luminaires import shadowed_kernel

    out = np.ones(len(points))
    normal = np.broadcast_to(emitter.normal, emitter.points.shape)
    for s, g, seen in shadowed_kernel(points, normals, emitter.points, normal, intersector,
                                      offset, chunk=chunk, visibility=visibility):
        total = g @ emitter.areas
        ok = total > 0
        block = out[s]  # a view
        block[ok] = (seen @ emitter.areas)[ok] / total[ok]
    return out


def ray_count(mesh, emitters) -> int:
    """Shadow rays `emitter_light` would cast at most: to every target of every emitter (twice
    through panes), and along every leg of every image chain."""
    per_point = sum(len(e.points) for e in emitters) * (2 if getattr(emitters, "panes", False) else 1)
    per_point += sum(len(emitters[c.emitter].points) * (len(c.path) + 1) for c in getattr(emitters, "chains", ()))
    return int(mesh.n_elements * POINTS_PER_SIDE ** 2 * per_point)


@dataclass(frozen=True)
class EmitterSet:
    """The emitting polygons cast by shadow rays and the optics their light passes: the
    reflectors (`radiosity.transport.image_emitters.Reflector`) and image chains of the scene's
    planar mirrors and panes, and ``spec`` the per-patch kinds (`SpecularPatches`; None without
    mirrors or panes, True for sensor points, whose shadow rays get their own).
    Iterates, indexes and counts as its polygons."""

    polygons: tuple
    reflectors: tuple = ()
    chains: tuple = ()
    spec: object = None

    def __len__(self):
        return len(self.polygons)

    def __iter__(self):
        return iter(self.polygons)

    def __getitem__(self, i):
        return self.polygons[i]

    @property
    def panes(self) -> bool:
        """Whether the patches (``spec``) hold a pane: shadow rays then see through glass."""
        from radiosity.scene.materials import PANE, SpecularPatches

        return isinstance(self.spec, SpecularPatches) and bool(np.any(self.spec.kind == PANE))

    def light(self, points, normals, intersector, offset: float, scale: float, visibility=None):
        """(m, 3) lux at points (m, 3) m with unit normals (m, 3) by way of the reflectors:
        `radiosity.transport.image_emitters.image_light` over this set's chains."""
        from radiosity.transport.image_emitters import image_light

        if not self.chains:
            return np.zeros((len(points), 3))
        return image_light(points, normals, self.polygons, self.chains, self.reflectors, intersector,
                           offset, scale, visibility=visibility)


def emitter_set(scene, polygons, depth: int, threshold: float, spec=None):
    """An `EmitterSet` of ``polygons`` with the scene's reflectors and their image chains to
    ``depth`` reflections and weights down to ``threshold`` (the ``[solve]`` settings
    ``specular_depth`` and ``specular_threshold``); None where there would be more than
    `radiosity.transport.image_emitters.MAX_IMAGE_CHAINS` chains."""
    from radiosity.transport.image_emitters import MAX_IMAGE_CHAINS, image_chains, scene_reflectors

    reflectors = tuple(scene_reflectors(scene)) if spec is not None else ()
    chains = image_chains(polygons, reflectors, depth, threshold, limit=MAX_IMAGE_CHAINS) if reflectors else ()
    if chains is None:
        return None
    return EmitterSet(tuple(polygons), reflectors, tuple(chains), spec)


def emitter_light(mesh, emitters, intersector, hidden, *, visibility=None, skip=None):
    """Each element's irradiance from the emitting polygons, averaged over M stratified points
    (see the module doc); 0 for hidden and ``skip`` (ne,) elements (panes).

    emitters : a list of `EmittingPolygon` or an `EmitterSet` (whose image chains add the light
        by way of mirrors and pane reflections)
    visibility : shadow rays through panes (`radiosity.transport.specular.transmission` over
        the mesh's patch triangles), or None
    Returns (total (ne, 3) lux, caustic (ne, 3) lux: the part of total by way of mirrors or
    panes).
    """
    from radiosity.transport.luminaires import element_points, uncovered_weights

    pts, k = element_points(mesh, POINTS_PER_SIDE)
    normals = np.repeat(mesh.elem_normal, k, axis=0)
    off = np.asarray(hidden, dtype=bool) | (np.asarray(skip, dtype=bool) if skip is not None else False)
    keep = np.repeat(~off, k)
    offset = tolerances.SURFACE_OFFSET * mesh.diagonal
    weights = uncovered_weights(pts, normals, intersector, offset, k)
    keep &= weights > 0
    total = np.zeros((len(pts), 3))
    caustic = np.zeros((len(pts), 3))
    for em in emitters:
        f = np.zeros(len(pts))
        f[keep] = point_factors(pts[keep], normals[keep], em)
        live = f > 0
        if not live.any():
            continue
        clear = f.copy()
        clear[live] *= visible_fraction(pts[live], normals[live], em, intersector, offset)
        total += clear[:, None] * em.emittance[None, :]
        if visibility is not None:
            through = f.copy()
            through[live] *= visible_fraction(pts[live], normals[live], em, intersector, offset,
                                              visibility=visibility)
            glass = np.maximum(through - clear, 0.0)[:, None] * em.emittance[None, :]
            total += glass
            caustic += glass
    if getattr(emitters, "chains", ()):
        idx = np.nonzero(keep)[0]
        img = np.zeros((len(pts), 3))
        img[idx] = emitters.light(pts[idx], normals[idx], intersector, offset, mesh.diagonal, visibility)
        total += img
        caustic += img

    def per_element(a):
        return (a * weights[:, None]).reshape(-1, k, 3).sum(axis=1)

    return per_element(total), per_element(caustic)


def emitter_direct(mesh, emitters, intersector, hidden) -> np.ndarray:
    """(ne, 3) lux: each element's direct irradiance from the emitting polygons (no mirrors or
    panes), `emitter_light`'s total."""
    return emitter_light(mesh, emitters, intersector, hidden)[0]


def imaged_emitters(scene, summary, depth: int, threshold: float):
    """The `EmitterSet` of a scene with mirrors or panes whose solution cast its emitters by
    shadow rays (``summary["emitters"]["method"]``), so that sensor points take the same image
    light; None where the form factors carried them."""
    from radiosity.scene.materials import has_specular

    if (summary or {}).get("emitters", {}).get("method") != "shadow_rays" or not has_specular(scene.materials):
        return None
    return emitter_set(scene, emitting_polygons(scene), depth, threshold, spec=True)
