"""The hierarchy of nodes the links join: element quadtrees under a cluster BVH, flat arrays.

Leaves are the mesh's visible elements (what solution.vtp holds). Each polygon's elements are
grouped by a 4-way k-d split (halve along the longer extent of their centroids, then halve each
half the same way: a quadtree on a gridded polygon); the polygons' roots are grouped the same way
by their centroids into a cluster hierarchy (a bounding-volume hierarchy; Smits, Arvo and
Greenberg 1994, Sillion 1995) whose root, node 0, holds the whole scene; the polygons are split
where the surface-area heuristic of their bounding boxes is lowest (a distant group of surfaces
stays in one cluster), the elements of a polygon at the middle (rows and columns of a grid whole,
so its blocks are parallelograms).

Kinds: LEAF (one element), PLANAR (several elements of one polygon: one plane, one normal, one
material) and CLUSTER (several polygons). Nodes are numbered breadth-first, so a parent's
number is below its children's (push goes up the numbers, pull down) and a node's children are
contiguous. A node's leaves are contiguous in `Tree.leaf_elem`: ``leaf_elem[lo:hi]``.

Orientation of clusters: a surface of normal n is given weights over the six half-axes
(+x, -x, +y, -y, +z, -z), ``c_k = max(+-n_k, 0) / |n|_1`` (they sum to 1; an axis-aligned surface
has one weight of 1). A cluster stores ``axes[k] = sum over its elements of A c_k`` (m2): its
projected area toward a direction w is ``sum_k axes_k max(0, e_k . w)`` (exact for axis-aligned
members, as most of a building is), and as a receiver it gathers irradiance on six channels, one
per half-axis, that its members take back by their own weights (`radiosity.transport.hierarchy.
solve`). Power is conserved through both: sum_k axes_k H_k = sum over members A c . H.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

LEAF, PLANAR, CLUSTER = 0, 1, 2
#: sample points per node: the kernel's quadrature points and the ends of visibility rays
SAMPLES = 4
#: the six half-axes of the cluster orientation basis
AXES = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0], [0, 0, 1.0], [0, 0, -1.0]])


@dataclass(frozen=True)
class Tree:
    """The nodes (n,) and leaves (nl,) of the hierarchy over a mesh of ne elements.

    kind : (n,) int8, LEAF | PLANAR | CLUSTER
    lo, hi : (n,) int64, the node's leaves are ``leaf_elem[lo:hi]``
    first_child, n_child : (n,) int64, children ``first_child .. first_child + n_child - 1``
        (first_child -1 for a leaf)
    parent : (n,) int64, -1 for the root (node 0)
    polygon : (n,) int64, the mesh polygon (``patch_polygon``) of a leaf or planar node, -1 for
        a cluster; elem : (n,) int64, a leaf's element, -1 otherwise
    area : (n,) float64 m2; normal : (n, 3) unit (clusters: the area-weighted mean, unused)
    axes : (n, 6) float64 m2, area per half-axis (see the module docstring); coef : (n, 6) the
        half-axis weights of a leaf's or planar node's normal (0 for clusters)
    lower, upper : (n, 3) float64 m, bounding box of the node's element vertices;
        centre (n, 3), radius (n,) its bounding sphere; centroid (n, 3) m, area-weighted
    cluster_row : (n,) int64, a cluster's row of ``channel_centroid``, -1 for other nodes;
        channel_centroid : (nc, 6, 3) m, per cluster and half-axis k the centroid of its members
        weighted by A c_k (where the channel's receivers are: a receiving cluster's channel k is
        evaluated there, `kernels.link_factor`; the cluster's centroid where axes_k = 0)
    points, point_normal : (n, SAMPLES, 3) sample points on the node's elements (m) and their
        unit normals: a leaf's quadrature points (`leaf_points`), a larger node's the 2 x 2
        Gauss points of its outline where it has one, else its leaves' centroids at the area
        quantiles (k + 1/2) / SAMPLES of its leaf order (stratified over its children)
    leaf_elem : (nl,) int64 elements in tree order; elem_node : (ne,) int64 each element's leaf
        node, -1 for the hidden elements the tree leaves out
    slot : (n,) int64, the node's first receiver slot (one for a leaf or planar node, six for a
        cluster: its half-axis channels); n_slots : int
    corners : (ne, 4, 3) float64 m, element outlines; n_corners : (ne,) int64, 3 or 4
    outline : (n, 4, 3) float64 m, counter-clockwise, the parallelogram a leaf or planar node
        covers exactly where it has one (a block of a gridded polygon's elements: its leaves' area
        equals the parallelogram's), for the exact point-to-polygon factor; has_outline : (n,) bool
    """

    kind: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    first_child: np.ndarray
    n_child: np.ndarray
    parent: np.ndarray
    polygon: np.ndarray
    elem: np.ndarray
    area: np.ndarray
    normal: np.ndarray
    axes: np.ndarray
    coef: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    centre: np.ndarray
    radius: np.ndarray
    centroid: np.ndarray
    points: np.ndarray
    point_normal: np.ndarray
    leaf_elem: np.ndarray
    elem_node: np.ndarray
    slot: np.ndarray
    n_slots: int
    corners: np.ndarray
    n_corners: np.ndarray
    outline: np.ndarray
    has_outline: np.ndarray
    cluster_row: np.ndarray
    channel_centroid: np.ndarray

    @property
    def n_nodes(self) -> int:
        return len(self.kind)

    @property
    def nbytes(self) -> int:
        """Bytes the tree's arrays hold."""
        return int(sum(getattr(self, f).nbytes for f in self.__dataclass_fields__
                       if isinstance(getattr(self, f), np.ndarray)))

    def slot_node(self) -> np.ndarray:
        """(n_slots,) int64, the node each receiver slot belongs to."""
        width = np.where(self.kind == CLUSTER, 6, 1)
        return np.repeat(np.arange(self.n_nodes), width)


def orientation_weights(normals: np.ndarray) -> np.ndarray:
    """(m, 6) half-axis weights of unit normals (m, 3): ``max(+-n_k, 0) / |n|_1``."""
    n = np.asarray(normals, dtype=np.float64)
    w = np.concatenate([np.maximum(n, 0.0)[:, :, None], np.maximum(-n, 0.0)[:, :, None]], axis=2).reshape(-1, 6)
    return w / np.maximum(np.abs(n).sum(axis=1), 1e-300)[:, None]


@njit(cache=True)
def _extent(pts, perm, s0, s1):  # pragma: no cover - compiled
    """(3,) the extent along each axis of the points pts[perm[s0:s1]]."""
    ext = np.zeros(3)
    for k in range(3):
        mn, mx = np.inf, -np.inf
        for t in range(s0, s1):
            v = pts[perm[t], k]
            mn = min(mn, v)
            mx = max(mx, v)
        ext[k] = mx - mn
    return ext


@njit(cache=True)
def _halve(pts, perm, s0, s1):  # pragma: no cover - compiled
    """Sort the items ``perm[s0:s1]`` along the longer extent of their points and return the
    split index nearest the middle that falls between distinct coordinates, so a grid's rows
    or columns stay whole (its blocks are rectangles); the next longer axis where every item has
    the same coordinate on that one, the middle where all coincide."""
    ext = _extent(pts, perm, s0, s1)
    order_axes = np.argsort(-ext)
    m = s1 - s0
    mid = m // 2
    for a in range(3):
        ax = order_axes[a]
        if ext[ax] <= 0.0:
            break
        keys = np.empty(m)
        for t in range(s0, s1):
            keys[t - s0] = pts[perm[t], ax]
        order = np.argsort(keys, kind="mergesort")
        gap = 1e-9 * ext[ax]
        best = -1
        for off in range(m):
            for k in (mid - off, mid + off):
                if 0 < k < m and keys[order[k]] - keys[order[k - 1]] > gap:
                    best = k
                    break
            if best >= 0:
                break
        if best < 0:
            continue
        seg = perm[s0:s1].copy()
        for t in range(m):
            perm[s0 + t] = seg[order[t]]
        return s0 + best
    return s0 + mid


@njit(cache=True)
def _halve_sah(pts, box_lo, box_hi, perm, s0, s1):  # pragma: no cover - compiled
    """Sort the items ``perm[s0:s1]`` along the longer extent of their points and split where the
    surface-area heuristic is lowest: k x area(box of the first k items' boxes) + (m - k) x
    area(box of the rest), so a distant group of polygons lands in one cluster."""
    ext = _extent(pts, perm, s0, s1)
    ax = int(np.argmax(ext))
    m = s1 - s0
    if ext[ax] <= 0.0:
        return s0 + m // 2
    keys = np.empty(m)
    for t in range(s0, s1):
        keys[t - s0] = pts[perm[t], ax]
    order = np.argsort(keys, kind="mergesort")
    seg = perm[s0:s1].copy()
    for t in range(m):
        perm[s0 + t] = seg[order[t]]
    left = np.empty(m)  # surface area of the box of items [0, k]
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for t in range(m):
        i = perm[s0 + t]
        for k in range(3):
            lo[k] = min(lo[k], box_lo[i, k])
            hi[k] = max(hi[k], box_hi[i, k])
        dx, dy, dz = hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]
        left[t] = dx * dy + dy * dz + dz * dx
    lo[:] = np.inf
    hi[:] = -np.inf
    best, best_k = np.inf, m // 2
    for t in range(m - 1, 0, -1):
        i = perm[s0 + t]
        for k in range(3):
            lo[k] = min(lo[k], box_lo[i, k])
            hi[k] = max(hi[k], box_hi[i, k])
        dx, dy, dz = hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]
        cost = t * left[t - 1] + (m - t) * (dx * dy + dy * dz + dz * dx)
        if cost < best:
            best, best_k = cost, t
    return s0 + best_k


