"""The scene's envelope: how its polygons join along their edges, where it has gaps, and which
of its pieces close up into solids.

Polygons (metres, `radiosity.mesh.build.scene_polygons`) join where their edges overlap along
a common segment. Vertices closer than `radiosity.scene.tolerances.EDGE_WELD` x the scene diagonal
are one vertex, and every edge is cut at the vertices lying on it (T-junctions: a wall's edge
along the pieces of a ceiling cut round an opening), so that two polygons sharing part of an
edge share a *sub-edge*. Then:

* a sub-edge of one polygon only is *free*; free sub-edges chain into closed *loops*: the rims
  of the gaps in the envelope (a roof opening, a window hole without a pane, a missing wall),
  and the outlines of loose polygons and of boxes standing open side down (which
  `radiosity.transport.portals` tells apart from gaps);
* polygons sharing sub-edges form *components* (a room's shell, a box, one piece of furniture);
* the generalized winding number of a component at a point x (Jacobson, Kavan and
  Sorkine-Hornung 2013, "Robust inside-outside segmentation using generalized winding numbers")
  is W(x) = 1 / (4 pi) x the sum over its polygons of the signed solid angle each subtends at x,
  positive where x sees a polygon's back (Van Oosterom and Strackee 1983, per fan triangle).
  W = 1 inside a closed solid whose normals face out, 1/2 on a face, 1/4 on a right-angled edge,
  1/8 at a box's corner, 0 outside; W = -1 inside a closed room whose normals face in. Near an
  open surface W is fractional, |W| < 1/2 for a single polygon, so ``W > 1/2`` marks the inside
  of a solid whatever its tessellation, T-junctions or coincident faces (a column's top flush
  with the ceiling), and W of a box left open at the bottom (standing on the floor) is still
  above 1/2 inside it.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numba
import numpy as np

from raytrace.spherical import solid_angle_of


@dataclass(frozen=True)
class Envelope:
    """The joins of a scene's polygons.

    polygons : list of n (k, 3) float64 arrays, metres; material : (n,) int64 material index
    component : (n,) int64, the component of each polygon (0 .. n_components - 1)
    closed : (n_components,) bool, no free sub-edge (every sub-edge shared by two polygons)
    manifold : (n_components,) bool, every sub-edge of the component that is not free is shared
        by exactly two of its polygons, which run along it in opposite directions (a closed
        part of it is a consistently oriented surface)
    loops : list of (k, 3) float64 arrays, metres: the closed chains of free sub-edges, collinear
        corners dropped, each running against its polygons' own order along it (where
        ``loop_oriented``): a polygon with this outline closes the component's surface with the
        same orientation
    loop_component : (n_loops,) int64, the component whose free edges make each loop (-1 where
        a loop runs along the edges of more than one)
    loop_oriented : (n_loops,) bool, the polygons run along the loop all in one direction
    rims_closed : (n_components,) bool, every free sub-edge of the component lies on a loop of
        its own (a room whose only gaps are openings with a rim all round)
    fans : (T, 3, 3) float64, metres: each polygon as fan triangles from its first corner (signed,
        so a concave polygon's fan sums to it); fan_polygon : (T,) int64
    diagonal : metres, of the polygons' bounding box
    """

    polygons: list
    material: np.ndarray
    component: np.ndarray
    closed: np.ndarray
    manifold: np.ndarray
    loops: list
    loop_component: np.ndarray
    loop_oriented: np.ndarray
    rims_closed: np.ndarray
    fans: np.ndarray
    fan_polygon: np.ndarray
    diagonal: float

    @property
    def n_components(self) -> int:
        return len(self.closed)

    def winding(self, points, component: int) -> np.ndarray:
        """(m,) generalized winding number of one component at points (m, 3) m (module doc)."""
        points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        tris = np.ascontiguousarray(self.fans[self.component[self.fan_polygon] == component])
        out = np.zeros(len(points))
        if len(points) and len(tris):
            _winding_numbers(points, tris, out)
        return out

    def solid_winding(self, points, margin: float = 0.0) -> np.ndarray:
        """(m,) the largest winding number any component has at each point (m, 3) m, and 0 where
        none is positive. A component is evaluated only at the points inside its bounding box
        grown by ``margin`` (m): outside the convex hull of a surface |W| < 1/2, so the test
        W > 1/2 loses nothing."""
        points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        best = np.zeros(len(points))
        if not len(points) or not len(self.fans):
            return best
        comp_of_fan = self.component[self.fan_polygon]
        order = np.argsort(comp_of_fan, kind="stable")
        fans, comp_sorted = self.fans[order], comp_of_fan[order]
        bounds = np.searchsorted(comp_sorted, np.arange(self.n_components + 1))
        corners = fans.reshape(len(fans), -1, 3)
        lo_t, hi_t = corners.min(axis=1), corners.max(axis=1)
        by_x = np.argsort(points[:, 0], kind="stable")
        xs = points[by_x, 0]
        for c in range(self.n_components):
            if bounds[c] == bounds[c + 1]:
                continue
            lo = lo_t[bounds[c]:bounds[c + 1]].min(axis=0) - margin
            hi = hi_t[bounds[c]:bounds[c + 1]].max(axis=0) + margin
            cand = by_x[np.searchsorted(xs, lo[0], "left"):np.searchsorted(xs, hi[0], "right")]
            near = cand[np.all((points[cand] >= lo) & (points[cand] <= hi), axis=1)]
            if not len(near):
                continue
            w = np.zeros(len(near))
            _winding_numbers(np.ascontiguousarray(points[near]), np.ascontiguousarray(fans[bounds[c]:bounds[c + 1]]), w)
            best[near] = np.maximum(best[near], w)
        return best


def scene_envelope(scene) -> Envelope:
    """The `Envelope` of a scene's polygons (those the mesher meshes)."""
    from radiosity.mesh.build import scene_polygons

    polys = scene_polygons(scene)
    return polygon_envelope([np.asarray(p, dtype=np.float64) for _, p, _ in polys],
                            np.array([m for _, _, m in polys], dtype=np.int64))


def polygon_envelope(polygons: list, material: np.ndarray) -> Envelope:
    """The `Envelope` of planar polygons (list of (k, 3) float64 arrays, metres) with their
    material indices (n,)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from radiosity.scene import tolerances

    n = len(polygons)
    material = np.asarray(material, dtype=np.int64)
    if n == 0:
        none = np.zeros(0, dtype=bool)
        return Envelope([], material, np.zeros(0, dtype=np.int64), none, none, [],
                        np.zeros(0, dtype=np.int64), none, none, np.zeros((0, 3, 3)),
                        np.zeros(0, dtype=np.int64), 0.0)
    counts = np.array([len(p) for p in polygons])
    corners = np.concatenate(polygons)
    diagonal = float(np.linalg.norm(np.ptp(corners, axis=0)))
    tol = tolerances.EDGE_WELD * max(diagonal, 1e-300)
    vid, where = _weld(corners, tol)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    owner = np.repeat(np.arange(n), counts)
    nxt = np.arange(len(corners)) + 1
    nxt[first + counts - 1] = first  # each polygon's last corner joins its first
    a, b = vid, vid[nxt]
    keep = a != b
    a, b, owner = a[keep], b[keep], owner[keep]
    sa, sb, sowner = _split_at_vertices(where, a, b, owner, tol)
    lo, hi = np.minimum(sa, sb), np.maximum(sa, sb)
    keys, inverse, uses = np.unique(np.stack([lo, hi], axis=1), axis=0, return_inverse=True,
                                    return_counts=True)
    inverse = inverse.ravel()
    # components: polygons joined through the sub-edges they share
    graph = coo_matrix((np.ones(len(inverse)), (sowner, n + inverse)), shape=(n + len(keys),) * 2)
    _, label = connected_components(graph, directed=False)
    _, component = np.unique(label[:n], return_inverse=True)
    component = component.astype(np.int64)
    free = uses[inverse] == 1
    n_comp = int(component.max()) + 1
    closed = np.ones(n_comp, dtype=bool)
    closed[component[sowner[free]]] = False
    # orientation: a sub-edge runs lo -> hi (+1) or hi -> lo (-1) in its polygon's order; a
    # closed, consistently oriented surface crosses every shared sub-edge once each way
    sign = np.where(sa == lo, 1, -1)
    turn = np.bincount(inverse, sign, minlength=len(keys))
    manifold = np.ones(n_comp, dtype=bool)
    bad = (uses[inverse] != 1) & ((uses[inverse] != 2) | (turn[inverse] != 0))
    manifold[component[sowner[bad]]] = False
    free_key = np.nonzero(uses == 1)[0]
    owner_of_key = np.zeros(len(keys), dtype=np.int64)
    owner_of_key[inverse[free]] = sowner[free]
    # a free sub-edge in its polygon's direction
    directed = np.where(turn[free_key][:, None] > 0, keys[free_key], keys[free_key][:, ::-1])
    loops, loop_component, loop_oriented, in_loop = _loops(where, directed, component[owner_of_key[free_key]], tol)
    rims_closed = np.ones(n_comp, dtype=bool)
    rims_closed[component[owner_of_key[free_key[~in_loop]]]] = False
    fans, fan_polygon = _fan_triangles(polygons)
    return Envelope(polygons=list(polygons), material=material, component=component,
                    closed=closed, manifold=manifold, loops=loops, loop_component=loop_component,
                    loop_oriented=loop_oriented, rims_closed=rims_closed, fans=fans,
                    fan_polygon=fan_polygon, diagonal=diagonal)


def _weld(points, tol):
    """(vertex id (p,) int64 per point, positions (nv, 3) of the welded vertices): points within
    tol of one another (transitively) are one vertex."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    pairs = cKDTree(points).query_pairs(tol, output_type="ndarray")
    p = len(points)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(p, p))
    _, label = connected_components(graph, directed=False)
    _, first = np.unique(label, return_index=True)
    return label.astype(np.int64), points[first]


