"""Vertex values for display: from piecewise-constant element values to a continuous field.

Radiosity gives one value per element (its average). The display (walkthrough, VTK export, the
ray tracer's smooth shading) interpolates vertex values across each element, so the vertex
values decide how faithful the picture is.

* An *interior* vertex, surrounded by visible elements, takes the value at the vertex of the
  area-weighted least-squares plane through their values (at their centroids), kept within
  their range. Around a regular vertex this is their area-weighted average; where the ring is
  lopsided (a large unsplit element beside the small children of a split one, an irregular
  triangulation) the average would be the value at the ring's centroid, off the vertex by a
  fraction of an element, and the plane is exact for a linear field either way.
* A vertex on the *outline* of the visible part of a polygon (its edges, corners, the footprint
  of a box standing on it) has elements on one side only, and their average is the value half
  an element inwards: a wall darkening into a corner would be shown too bright along the
  corner, by half an element's change. Such a vertex takes the value at the vertex of a
  least-squares plane through the element values around it (the elements touching it and
  their vertex neighbours, values at centroids); the plane is bounded to the range of those
  values widened by half of it on either side (and kept >= 0 where they are), so a peak next
  to an edge cannot shoot far past what was computed.
* A T-vertex of adaptive refinement (``hanging`` rows (vertex, a, b)) is interpolated along the
  unsplit edge a-b, so the two sides of the edge agree and there is no seam.

Vertices are shared only within a planar polygon, so creases between walls stay sharp.
"""

from __future__ import annotations

import numpy as np

from radiosity.mesh.build import element_edges

#: how far past the range of the stencil's values an extrapolated outline vertex may go,
#: as a fraction of that range
EXTRAPOLATION_MARGIN = 0.5