@njit(cache=True)
def _kd4(pts, perm, lo, hi, first_child, n_child, parent, queue, n_nodes, box_lo, box_hi, sah):  # pragma: no cover
    """Split the nodes of ``queue`` (and their new children, breadth-first): the items
    ``perm[lo:hi]`` halved along the longer extent of their points ``pts``, then, for a
    polygon's elements, each half halved again (up to four children: a quadtree on a grid); with
    ``sah`` (the polygons) into the two halves of `_halve_sah`. A node of one item is a leaf.
    Appends the children after ``n_nodes``; returns the new node count."""
    pending = [q for q in queue]
    head = 0
    ranges = np.empty((4, 2), np.int64)
    while head < len(pending):
        node = pending[head]
        head += 1
        a, b = lo[node], hi[node]
        if b - a < 2:
            continue
        mid = _halve_sah(pts, box_lo, box_hi, perm, a, b) if sah else _halve(pts, perm, a, b)
        count = 0
        for s0, s1 in ((a, mid), (mid, b)):
            if s1 - s0 < 2 or sah:  # the cluster BVH is binary: every group keeps its own node
                ranges[count, 0], ranges[count, 1] = s0, s1
                count += 1
            else:
                m2 = _halve_sah(pts, box_lo, box_hi, perm, s0, s1) if sah else _halve(pts, perm, s0, s1)
                ranges[count, 0], ranges[count, 1] = s0, m2
                ranges[count + 1, 0], ranges[count + 1, 1] = m2, s1
                count += 2
        first_child[node] = n_nodes
        n_child[node] = count
        for c in range(count):
            lo[n_nodes], hi[n_nodes] = ranges[c, 0], ranges[c, 1]
            parent[n_nodes] = node
            first_child[n_nodes] = -1
            n_child[n_nodes] = 0
            pending.append(n_nodes)
            n_nodes += 1
    return n_nodes