def _split_at_vertices(where, a, b, owner, tol):
    """Edges (a, b) (vertex ids) cut at every other vertex lying on them (within tol of the
    segment, strictly between its ends): the sub-edges (a', b', owner)."""
    from scipy.spatial import cKDTree

    pa, pb = where[a], where[b]
    length = np.linalg.norm(pb - pa, axis=1)
    d = (pb - pa) / length[:, None]
    tree = cKDTree(where)
    near = tree.query_ball_point(0.5 * (pa + pb), 0.5 * length + tol)
    sizes = np.fromiter(map(len, near), dtype=np.int64, count=len(near))
    edge = np.repeat(np.arange(len(a)), sizes)
    cand = np.fromiter(itertools.chain.from_iterable(near), dtype=np.int64, count=int(sizes.sum()))
    rel = where[cand] - pa[edge]
    s = np.einsum("ij,ij->i", rel, d[edge])
    off = np.linalg.norm(rel - s[:, None] * d[edge], axis=1)
    on = (cand != a[edge]) & (cand != b[edge]) & (off <= tol) & (s > tol) & (s < length[edge] - tol)
    edge, cand, s = edge[on], cand[on], s[on]
    # each edge's chain: a, the vertices on it by distance from a, b
    e_all = np.concatenate([np.arange(len(a)), edge, np.arange(len(a))])
    s_all = np.concatenate([np.full(len(a), -np.inf), s, np.full(len(a), np.inf)])
    v_all = np.concatenate([a, cand, b])
    order = np.lexsort((s_all, e_all))
    e_all, v_all = e_all[order], v_all[order]
    same = e_all[1:] == e_all[:-1]
    sa, sb = v_all[:-1][same], v_all[1:][same]
    sowner = owner[e_all[:-1][same]]
    keep = sa != sb
    return sa[keep], sb[keep], sowner[keep]