def vertex_values(vertices: np.ndarray, corners: np.ndarray, area: np.ndarray,
                  hidden: np.ndarray, hanging: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Vertex values (nv, ...) from element values ``values`` (ne, ...).

    vertices (nv, 3) m; corners (ne, 4) int64 (-1 = triangle); area (ne,) m2; hidden (ne,) bool
    (excluded: they are never seen); hanging (h, 3) int64 rows (vertex, a, b) in creation order.
    """
    flat = np.asarray(values, dtype=np.float64).reshape(len(values), -1)
    nv = len(vertices)
    visible = ~np.asarray(hidden, dtype=bool)
    w = area * visible
    acc = np.zeros((nv, flat.shape[1]))
    wsum = np.zeros(nv)
    for k in range(4):
        idx = corners[:, k]
        ok = idx >= 0
        np.add.at(acc, idx[ok], flat[ok] * w[ok, None])
        np.add.at(wsum, idx[ok], w[ok])
    out = np.divide(acc, wsum[:, None], out=np.zeros_like(acc), where=wsum[:, None] > 0)
    _ring_planes(out, vertices, corners, w, flat)

    outline = outline_vertices(corners, visible, hanging, nv)
    if outline.any():
        _extrapolate(out, outline, vertices, corners, visible, flat)
    for v, a, b in hanging:  # in creation order: a T-vertex may sit on a T-vertex's edge
        out[v] = 0.5 * (out[a] + out[b])
    return out.reshape((nv,) + np.shape(values)[1:])


#: a vertex's ring of element centroids must spread at least this much across its narrower
#: direction (variance, as a fraction of their mean squared distance from the vertex) for a
#: plane to be fitted through it
RING_SPREAD = 1e-3


def _corner_means(vertices: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """(ne, 3) the mean of each element's corners (its centroid for triangles and parallelograms)."""
    used = corners >= 0
    safe = np.where(used, corners, corners[:, :1])
    return (vertices[safe] * used[..., None]).sum(axis=1) / used.sum(axis=1)[:, None]


def _ring_planes(out, vertices, corners, w, flat) -> None:
    """Replace ``out`` (nv, c) by the weighted least-squares plane through the values of each
    vertex's ring of elements (weights ``w`` (ne,), 0 for hidden ones), evaluated at the vertex
    and clipped to the ring's range; vertices whose ring centroids are (nearly) collinear keep
    the average already in ``out``. Vectorised: the 3 x 3 normal equations of every vertex are
    accumulated at once."""
    nv, ne = len(vertices), len(corners)
    k = np.repeat(np.arange(ne), 4)
    v = corners.ravel()
    ok = (v >= 0) & (w[k] > 0)
    k, v = k[ok], v[ok]
    if len(k) == 0:
        return
    centroid = _corner_means(vertices, corners)
    safe = np.where(corners >= 0, corners, corners[:, :1])
    a, b, c = (vertices[safe[:, i]] for i in range(3))
    normal = np.cross(b - a, c - a)
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
    # in-plane axes per incidence, from its element's normal (a vertex's elements share a plane)
    n = normal[k]
    ref = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    e1 = np.cross(n, ref)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(n, e1)
    d = centroid[k] - vertices[v]
    basis = np.stack([np.ones(len(k)), (d * e1).sum(1), (d * e2).sum(1)], axis=1)  # (m, 3)
    wk = w[k]
    M = np.zeros((nv, 3, 3))
    np.add.at(M, v, wk[:, None, None] * basis[:, :, None] * basis[:, None, :])
    rhs = np.zeros((nv, 3, flat.shape[1]))
    np.add.at(rhs, v, wk[:, None, None] * basis[:, :, None] * flat[k][:, None, :])
    # spread of the ring: eigenvalues of its weighted covariance about its weighted centroid
    W = np.maximum(M[:, 0, 0], 1e-300)
    mean = M[:, 0, 1:] / W[:, None]
    cov = M[:, 1:, 1:] / W[:, None, None] - mean[:, :, None] * mean[:, None, :]
    lam = np.linalg.eigvalsh(cov)
    reach = (M[:, 1, 1] + M[:, 2, 2]) / W  # mean squared distance of the centroids from the vertex
    fit = (M[:, 0, 0] > 0) & (lam[:, 0] > RING_SPREAD * reach)
    if not fit.any():
        return
    coef = np.linalg.solve(M[fit], rhs[fit])  # (nf, 3, c)
    lo = np.full((nv, flat.shape[1]), np.inf)
    hi = np.full((nv, flat.shape[1]), -np.inf)
    np.minimum.at(lo, v, flat[k])
    np.maximum.at(hi, v, flat[k])
    out[fit] = np.clip(coef[:, 0, :], lo[fit], hi[fit])


def outline_vertices(corners: np.ndarray, visible: np.ndarray, hanging: np.ndarray,
                     nv: int) -> np.ndarray:
    """(nv,) bool: vertices on an edge that has visible elements on one side only.

    An edge of an unsplit element that its split neighbour meets as two half edges (a T-junction,
    from ``hanging``) has elements on both sides, and so do its half edges."""
    lo, hi, owner = element_edges(corners)
    keep = visible[owner]
    lo, hi = lo[keep], hi[keep]
    key = lo.astype(np.int64) * nv + hi
    uniq, count = np.unique(key, return_counts=True)
    used = set(uniq.tolist())
    single = uniq[count == 1]
    if len(single) == 0:
        return np.zeros(nv, dtype=bool)
    parent, children = {}, {}
    for m, a, b in np.asarray(hanging, dtype=np.int64).reshape(-1, 3).tolist():
        whole = min(a, b) * nv + max(a, b)
        halves = (min(a, m) * nv + max(a, m), min(m, b) * nv + max(m, b))
        children[whole] = halves
        for h in halves:
            parent[h] = whole

    def covered(e) -> bool:
        x = e
        while x in parent:  # a half edge whose whole edge (or an ancestor) is an element's
            x = parent[x]
            if x in used:
                return True
        stack = list(children.get(e, ()))
        while stack:  # a whole edge whose halves (or their halves) are elements'
            x = stack.pop()
            if x in used:
                return True
            stack.extend(children.get(x, ()))
        return False

    outline = np.zeros(nv, dtype=bool)
    for e in single.tolist():
        if parent or children:
            if covered(e):
                continue
        outline[e // nv] = True
        outline[e % nv] = True
    return outline


def _extrapolate(out, outline, vertices, corners, visible, flat) -> None:
    """Replace ``out`` (nv, c) at outline vertices by the bounded least-squares plane (in place).

    Each outline vertex's stencil: the visible elements touching it and its neighbours through
    them. The plane's axes are the two principal directions of the stencil's centroids; its
    value at the vertex is fitted in those axes about the centroids' mean (the same plane as an
    unweighted least squares on (1, x . a0, x . a1)). Vectorised over the vertices: the stencils
    as sorted (vertex, element) pairs, their sums by `np.add.reduceat`."""
    ne, nv = len(corners), len(vertices)
    rows = np.repeat(np.arange(ne), 4)
    cols = corners.ravel()
    ok = (cols >= 0) & np.repeat(visible, 4)
    rows, cols = rows[ok], cols[ok]
    # vertex -> visible elements (CSR)
    order = np.argsort(cols, kind="stable")
    v_sorted, e_sorted = cols[order], rows[order]
    start = np.searchsorted(v_sorted, np.arange(nv + 1))

    def ring_pairs(vs):
        """(vertex, element) for every visible element touching each of ``vs``."""
        count = start[vs + 1] - start[vs]
        owner = np.repeat(vs, count)
        first = np.repeat(start[vs] - np.cumsum(count) + count, count)
        return owner, e_sorted[first + np.arange(count.sum())]

    v0, e0 = ring_pairs(np.flatnonzero(outline))
    # the ring elements' corners: the vertex's neighbours (itself included)
    nb = corners[e0]
    keep = nb >= 0
    key = np.unique(np.repeat(v0, 4)[keep.ravel()] * nv + nb[keep])
    v1, u1 = key // nv, key % nv
    # their rings: the stencil, (vertex, element) unique and sorted by vertex, then element
    count = start[u1 + 1] - start[u1]
    owner = np.repeat(v1, count)
    _, elem = ring_pairs(u1)
    key = np.unique(owner * ne + elem)
    pv, pe = key // ne, key % ne
    if len(pv) == 0:
        return
    heads = np.flatnonzero(np.r_[True, pv[1:] != pv[:-1]])
    n = np.diff(np.r_[heads, len(pv)])
    big = n >= 3
    # keep the stencils of 3 or more elements
    group = np.repeat(np.arange(len(heads)), n)
    sel = big[group]
    pv, pe = pv[sel], pe[sel]
    if len(pv) == 0:
        return
    heads = np.flatnonzero(np.r_[True, pv[1:] != pv[:-1]])
    n = np.diff(np.r_[heads, len(pv)])
    group = np.repeat(np.arange(len(heads)), n)
    vert = pv[heads]

    x = _corner_means(vertices, corners)[pe] - vertices[pv]  # (m, 3) centroids from the vertex
    y = flat[pe]  # (m, c)
    xbar = np.add.reduceat(x, heads, axis=0) / n[:, None]
    d = x - xbar[group]
    scatter = np.add.reduceat(d[:, :, None] * d[:, None, :], heads, axis=0)  # (g, 3, 3)
    lam, axes = np.linalg.eigh(scatter)  # ascending
    s = np.sqrt(np.maximum(lam, 0.0))
    plane = s[:, 1] > 1e-9 * np.maximum(s[:, 2], 1e-300)  # else collinear: keep the average
    a0, a1 = axes[:, :, 2], axes[:, :, 1]
    u0 = (d * a0[group]).sum(1)
    u1 = (d * a1[group]).sum(1)
    ybar = np.add.reduceat(y, heads, axis=0) / n[:, None]
    dy = y - ybar[group]
    s00 = np.add.reduceat(u0 * u0, heads)
    s01 = np.add.reduceat(u0 * u1, heads)
    s11 = np.add.reduceat(u1 * u1, heads)
    r0 = np.add.reduceat(u0[:, None] * dy, heads, axis=0)
    r1 = np.add.reduceat(u1[:, None] * dy, heads, axis=0)
    det = np.where(plane, s00 * s11 - s01 * s01, 1.0)
    b0 = (s11[:, None] * r0 - s01[:, None] * r1) / det[:, None]
    b1 = (s00[:, None] * r1 - s01[:, None] * r0) / det[:, None]
    p0 = -(xbar * a0).sum(1)  # the vertex in the plane's axes about the mean
    p1 = -(xbar * a1).sum(1)
    value = ybar + b0 * p0[:, None] + b1 * p1[:, None]
    lo = np.minimum.reduceat(y, heads, axis=0)
    hi = np.maximum.reduceat(y, heads, axis=0)
    margin = EXTRAPOLATION_MARGIN * (hi - lo)
    value = np.clip(value, lo - margin, hi + margin)
    value = np.where(lo >= 0, np.maximum(value, 0.0), value)
    out[vert[plane]] = value[plane]