@njit(cache=True)
def _bottom_up(order_desc, parent, area, centroid_sum, axes, lower, upper):  # pragma: no cover
    """Sum areas, area-weighted centroids and half-axis areas and merge boxes from the
    children into their parents, nodes visited in decreasing number."""
    for node in order_desc:
        p = parent[node]
        if p < 0:
            continue
        area[p] += area[node]
        for k in range(3):
            centroid_sum[p, k] += centroid_sum[node, k]
            lower[p, k] = min(lower[p, k], lower[node, k])
            upper[p, k] = max(upper[p, k], upper[node, k])
        for k in range(6):
            axes[p, k] += axes[node, k]


@njit(cache=True)
def _channel_sums(kind, parent, cluster_row, axes, centroid, sums):  # pragma: no cover - compiled
    """sums[cluster_row[p], k] += (the A c_k-weighted centroid sum of each child of cluster p),
    nodes visited in decreasing number (children after their parents): a planar child or leaf
    has one normal, so its part is axes_k x its centroid; a cluster child passes its sums on."""
    for node in range(len(parent) - 1, 0, -1):
        p = parent[node]
        if kind[p] != CLUSTER:
            continue
        rp = cluster_row[p]
        for k in range(6):
            for c in range(3):
                if kind[node] == CLUSTER:
                    sums[rp, k, c] += sums[cluster_row[node], k, c]
                else:
                    sums[rp, k, c] += axes[node, k] * centroid[node, c]