def _loops(where, free, free_component, tol):
    """Closed chains of the free sub-edges (f, 2) vertex ids, each in its polygon's direction,
    with their components (f,): (loops, a list of (k, 3) outlines without their collinear
    corners, each run against its polygons' direction; the component of each loop, -1 where its
    edges belong to several; oriented (n_loops,) bool, its polygons run along it in one
    direction; in_loop (f,) bool, the sub-edges on a loop of a single component). Chains that
    do not close are left out."""
    adjacent: dict[int, list] = {}
    for i, (u, v) in enumerate(free.tolist()):
        adjacent.setdefault(u, []).append((v, i, 1))
        adjacent.setdefault(v, []).append((u, i, -1))
    used = np.zeros(len(free), dtype=bool)
    in_loop = np.zeros(len(free), dtype=bool)
    loops, comps, oriented = [], [], []
    for start_edge in range(len(free)):
        if used[start_edge]:
            continue
        used[start_edge] = True
        start, cur = (int(x) for x in free[start_edge])
        chain, edges, ways = [start, cur], [start_edge], [1]
        while cur != start:
            # prefer the sub-edge that goes on in the polygons' direction
            steps = [st for st in adjacent[cur] if not used[st[1]]]
            step = next((st for st in steps if st[2] == 1), steps[0] if steps else None)
            if step is None:
                break
            used[step[1]] = True
            edges.append(step[1])
            ways.append(step[2])
            cur = step[0]
            chain.append(cur)
        if cur != start or len(chain) < 4:
            continue
        pts = _drop_collinear(where[np.array(chain[:-1])], tol)
        if len(pts) < 3:
            continue
        c = np.unique(free_component[edges])
        loops.append(pts[::-1].copy())  # against the polygons' direction: the cap's orientation
        comps.append(int(c[0]) if len(c) == 1 else -1)
        oriented.append(bool(np.all(np.array(ways) == 1)))
        if len(c) == 1:
            in_loop[edges] = True
    return loops, np.array(comps, dtype=np.int64), np.array(oriented, dtype=bool), in_loop


