"""Links by way of planar mirrors and panes: Wallace's mirror images as links.

A planar reflector (a mirror polygon, or a pane polygon, each side of it) shows the scene's image
in its plane. A link by way of reflector m joins a receiver r and a source s both in front of m:
r gathers from s's image, the factor is the straight kernel to the image
(`radiosity.transport.hierarchy.kernels` with the source's geometry reflected), and the
visibility of its rays (the receiver's sample points to the image's) counts only what passes the
reflector's aperture: a ray must meet m first (through clear panes, with their transmittance),
and from that point the real segment on to the source must be clear; it carries the reflector's
specular weight there (a mirror's specular reflectance; a pane's Fresnel reflectance of a slab at
the ray's angle, `raytrace.optics.fresnel.slab`). A link may be through panes on either leg.

Refinement starts, for each reflector, from the root linked to its own image, under the same
oracle as the straight links, and is kept in its own link stores (`Links.store(via, ...)`).

One bounce: paths by way of two or more reflectors are not links (the closures, cast as ray
trees to specular_depth, count them, and the balance of `radiosity.transport.hierarchy.solve`
spreads their light over the leaves' other links). Reflectors beyond MAX_REFLECTORS, or beyond
what REFLECTOR_BYTES_BUDGET holds of mirror images of the tree, are left to the closures too
(``record()`` names them).

The luminaires' and emitters' light by way of reflectors is in the first shot (beams, image
emitters): these links carry the interreflected light.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from radiosity.transport.hierarchy import kernels as K
from radiosity.transport.hierarchy.tree import CLUSTER, SAMPLES, channel_centroids, orientation_weights
from radiosity.transport.hierarchy.solve import pull_sum

#: reflectors (polygon sides) linked at most: mirrors first, then panes by area
MAX_REFLECTORS = 16
#: bytes of mirror images of the tree's geometry the reflectors may hold in all
REFLECTOR_BYTES_BUDGET = 1.5e9
#: panes followed along a leg of a reflected ray
MAX_PANES = 4


@dataclass
class Reflector:
    """One side of a planar mirror or pane polygon: its plane (point (3,), unit normal (3,) of the
    side it reflects on), aperture (centre (3,), radius), patches (bool mask (np,)), kind
    (MIRROR | PANE) and the mirror's specular reflectance (Y)."""

    polygon: int
    point: np.ndarray
    normal: np.ndarray
    centre: np.ndarray
    radius: float
    patches: np.ndarray
    kind: int
    specular: float
    area: float

    @property
    def plane(self) -> np.ndarray:
        """(10,) what `kernels.classify` takes: point, normal, aperture centre, radius."""
        return np.concatenate([self.point, self.normal, self.centre, [self.radius]])

    def reflect_points(self, x: np.ndarray) -> np.ndarray:
        return x - 2.0 * ((x - self.point) @ self.normal)[..., None] * self.normal

    def reflect_dirs(self, d: np.ndarray) -> np.ndarray:
        return d - 2.0 * (d @ self.normal)[..., None] * self.normal


def reflectors(mesh, spec) -> list:
    """Every mirror polygon (its front) and pane polygon (both sides) of ``mesh``."""
    from radiosity.scene.materials import MIRROR, PANE

    out = []
    poly = mesh.patch_polygon
    for kind in (MIRROR, PANE):
        sel = np.flatnonzero(spec.kind == kind)
        for pid in np.unique(poly[sel]):
            patches = np.zeros(mesh.n_patches, bool)
            members = sel[poly[sel] == pid]
            patches[members] = True
            a = mesh.patch_area[members]
            centre = (mesh.patch_centroid[members] * a[:, None]).sum(axis=0) / a.sum()
            corners = mesh.vertices[mesh.patch_corners[members][mesh.patch_corners[members] >= 0]]
            radius = float(np.linalg.norm(corners - centre, axis=1).max())
            n = mesh.patch_normal[members[0]]
            spec_y = float(spec.specular[members[0]])
            for side in ((1.0,) if kind == MIRROR else (1.0, -1.0)):
                out.append(Reflector(int(pid), centre.copy(), side * n, centre, radius, patches, kind,
                                     spec_y, float(a.sum())))
    # mirrors first, then the larger panes
    out.sort(key=lambda m: (m.kind != MIRROR, -m.area))
    return out