def channel_centroids(kind, parent, axes, centroid):
    """(cluster_row (n,) int64, channel_centroid (nc, 6, 3) m): per cluster and half-axis k the
    centroid of its members weighted by their half-axis areas A c_k (axes (n, 6) m2, centroids
    (n, 3) m; the cluster's centroid where axes_k is 0). The same for a tree's mirror image,
    given its reflected centroids and axes (`radiosity.transport.hierarchy.specular`)."""
    clusters = np.flatnonzero(kind == CLUSTER)
    row = np.full(len(kind), -1, np.int64)
    row[clusters] = np.arange(len(clusters))
    sums = np.zeros((len(clusters), 6, 3))
    _channel_sums(kind, parent, row, axes, centroid, sums)
    a = axes[clusters][:, :, None]
    out = np.where(a > 0, sums / np.where(a > 0, a, 1.0), centroid[clusters][:, None, :])
    return row, np.ascontiguousarray(out)


def leaf_points(mesh) -> np.ndarray:
    """(ne, SAMPLES, 3) m, the quadrature points of every element as a receiver, equal weights:
    a parallelogram's 2 x 2 Gauss-Legendre points (exact for cubics in each direction: the
    receiver's average of Lambert's point-to-polygon factor to within 1 % for elements sharing an
    edge, tests/test_hierarchy.py), a triangle's four sub-triangle centroids."""
    from radiosity.transport.luminaires import element_points

    g = 0.5 - 0.5 / np.sqrt(3.0), 0.5 + 0.5 / np.sqrt(3.0)
    s = np.array([g[0], g[0], g[1], g[1]])
    t = np.array([g[0], g[1], g[0], g[1]])
    v, c = mesh.vertices, mesh.elem_corners
    a, b, d = v[c[:, 0]], v[c[:, 1]], v[np.maximum(c[:, 3], 0)]
    gauss = a[:, None] + s[None, :, None] * (b - a)[:, None] + t[None, :, None] * (d - a)[:, None]
    tri, k = element_points(mesh, 2)
    tri = tri.reshape(mesh.n_elements, k, 3)
    return np.where((c[:, 3] >= 0)[:, None, None], gauss, tri)


#: a node's leaves cover its parallelogram outline when their area is this close to the outline's
OUTLINE_AREA_TOLERANCE = 1e-6


