"""Subdivide a scene's surfaces into patches, and each patch into elements.

Two levels, after Cohen et al. (1986): patches are the unknowns of the radiosity solve, elements
the receivers of light (form factors are element-to-patch). A parallelogram polygon is cut into a
grid of near-square cells; any other polygon is triangulated and each triangle cut into k^2 similar
triangles. Element vertices are shared within a polygon so per-vertex values interpolate smoothly.

All arrays are numpy struct-of-arrays; lengths in metres, areas in m2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from radiosity.scene import tolerances
from radiosity.mesh.imprints import all_along_edges, edge_cuts, grid_conforming, inplane_edges
from radiosity.mesh.lattices import grid_quad, grid_triangle, is_parallelogram, merge_parallelograms
from radiosity.mesh.triangulate import clip_segments
from radiosity.scene.geometry import plane_frame, to_plane, triangulate_polygon
from radiosity.scene.model import Scene


@dataclass(frozen=True)
class Mesh:
    """The patches and elements of a scene.

    vertices : (nv, 3) float64, metres
    elem_corners : (ne, 4) int64, vertex indices counter-clockwise about the normal; a triangle
        has -1 in its last column
    elem_area : (ne,) float64, m2
    elem_centroid : (ne, 3) float64, metres
    elem_normal : (ne, 3) float64, unit
    elem_patch : (ne,) int64, the patch an element belongs to
    patch_corners : (np, 4) int64, vertex indices of the patch outline (-1 for a triangle's 4th)
    patch_area, patch_centroid, patch_normal : (np,), (np, 3), (np, 3)
    patch_surface, patch_material, patch_polygon : (np,) int64, the [[surfaces]] entry, the
        material index and the source polygon of each patch
    items : the meshed polygons as the hemicube draws them (see `radiosity.mesh.items.ItemGeometry`): one record per
        gridded parallelogram ("quad", corners (4, 3), s breaks, t breaks, first patch) or
        subdivided triangle ("tri", corners (3, 3), k, first patch)
    """

    vertices: np.ndarray
    elem_corners: np.ndarray
    elem_area: np.ndarray
    elem_centroid: np.ndarray
    elem_normal: np.ndarray
    elem_patch: np.ndarray
    patch_corners: np.ndarray
    patch_area: np.ndarray
    patch_centroid: np.ndarray
    patch_normal: np.ndarray
    patch_surface: np.ndarray
    patch_material: np.ndarray
    patch_polygon: np.ndarray
    items: tuple = ()

    @property
    def n_elements(self) -> int:
        return len(self.elem_area)

    @property
    def n_patches(self) -> int:
        return len(self.patch_area)

    @property
    def elem_surface(self) -> np.ndarray:
        return self.patch_surface[self.elem_patch]

    @property
    def elem_material(self) -> np.ndarray:
        return self.patch_material[self.elem_patch]

    @property
    def diagonal(self) -> float:
        """Bounding-box diagonal of the scene, metres."""
        return float(np.linalg.norm(np.ptp(self.vertices, axis=0)))

    def patch_triangles(self) -> tuple[np.ndarray, np.ndarray]:
        """Patch outlines as triangles: ((nt, 3, 3) float64 metres, (nt,) int64 patch id)."""
        return _fan(self.vertices, self.patch_corners)

    def element_triangles(self) -> tuple[np.ndarray, np.ndarray]:
        """Elements as triangles: ((nt, 3, 3) float64 metres, (nt,) int64 element id)."""
        return _fan(self.vertices, self.elem_corners)



def _fan(vertices, corners):
    quad = corners[:, 3] >= 0
    tri_a = corners[:, [0, 1, 2]]
    tri_b = corners[quad][:, [0, 2, 3]]
    ids = np.concatenate([np.arange(len(corners)), np.nonzero(quad)[0]])
    tris = np.concatenate([tri_a, tri_b])
    order = np.argsort(ids, kind="stable")
    return vertices[tris[order]], ids[order]


def scene_polygons(scene: Scene) -> list:
    """The polygons the mesher meshes, in the order of the mesh's ``patch_polygon`` numbers:
    [(surface index, polygon (k, 3) m, material index)] (a mesh file's triangles merged into
    parallelograms where they pair up)."""
    return [(s.index, p, m) for s, polys in zip(scene.surfaces, _per_surface(scene)) for p, m in polys]


def _per_surface(scene: Scene) -> list:
    # mesh files and imported models (triangle soups) pair their triangles up
    return [merge_parallelograms(s.polygons, s.material_ids) if s.kind in ("mesh", "radiance", "ifc")
            else list(zip(s.polygons, s.material_ids.tolist())) for s in scene.surfaces]


def build_mesh(scene: Scene, max_patch_area: float, max_element_area: float, *,
               imprints: dict | None = None) -> Mesh:
    """Mesh every surface of ``scene``: patches <= max_patch_area, elements <= max_element_area
    (both m2; elements are never larger than their patch).

    imprints : {polygon number (see `scene_polygons`): (m, 2, 3) float64 segments in metres
        lying in that polygon's plane}, extra lines to become patch and element boundaries (the
        edges of the beam tracer's caustic polygons, `radiosity.mesh.caustic_imprints`)."""
    max_element_area = min(max_element_area, max_patch_area)
    imprints = imprints or {}
    out = MeshBuilder()
    polygon_index = 0
    per_surface = _per_surface(scene)
    edges = np.array([[p[k], p[(k + 1) % len(p)]] for polys in per_surface for p, _ in polys
                      for k in range(len(p))])
    edge_box = (edges.min(axis=1), edges.max(axis=1))
    min_imprint = 0.25 * math.sqrt(max_element_area)  # shorter edges (desk legs) are not cut in
    contact = tolerances.CONTACT_DISTANCE * float(np.linalg.norm(np.ptp(edges.reshape(-1, 3), axis=0)))
    for surface, polygons in zip(scene.surfaces, per_surface):
        for poly, mid in polygons:
            grid = len(poly) == 4 and is_parallelogram(poly)
            inplane, tol = inplane_edges(poly, edges, min_imprint, contact, edge_box)
            if polygon_index in imprints:
                extra = imprints[polygon_index]
                extra = extra[np.linalg.norm(extra[:, 1] - extra[:, 0], axis=1) >= min_imprint]
                inplane = np.concatenate([inplane.reshape(-1, 2, 3), extra])
            frame = plane_frame(poly)
            outline = to_plane(poly, frame)
            pieces = clip_segments(outline, to_plane(inplane, frame), tol) if len(inplane) else []
            if pieces and not (grid and all_along_edges(pieces, outline)):
                # a footprint askew to the polygon's edges (or on a polygon that is no grid)
                grid_conforming(out, poly, pieces, max_patch_area, max_element_area, surface.index,
                                mid, polygon_index, frame, outline)
            elif grid:
                cuts = edge_cuts(poly, inplane)
                grid_quad(out, poly, max_patch_area, max_element_area, surface.index, mid,
                          polygon_index, cuts)
            else:
                mark = out.mark()
                for tri in triangulate_polygon(poly):
                    grid_triangle(out, tri, max_patch_area, max_element_area, surface.index, mid, polygon_index)
                out.weld(mark)  # one vertex where the triangles' lattices meet: no shading seam
            polygon_index += 1
    return out.finish()


class MeshBuilder:
    """A mesh being built polygon by polygon: the meshers of `radiosity.mesh.lattices` and
    `radiosity.mesh.imprints` append vertices (k, 3) metres, element and patch corner rows
    (k, 4) int64, each element's patch, (surface, material, polygon) per patch and one
    hemicube item per polygon; `finish` makes the `Mesh`."""

    def __init__(self):
        self.vertices, self.elems, self.elem_patch, self.patches, self.patch_info = [], [], [], [], []
        self.items = []
        self.nv = 0
        self.n_patches = 0

    def add_patches(self, patches: np.ndarray) -> int:
        """Append patch corner rows; returns the index of the first."""
        first = self.n_patches
        self.patches.append(patches)
        self.n_patches += len(patches)
        return first

    def add_vertices(self, v: np.ndarray) -> int:
        base = self.nv
        self.vertices.append(v)
        self.nv += len(v)
        return base

    def mark(self):
        return (len(self.vertices), len(self.elems), len(self.patches), self.nv)

    def weld(self, mark):
        """Merge coincident vertices added since ``mark`` (one polygon's triangles)."""
        nv_lists, ne_lists, np_lists, first = mark
        if len(self.vertices) - nv_lists < 2:
            return
        verts = np.concatenate(self.vertices[nv_lists:])
        scale = max(float(np.ptp(verts, axis=0).max()), 1e-30)
        key = np.round((verts - verts.min(axis=0)) / scale * 1e9).astype(np.int64)
        _, keep, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
        order = np.argsort(keep)
        new_index = np.empty(len(keep), dtype=np.int64)
        new_index[order] = np.arange(len(keep))
        remap = first + new_index[inverse.ravel()]
        self.vertices[nv_lists:] = [verts[np.sort(keep)]]
        self.nv = first + len(keep)

        def fix(arr):
            arr = arr.copy()
            sel = arr >= first
            arr[sel] = remap[arr[sel] - first]
            return arr

        self.elems[ne_lists:] = [fix(a) for a in self.elems[ne_lists:]]
        self.patches[np_lists:] = [fix(a) for a in self.patches[np_lists:]]

    def finish(self) -> Mesh:
        vertices = np.concatenate(self.vertices)
        elem = np.concatenate(self.elems).astype(np.int64)
        patch = np.concatenate(self.patches).astype(np.int64)
        elem_patch = np.concatenate(self.elem_patch).astype(np.int64)
        info = np.concatenate(self.patch_info).astype(np.int64)
        e_c, e_n, e_a = corner_geometry(vertices, elem)
        p_c, p_n, p_a = corner_geometry(vertices, patch)
        return Mesh(vertices=vertices, elem_corners=elem, elem_area=e_a, elem_centroid=e_c,
                    elem_normal=e_n, elem_patch=elem_patch, patch_corners=patch, patch_area=p_a,
                    patch_centroid=p_c, patch_normal=p_n, patch_surface=info[:, 0],
                    patch_material=info[:, 1], patch_polygon=info[:, 2], items=tuple(self.items))


def corner_geometry(vertices, corners):
    """Centroid (area-weighted), unit normal and area of quads/triangles given by corner indices."""
    a, b, c = (vertices[corners[:, i]] for i in range(3))
    d = np.where((corners[:, 3] >= 0)[:, None], vertices[np.maximum(corners[:, 3], 0)], c)
    n1 = 0.5 * np.cross(b - a, c - a)
    n2 = 0.5 * np.cross(c - a, d - a)
    a1, a2 = np.linalg.norm(n1, axis=1), np.linalg.norm(n2, axis=1)
    area = a1 + a2
    normal = (n1 + n2) / area[:, None]
    centroid = ((a + b + c) / 3 * a1[:, None] + (a + c + d) / 3 * a2[:, None]) / area[:, None]
    return centroid, normal / np.linalg.norm(normal, axis=1)[:, None], area


def element_edges(corners: np.ndarray):
    """Every element edge as (lo (m,), hi (m,), owner (m,)) int64: its two vertex indices,
    lo < hi, and the element it belongs to; corners (ne, 4) with -1 for a triangle's 4th."""
    quad = corners[:, 3] >= 0
    last = np.where(quad, corners[:, 3], corners[:, 2])
    starts = [corners[:, 0], corners[:, 1], corners[:, 2], last]
    ends = [corners[:, 1], corners[:, 2], last, corners[:, 0]]
    keep = [np.ones(len(corners), bool)] * 2 + [quad, np.ones(len(corners), bool)]
    lo = np.concatenate([np.minimum(a, b)[k] for a, b, k in zip(starts, ends, keep)])
    hi = np.concatenate([np.maximum(a, b)[k] for a, b, k in zip(starts, ends, keep)])
    owner = np.concatenate([np.nonzero(k)[0] for k in keep])
    return lo, hi, owner


