"""Imprints: where another surface stands on a polygon (a cabinet on the floor, a panel on a
wall), its footprint's edges become patch boundaries, so that no patch lies half under it.

`inplane_edges` finds the scene's edges lying in a polygon's plane; along a parallelogram's own
edge directions they become grid cuts (`edge_cuts`), askew ones a conforming Delaunay
triangulation (`grid_conforming`, by `radiosity.mesh.triangulate`). Lengths in metres.
"""

from __future__ import annotations

import math

import numpy as np

from radiosity.scene import tolerances
from radiosity.mesh.lattices import grid_triangle
from radiosity.mesh.triangulate import conforming_triangles
from radiosity.scene.geometry import polygon_normal_area


def inplane_edges(poly: np.ndarray, edges: np.ndarray, min_length: float, contact: float = 0.0,
                   edge_box=None):
    """The edges of other polygons that lie in the plane of ``poly`` (k, 3) and are at least
    ``min_length`` long (m, 2, 3), and the distance (m) within which they count as in it.

    edges : (m, 2, 3) float64, every polygon edge of the scene, metres
    contact : metres; edges this close to the plane count as lying in it (a mounted panel).
    edge_box : the edges' bounding boxes ((m, 3) min, (m, 3) max), if already computed.
    Edges shorter than ``min_length`` (a desk leg) are left to the hidden-element detection of
    the form factors.
    """
    n, _ = polygon_normal_area(poly)
    size = float(np.ptp(poly, axis=0).max())
    tol = max(tolerances.PLANARITY * size, contact)
    lo, hi = poly.min(axis=0) - tol, poly.max(axis=0) + tol
    e_lo, e_hi = edge_box if edge_box is not None else (edges.min(axis=1), edges.max(axis=1))
    near = np.all((e_hi >= lo) & (e_lo <= hi), axis=1)
    edges = edges[near]  # (a CAD mesh's thousands of triangles each look at their neighbours only)
    d = (edges - poly[0]) @ n
    inplane = edges[np.all(np.abs(d) < tol, axis=1)]
    return inplane[np.linalg.norm(inplane[:, 1] - inplane[:, 0], axis=1) >= min_length], tol


def all_along_edges(pieces: list, outline: np.ndarray) -> bool:
    """Whether every imprint piece runs parallel to one of a parallelogram's two edge directions
    (a tensor grid can cut along it)."""
    dirs = [outline[1] - outline[0], outline[3] - outline[0]]
    for a, b in pieces:
        d = b - a
        if not any(abs(d[0] * e[1] - d[1] * e[0]) <= 1e-6 * np.linalg.norm(d) * np.linalg.norm(e) for e in dirs):
            return False
    return True


def edge_cuts(poly: np.ndarray, inplane: np.ndarray):
    """Where other surfaces touch a parallelogram along lines parallel to its edges: parameters
    (s cuts, t cuts) of those lines, from the in-plane edges (m, 2, 3) of `inplane_edges` (the
    footprint of a cabinet on the floor). Such lines become patch boundaries, so no patch lies
    half under the cabinet."""
    o, a, b = poly[0], poly[1] - poly[0], poly[3] - poly[0]
    e = inplane - o
    if len(e) == 0:
        return (), ()
    # parameters in the (a, b) basis
    G = np.array([[a @ a, a @ b], [a @ b, b @ b]])
    st = np.linalg.solve(G, np.stack([e @ a, e @ b], axis=-1).reshape(-1, 2).T).T.reshape(-1, 2, 2)
    eps = 1e-6
    cuts_s, cuts_t = [], []
    for (s0, t0), (s1, t1) in st:
        overlap = lambda lo, hi: min(hi, 1.0) - max(lo, 0.0) > eps  # noqa: E731
        if abs(t1 - t0) < eps and eps < t0 < 1 - eps and overlap(min(s0, s1), max(s0, s1)):
            cuts_t.append(float(t0))
        elif abs(s1 - s0) < eps and eps < s0 < 1 - eps and overlap(min(t0, t1), max(t0, t1)):
            cuts_s.append(float(s0))
    return cuts_s, cuts_t


def grid_conforming(out, poly, pieces, max_patch, max_elem, surface, material, polygon,
                     frame, outline):
    """Mesh a polygon whose imprints a grid cannot follow: patches are the triangles of a
    conforming Delaunay triangulation (`radiosity.mesh.triangulate`) that has every imprint piece
    (2-D, in ``frame``) among its edges; each is cut into m^2 similar elements, with one m for
    the whole polygon so that neighbouring patches share their edge vertices."""
    size = float(np.ptp(outline, axis=0).max())
    tris = conforming_triangles(outline, pieces, max_patch, 1e-7 * size)
    o, u, v = frame
    tris3 = o + tris[..., :1] * u + tris[..., 1:] * v
    e1, e2 = tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    largest = float(np.max(0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])))
    m = max(1, math.ceil(math.sqrt(largest / max_elem) - 1e-9))
    mark = out.mark()
    for tri in tris3:
        grid_triangle(out, tri, max_patch, max_elem, surface, material, polygon, km=(1, m))
    out.weld(mark)