def image_geometry(tree, m: Reflector):
    """The tree's geometry tuple (`kernels.geometry`) mirrored in m's plane: points and normals
    reflected, element and block outlines reflected with their order reversed (a mirror image is
    counter-clockwise the other way), boxes of the reflected corners, clusters' half-axis areas
    and channel centroids from their members' reflected normals."""
    normal = m.reflect_dirs(tree.normal)
    points = m.reflect_points(tree.points)
    point_normal = m.reflect_dirs(tree.point_normal)
    tri = tree.n_corners == 3
    corners = m.reflect_points(tree.corners)
    corners = np.where(tri[:, None, None], corners[:, [0, 2, 1, 1]], corners[:, [0, 3, 2, 1]])
    outline = m.reflect_points(tree.outline)[:, [0, 3, 2, 1]]
    centroid = m.reflect_points(tree.centroid)
    centre = m.reflect_points(tree.centre)
    box = np.stack([np.where(np.array([(c >> k) & 1 for k in range(3)], bool)[None, :], tree.upper, tree.lower)
                    for c in range(8)], axis=1)  # (n, 8, 3)
    rbox = m.reflect_points(box)
    lower, upper = rbox.min(axis=1), rbox.max(axis=1)
    leaf = tree.elem >= 0
    axes = np.zeros_like(tree.axes)
    axes[leaf] = orientation_weights(normal[leaf]) * tree.area[leaf, None]
    pull_sum(tree.parent, axes)
    row, channel = channel_centroids(tree.kind, tree.parent, axes, centroid)
    return (np.ascontiguousarray(normal), axes, np.ascontiguousarray(points), np.ascontiguousarray(corners),
            np.ascontiguousarray(outline), centroid, lower, upper, centre, np.ascontiguousarray(point_normal),
            row, channel)