def _outlines(mesh, kind, parent, polygon, elem, area, leaf):
    """(outline (n, 4, 3), has_outline (n,)) of every node (see `Tree`): in each polygon's affine
    frame (the edges a->b and a->d of its first parallelogram element), the box of its leaves'
    corners, kept where the leaves fill it."""
    n = len(kind)
    c = mesh.elem_corners
    v = mesh.vertices
    quad = c[:, 3] >= 0
    poly_of = mesh.patch_polygon[mesh.elem_patch]
    n_poly = int(poly_of.max()) + 1
    # each polygon's frame from its first parallelogram element
    first = np.full(n_poly, -1, np.int64)
    q_elems = np.flatnonzero(quad)
    first[poly_of[q_elems[::-1]]] = q_elems[::-1]
    ok_poly = first >= 0
    f = np.maximum(first, 0)
    o = v[c[f, 0]]
    e1 = v[c[f, 1]] - o
    e2 = v[c[f, 3]] - o
    # (s, t) of every element corner in its polygon's frame
    g11 = np.einsum("ij,ij->i", e1, e1)
    g12 = np.einsum("ij,ij->i", e1, e2)
    g22 = np.einsum("ij,ij->i", e2, e2)
    det = g11 * g22 - g12 * g12
    ok_poly &= det > 0
    det = np.where(ok_poly, det, 1.0)
    pe = poly_of
    corners = v[np.where(quad[:, None], c, c[:, [0, 1, 2, 2]])] - o[pe][:, None, :]  # (ne, 4, 3)
    b1 = np.einsum("ekj,ej->ek", corners, e1[pe])
    b2 = np.einsum("ekj,ej->ek", corners, e2[pe])
    sc = (g22[pe, None] * b1 - g12[pe, None] * b2) / det[pe, None]
    tc = (g11[pe, None] * b2 - g12[pe, None] * b1) / det[pe, None]
    lo_st = np.full((n, 2), np.inf)
    hi_st = np.full((n, 2), -np.inf)
    le = elem[leaf]
    lo_st[leaf, 0], hi_st[leaf, 0] = sc[le].min(axis=1), sc[le].max(axis=1)
    lo_st[leaf, 1], hi_st[leaf, 1] = tc[le].min(axis=1), tc[le].max(axis=1)
    _box_up(np.arange(n - 1, -1, -1), parent, lo_st, hi_st, kind)
    pn = np.maximum(polygon, 0)
    cross = np.linalg.norm(np.cross(e1[pn], e2[pn]), axis=1)
    finite = np.all(np.isfinite(lo_st) & np.isfinite(hi_st), axis=1)
    lo_st = np.where(finite[:, None], lo_st, 0.0)
    hi_st = np.where(finite[:, None], hi_st, 0.0)
    box_area = (hi_st[:, 0] - lo_st[:, 0]) * (hi_st[:, 1] - lo_st[:, 1]) * cross
    has = ((kind != CLUSTER) & ok_poly[pn] & finite
           & (np.abs(box_area - area) <= OUTLINE_AREA_TOLERANCE * area))
    s0, s1, t0, t1 = lo_st[:, 0], hi_st[:, 0], lo_st[:, 1], hi_st[:, 1]
    base = o[pn]
    A = base + s0[:, None] * e1[pn] + t0[:, None] * e2[pn]
    B = base + s1[:, None] * e1[pn] + t0[:, None] * e2[pn]
    C = base + s1[:, None] * e1[pn] + t1[:, None] * e2[pn]
    D = base + s0[:, None] * e1[pn] + t1[:, None] * e2[pn]
    outline = np.stack([A, B, C, D], axis=1)
    outline = np.where(has[:, None, None], outline, 0.0)
    # counter-clockwise about the node's normal
    flip = np.einsum("ij,ij->i", np.cross(e1[pn], e2[pn]), _node_normals(mesh, kind, parent, elem, leaf)) < 0
    outline[flip] = outline[flip][:, ::-1]
    return outline, has


def _node_normals(mesh, kind, parent, elem, leaf):
    """(n, 3) the normal of each leaf or planar node (any of its leaves'), 0 for clusters."""
    out = np.zeros((len(kind), 3))
    out[leaf] = mesh.elem_normal[elem[leaf]]
    # a planar node's leaves share its normal: take it from its first descendant leaf
    _copy_down_normals(np.arange(len(kind) - 1, -1, -1), parent, kind, out)
    return out


@njit(cache=True)
def _copy_down_normals(order_desc, parent, kind, out):  # pragma: no cover - compiled
    for node in order_desc:
        p = parent[node]
        if p >= 0 and kind[p] != CLUSTER:
            out[p, 0], out[p, 1], out[p, 2] = out[node, 0], out[node, 1], out[node, 2]


@njit(cache=True)
def _box_up(order_desc, parent, lo, hi, kind):  # pragma: no cover - compiled
    """Merge (s, t) boxes into the planar parents, children first."""
    for node in order_desc:
        p = parent[node]
        if p < 0 or kind[p] == CLUSTER:
            continue
        for k in range(2):
            lo[p, k] = min(lo[p, k], lo[node, k])
            hi[p, k] = max(hi[p, k], hi[node, k])


