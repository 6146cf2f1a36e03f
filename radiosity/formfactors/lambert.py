"""Lambert's contour formula for the form factor from a differential area to a polygon, compiled.

``F = -1/(2 pi) sum_i beta_i (n . g_i)``: edge i of the polygon (clipped to the half-space above
the point's tangent plane, Sutherland-Hodgman) subtends the angle ``beta_i`` at the point, and
``g_i`` is the unit normal of the plane through the point and the edge. The sum is signed:
positive when the polygon's counter-clockwise side faces the point.

One copy of the law: `radiosity.formfactors.analytic.point_to_polygon` (the reference the
backends are tested against) and the hierarchy's element links
(`radiosity.transport.hierarchy.kernels`) both call `contour_one`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

@njit(cache=True, nogil=True, inline="always")
def _edge_term(ax, ay, az, bx, by, bz, nx, ny, nz):  # pragma: no cover - compiled
    """beta (n . g) of the edge a -> b seen from the origin."""
    cx = ay * bz - az * by
    cy = az * bx - ax * bz
    cz = ax * by - ay * bx
    c_len = math.sqrt(cx * cx + cy * cy + cz * cz)
    if c_len <= 0.0:
        return 0.0
    beta = math.atan2(c_len, ax * bx + ay * by + az * bz)
    return beta * (cx * nx + cy * ny + cz * nz) / c_len


@njit(cache=True, nogil=True)
def contour_one(px, py, pz, nx, ny, nz, poly, k):  # pragma: no cover - compiled
    """Signed contour sum at point (px, py, pz) with unit normal (nx, ny, nz) over the first
    ``k`` vertices of ``poly`` (K, 3), clipped above the tangent plane. The clipped polygon's
    vertices are generated in order and summed edge by edge, so nothing is allocated."""
    total = 0.0
    first = True
    fx = fy = fz = 0.0  # the clipped polygon's first vertex
    lx = ly = lz = 0.0  # the last vertex emitted
    for j in range(k):
        i = j + 1 if j + 1 < k else 0
        rx, ry, rz = poly[j, 0] - px, poly[j, 1] - py, poly[j, 2] - pz
        sx, sy, sz = poly[i, 0] - px, poly[i, 1] - py, poly[i, 2] - pz
        h = rx * nx + ry * ny + rz * nz
        h1 = sx * nx + sy * ny + sz * nz
        for slot in range(2):
            if slot == 0:
                if h < 0.0:
                    continue
                vx, vy, vz = rx, ry, rz
            else:
                if not ((h > 0.0 and h1 < 0.0) or (h < 0.0 and h1 > 0.0)):
                    continue
                f = h / (h - h1)
                vx, vy, vz = rx + f * (sx - rx), ry + f * (sy - ry), rz + f * (sz - rz)
            if first:
                fx, fy, fz = vx, vy, vz
                first = False
            else:
                total += _edge_term(lx, ly, lz, vx, vy, vz, nx, ny, nz)
            lx, ly, lz = vx, vy, vz
    if not first:
        total += _edge_term(lx, ly, lz, fx, fy, fz, nx, ny, nz)
    return -total / (2.0 * math.pi)


@njit(cache=True)
def contour_sums(p, n, poly):  # pragma: no cover - compiled
    """(m,) signed contour sums of points p (m, 3) with unit normals n (m, 3) over poly (k, 3)."""
    out = np.empty(p.shape[0])
    k = poly.shape[0]
    for a in range(p.shape[0]):
        out[a] = contour_one(p[a, 0], p[a, 1], p[a, 2], n[a, 0], n[a, 1], n[a, 2], poly, k)
    return out


@njit(cache=True)
def edge_terms(a, b, n, out):  # pragma: no cover - compiled
    """out[i] = beta (n . g) of edge a[i] -> b[i] seen from the origin with unit normal n[i]
    (all (m, 3), out (m,)): the edge term of `contour_one`, for callers that clip themselves
    (`radiosity.formfactors.analytic.contour_terms`)."""
    for i in range(a.shape[0]):
        out[i] = _edge_term(a[i, 0], a[i, 1], a[i, 2], b[i, 0], b[i, 1], b[i, 2], n[i, 0], n[i, 1], n[i, 2])