class SpecularLinks:
    """The reflectors a hierarchy links through, their mirror images of the tree, the factor
    (classification) and visibility of their links."""

    def __init__(self, mesh, spec, engine, tri_patch, offset: float, chosen: list, left: list):
        self.mesh, self.spec, self.engine, self.tri_patch, self.offset = mesh, spec, engine, tri_patch, offset
        self.chosen, self.left = chosen, left
        self.tree = self.refiner = None
        self.images = {}
        self.rays = 0

    @classmethod
    def plan(cls, mesh, spec, engine, tri_patch, offset: float, *, max_reflectors: int | None = None,
             nodes_estimate: int | None = None) -> "SpecularLinks | None":
        """The reflectors to link (see MAX_REFLECTORS, REFLECTOR_BYTES_BUDGET), or None."""
        found = reflectors(mesh, spec)
        if not found:
            return None
        nodes = nodes_estimate or 2 * mesh.n_elements
        per = nodes * 480 + mesh.n_elements * 100  # bytes of one mirror image of the tree
        cap = min(MAX_REFLECTORS if max_reflectors is None else max_reflectors,
                  max(int(REFLECTOR_BYTES_BUDGET // max(per, 1)), 0))
        return cls(mesh, spec, engine, tri_patch, offset, found[:cap], found[cap:])

    def bind(self, tree, refiner) -> None:
        self.tree, self.refiner = tree, refiner
        refiner.specular = self
        self.geometry = K.geometry(tree)
        self.images = {v: image_geometry(tree, m) for v, m in enumerate(self.chosen)}

    def refine(self, b_oracle, eps: float) -> None:
        """Refine every reflector's links from the root linked to its image."""
        for via in range(len(self.chosen)):
            self.refiner.refine(np.zeros(1, np.int64), np.zeros(1, np.int64), b_oracle, eps, via=via,
                                factor=self.factor(via))

    def factor(self, via: int):
        t, m, image = self.tree, self.chosen[via], self.images[via]
        plane = m.plane

        def classify(r, s, b_oracle, eps, f, err, status):
            K.classify(r, s, t.kind, t.lo, t.hi, t.polygon, t.elem, t.area, t.n_corners, t.has_outline,
                       t.first_child, t.n_child, t.radius, self.geometry, image, plane, b_oracle, eps,
                       f, err, status)
        return classify

    def factors(self) -> dict:
        return {via: self.factor(via) for via in range(len(self.chosen))}

    def weights(self) -> dict:
        return {}  # the specular weights are in the links' visibility

    def visibility(self, rs, ss, via: int, *, dense: bool = False) -> np.ndarray:
        """(m,) what passes from each link's source, by way of reflector ``via``, to its receiver:
        the kernel-weighted mean over its rays of (transmittance to the reflector) x (the
        reflector's specular weight) x (transmittance on to the source)."""
        from radiosity.transport.hierarchy.visibility import link_rays, weighted_fraction

        t, m, image = self.tree, self.chosen[via], self.images[via]
        n_rays = SAMPLES * SAMPLES if dense else SAMPLES
        k = len(rs)
        o = np.empty((k * n_rays, 3))
        d = np.empty((k * n_rays, 3))
        tmax = np.empty(k * n_rays)
        w = np.empty(k * n_rays)
        link_rays(rs, ss, t.kind, t.normal, t.points, t.point_normal, image[0], image[2], image[9], self.offset,
                  n_rays, o, d, tmax, w)
        passed = self._passed(m, o, d, tmax)
        self.rays += k * n_rays
        return weighted_fraction(passed, w, k, n_rays)

    def _passed(self, m: Reflector, origins, dirs, tmax) -> np.ndarray:
        from radiosity.scene.materials import MIRROR, PANE
        from radiosity.transport.specular import transmission
        from raytrace.optics import fresnel

        spec = self.spec
        out = np.zeros(len(origins))
        gain = np.ones(len(origins))
        idx = np.arange(len(origins))
        o, left = origins.copy(), tmax.copy()
        hit_t = np.full(len(origins), np.nan)
        for _ in range(MAX_PANES + 1):  # to the reflector, through other panes
            if len(idx) == 0:
                break
            hits = self.engine.intersect(o, dirs[idx], tmax=np.maximum(left, 0.0))
            hit = (hits.triangle >= 0) & (hits.t < left)
            patch = np.where(hit, self.tri_patch[np.maximum(hits.triangle, 0)], -1)
            on_m = hit & m.patches[np.maximum(patch, 0)]
            facing = np.einsum("ij,j->i", dirs[idx], m.normal) < 0  # it arrives on m's side
            arrive = on_m & facing
            hit_t[idx[arrive]] = (tmax[idx[arrive]] - left[arrive]) + hits.t[arrive]
            pane = hit & ~on_m & (spec.kind[np.maximum(patch, 0)] == PANE)
            if pane.any():
                cos = np.abs(np.einsum("ij,ij->i", dirs[idx[pane]], self.mesh.patch_normal[patch[pane]]))
                _, T = fresnel.slab(cos, spec.ior[patch[pane]], spec.transmittance[patch[pane]])
                gain[idx[pane]] *= T
            step = hits.t[pane] + self.offset
            o = o[pane] + step[:, None] * dirs[idx[pane]]
            left = left[pane] - step
            idx = idx[pane]
        ok = np.flatnonzero(np.isfinite(hit_t))
        if len(ok) == 0:
            return out
        x = origins[ok] + hit_t[ok, None] * dirs[ok]  # on the reflector
        cos = np.abs(dirs[ok] @ m.normal)
        if m.kind == MIRROR:
            weight = np.full(len(ok), m.specular)
        else:
            patch = np.flatnonzero(m.patches)[0]
            R, _ = fresnel.slab(cos, np.full(len(ok), spec.ior[patch]), np.full(len(ok), spec.transmittance[patch]))
            weight = R
        # on to the real source: the image's end reflected back, along the reflected direction
        end = m.reflect_points(origins[ok] + tmax[ok, None] * dirs[ok])
        rd = m.reflect_dirs(dirs[ok])
        start = x + self.offset * m.normal
        length = np.maximum(np.einsum("ij,ij->i", end - start, rd), 0.0)
        on = transmission(self.engine, self.tri_patch, self.mesh.patch_normal, spec, start, rd, length,
                          self.offset, max_panes=MAX_PANES)
        out[ok] = gain[ok] * weight * on
        return out

    def record(self) -> dict:
        from radiosity.scene.materials import MIRROR

        def name(m):
            return {"polygon": m.polygon, "kind": "mirror" if m.kind == MIRROR else "pane",
                    "side": "front" if m.kind == MIRROR or m.normal @ self.mesh.patch_normal[np.flatnonzero(m.patches)[0]] > 0 else "back"}

        links = {v: sum(len(s) for (via, _), s in self.refiner.links.stores.items() if via == v)
                 for v in range(len(self.chosen))} if self.refiner is not None else {}
        return {"reflectors": [dict(name(m), links=int(links.get(v, 0))) for v, m in enumerate(self.chosen)],
                "left_to_closures": [name(m) for m in self.left], "rays": int(self.rays),
                "bounces": 1}