def _drop_collinear(pts, tol):
    while len(pts) > 3:
        prev, nxt = np.roll(pts, 1, axis=0), np.roll(pts, -1, axis=0)
        e = nxt - prev
        le = np.linalg.norm(e, axis=1)
        off = np.linalg.norm(np.cross(pts - prev, e), axis=1) / np.maximum(le, 1e-300)
        straight = np.nonzero(off <= tol)[0]
        if not len(straight):
            break
        pts = np.delete(pts, straight[0], axis=0)
    return pts


def _fan_triangles(polygons):
    counts = np.array([len(p) for p in polygons])
    corners = np.concatenate(polygons)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    per = counts - 2
    owner = np.repeat(np.arange(len(polygons)), per)
    j = np.arange(per.sum()) - np.repeat(np.cumsum(per) - per, per) + 1  # 1 .. k - 2 per polygon
    base = np.repeat(first, per)
    tris = np.stack([corners[base], corners[base + j], corners[base + j + 1]], axis=1)
    return np.ascontiguousarray(tris), owner.astype(np.int64)


@numba.njit(cache=True)
def _winding_numbers(points, tris, out):  # pragma: no cover - compiled
    """out[i] = 1 / (4 pi) sum over triangles (T, 3, 3) of the signed solid angle at points[i]
    (`raytrace.spherical.solid_angle_of`), positive where a triangle is seen from behind."""
    for i in range(points.shape[0]):
        x0, x1, x2 = points[i, 0], points[i, 1], points[i, 2]
        total = 0.0
        for t in range(tris.shape[0]):
            total += solid_angle_of((tris[t, 0, 0] - x0, tris[t, 0, 1] - x1, tris[t, 0, 2] - x2),
                                    (tris[t, 1, 0] - x0, tris[t, 1, 1] - x1, tris[t, 1, 2] - x2),
                                    (tris[t, 2, 0] - x0, tris[t, 2, 1] - x1, tris[t, 2, 2] - x2))
        out[i] = total / (4.0 * math.pi)