def _gauss_points(outline):
    """(n, 4, 3) the 2 x 2 Gauss-Legendre points of parallelograms (n, 4, 3)."""
    g = (0.5 - 0.5 / np.sqrt(3.0), 0.5 + 0.5 / np.sqrt(3.0))
    s = np.array([g[0], g[0], g[1], g[1]])
    t = np.array([g[0], g[1], g[0], g[1]])
    a, b, d = outline[:, 0], outline[:, 1], outline[:, 3]
    return a[:, None] + s[None, :, None] * (b - a)[:, None] + t[None, :, None] * (d - a)[:, None]


def build_tree(mesh, visible: np.ndarray) -> Tree:
    """The hierarchy over ``mesh``'s visible elements ((ne,) bool; hidden ones are left out)."""
    visible = np.asarray(visible, dtype=bool)
    elems = np.flatnonzero(visible).astype(np.int64)
    if len(elems) == 0:
        raise ValueError("the hierarchy needs at least one visible element")
    poly_of = mesh.patch_polygon[mesh.elem_patch]
    # the polygons that keep an element, each a contiguous block of elements
    by_poly = elems[np.argsort(poly_of[elems], kind="stable")]
    polys, starts, counts = np.unique(poly_of[by_poly], return_index=True, return_counts=True)
    n_poly = len(polys)
    cap = 2 * len(elems) + 2 * n_poly + 4
    lo = np.zeros(cap, np.int64)
    hi = np.zeros(cap, np.int64)
    first_child = np.full(cap, -1, np.int64)
    n_child = np.zeros(cap, np.int64)
    parent = np.full(cap, -1, np.int64)
    # stage 1: the cluster BVH over the polygons (items: polygon blocks, by area-weighted centroid)
    a = mesh.elem_area[by_poly]
    c = mesh.elem_centroid[by_poly]
    poly_area = np.add.reduceat(a, starts)
    poly_centre = np.add.reduceat(c * a[:, None], starts) / poly_area[:, None]
    poly_perm = np.arange(n_poly, dtype=np.int64)
    ec = mesh.vertices[np.where((mesh.elem_corners[by_poly, 3] >= 0)[:, None], mesh.elem_corners[by_poly],
                                mesh.elem_corners[by_poly][:, [0, 1, 2, 2]])]
    poly_lo = np.minimum.reduceat(ec.min(axis=1), starts)
    poly_hi = np.maximum.reduceat(ec.max(axis=1), starts)
    lo[0], hi[0] = 0, n_poly
    n_nodes = _kd4(poly_centre, poly_perm, lo, hi, first_child, n_child, parent,
                   np.zeros(1, np.int64), 1, poly_lo, poly_hi, True)
    n_cluster_stage = n_nodes
    # the leaf order: the polygons' blocks in BVH order
    block_start = starts[poly_perm]
    block_count = counts[poly_perm]
    offsets = np.concatenate([[0], np.cumsum(block_count)])
    leaf_elem = np.concatenate([by_poly[s:s + k] for s, k in zip(block_start, block_count)])
    lo[:n_nodes], hi[:n_nodes] = offsets[lo[:n_nodes]], offsets[hi[:n_nodes]]
    is_poly_root = np.zeros(cap, bool)
    is_poly_root[:n_nodes] = first_child[:n_nodes] < 0
    # stage 2: a quadtree over each polygon's elements
    roots = np.flatnonzero(is_poly_root[:n_nodes])
    n_nodes = _kd4(mesh.elem_centroid, leaf_elem, lo, hi, first_child, n_child, parent, roots, n_nodes,
                   np.zeros((1, 3)), np.zeros((1, 3)), False)
    sl = slice(0, n_nodes)
    lo, hi, first_child, n_child, parent = lo[sl], hi[sl], first_child[sl], n_child[sl], parent[sl]
    leaf = first_child < 0
    kind = np.where(leaf, LEAF, np.where(np.arange(n_nodes) < n_cluster_stage, CLUSTER, PLANAR)).astype(np.int8)
    kind[is_poly_root[:n_nodes] & ~leaf] = PLANAR
    elem = np.where(leaf, leaf_elem[np.minimum(lo, len(leaf_elem) - 1)], -1)
    polygon = np.where(kind != CLUSTER, poly_of[leaf_elem[np.minimum(lo, len(leaf_elem) - 1)]], -1)
    elem_node = np.full(mesh.n_elements, -1, np.int64)
    elem_node[elem[leaf]] = np.flatnonzero(leaf)

    # geometry, leaves first, then summed up the tree
    corners_idx = mesh.elem_corners
    quad = corners_idx[:, 3] >= 0
    corners = mesh.vertices[np.where(quad[:, None], corners_idx, corners_idx[:, [0, 1, 2, 2]])]
    n_corners = np.where(quad, 4, 3).astype(np.int64)
    area = np.zeros(n_nodes)
    centroid_sum = np.zeros((n_nodes, 3))
    axes = np.zeros((n_nodes, 6))
    lower = np.full((n_nodes, 3), np.inf)
    upper = np.full((n_nodes, 3), -np.inf)
    le = elem[leaf]
    area[leaf] = mesh.elem_area[le]
    centroid_sum[leaf] = mesh.elem_centroid[le] * mesh.elem_area[le, None]
    w6 = orientation_weights(mesh.elem_normal[le])
    axes[leaf] = w6 * mesh.elem_area[le, None]
    lower[leaf] = corners[le].min(axis=1)
    upper[leaf] = corners[le].max(axis=1)
    _bottom_up(np.arange(n_nodes - 1, -1, -1), parent, area, centroid_sum, axes, lower, upper)
    centroid = centroid_sum / area[:, None]
    rep = leaf_elem[np.minimum(lo, len(leaf_elem) - 1)]  # any leaf of the node
    normal = np.where((kind == CLUSTER)[:, None], 0.0, mesh.elem_normal[rep])
    coef = np.where((kind == CLUSTER)[:, None], 0.0, orientation_weights(np.where(
        (kind == CLUSTER)[:, None], np.array([0.0, 0.0, 1.0]), normal)))
    centre = 0.5 * (lower + upper)
    radius = 0.5 * np.linalg.norm(upper - lower, axis=1)

    # sample points: leaves on their own element, larger nodes at their leaves' area quantiles
    points = np.empty((n_nodes, SAMPLES, 3))
    point_normal = np.empty((n_nodes, SAMPLES, 3))
    points[leaf] = leaf_points(mesh)[le]
    point_normal[leaf] = mesh.elem_normal[le][:, None, :]
    inner = np.flatnonzero(~leaf)
    cum = np.concatenate([[0.0], np.cumsum(mesh.elem_area[leaf_elem])])
    q = (np.arange(SAMPLES) + 0.5) / SAMPLES
    target = cum[lo[inner], None] + q[None, :] * (cum[hi[inner]] - cum[lo[inner]])[:, None]
    pick = np.clip(np.searchsorted(cum, target, side="right") - 1, lo[inner, None], hi[inner, None] - 1)
    picked = leaf_elem[pick]
    points[inner] = mesh.elem_centroid[picked]
    point_normal[inner] = mesh.elem_normal[picked]

    outline, has_outline = _outlines(mesh, kind, parent, polygon, elem, area, leaf)
    gauss = _gauss_points(outline)
    use = has_outline & ~leaf
    points[use] = gauss[use]

    width = np.where(kind == CLUSTER, 6, 1)
    slot = np.concatenate([[0], np.cumsum(width)[:-1]]).astype(np.int64)
    cluster_row, channel_centroid = channel_centroids(kind, parent, axes, centroid)
    return Tree(kind=kind, lo=lo, hi=hi, first_child=first_child, n_child=n_child, parent=parent,
                polygon=polygon.astype(np.int64), elem=elem.astype(np.int64), area=area, normal=normal,
                axes=axes, coef=coef, lower=lower, upper=upper, centre=centre, radius=radius, centroid=centroid,
                points=points, point_normal=point_normal, leaf_elem=leaf_elem, elem_node=elem_node,
                slot=slot, n_slots=int(width.sum()), corners=corners, n_corners=n_corners,
                outline=outline, has_outline=has_outline, cluster_row=cluster_row,
                channel_centroid=channel_centroid)
