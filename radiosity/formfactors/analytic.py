"""Closed-form and quadrature form factors between planar polygons, without occlusion.

Used as the reference the numerical form-factor backends are tested against, and for near-field
corrections (neighbouring patches sharing an edge, where hemicubes and rays are least accurate).

Conventions
-----------
* Lengths in metres, polygons are (k, 3) float64 arrays of planar vertices, listed
  counter-clockwise seen from the polygon's front (lit) side: the front normal is the right-hand
  normal of the vertex order.
* Surfaces are one-sided, as in the radiosity solution: a point only sees what is above its
  tangent plane, and a polygon is only seen from its front side (a point behind a polygon's plane
  gets 0, unless ``two_sided=True``). With these conventions reciprocity ``A1 F12 = A2 F21``
  holds for every pair.

Functions
---------
point_to_polygon : differential area to polygon, Lambert's contour formula (exact)
contour_terms : the contour formula's term per edge (the one copy of the law)
polygon_to_polygon : polygon to polygon, adaptive Gauss quadrature of `point_to_polygon`
parallel_rectangles, perpendicular_rectangles, point_to_parallel_rectangle : Howell's catalogue
"""

from __future__ import annotations

import math

import numpy as np

from radiosity.scene.geometry import clip_polygon, triangulate_polygon
from radiosity.scene.tolerances import DEGENERATE_AREA, PLANARITY

#: `polygon_to_polygon` default: refinement stops when splitting the triangles changed their
#: integrals by less than this, in sum, relative to the total
QUADRATURE_RTOL = 1e-6
#: `polygon_to_polygon`: absolute floor on the accepted change, for form factors near 0
QUADRATURE_ATOL = 1e-13
#: `polygon_to_polygon`: give up refining after this many rounds of splitting ...
QUADRATURE_MAX_ROUNDS = 60
#: ... or once polygon 1 is cut into this many triangles
QUADRATURE_MAX_LEAVES = 100_000
#: `point_to_polygon` evaluates this many points at a time (bounds the (m, 2k, 3) work arrays)
_POINT_BATCH = 1 << 15


# ---------------------------------------------------------------------------------------------
# Polygon helpers


def _newell_normal(polygon: np.ndarray) -> tuple[np.ndarray, float]:
    """Unit right-hand normal (3,) and area (m2) of a planar polygon (k, 3), Newell's method."""
    nxt = np.roll(polygon, -1, axis=0)
    twice = np.cross(polygon - polygon[0], nxt - polygon[0]).sum(axis=0)
    length = float(np.linalg.norm(twice))
    return (twice / length if length > 0 else twice), 0.5 * length


def _check_polygon(polygon, name: str) -> tuple[np.ndarray, np.ndarray, float]:
    """Validated polygon (k, 3) float64, its unit normal (3,) and area (m2)."""
    poly = np.asarray(polygon, dtype=np.float64)
    if poly.ndim != 2 or poly.shape[1] != 3 or poly.shape[0] < 3:
        raise ValueError(f"{name} must be a (k >= 3, 3) array, got shape {poly.shape}")
    if not np.all(np.isfinite(poly)):
        raise ValueError(f"{name} has non-finite vertices")
    normal, area = _newell_normal(poly)
    diameter = float(np.max(np.linalg.norm(poly[:, None] - poly[None], axis=2)))
    if diameter == 0 or area < DEGENERATE_AREA * diameter**2:
        raise ValueError(f"{name} is degenerate (area {area:.3g} m2)")
    height = np.abs((poly - poly.mean(axis=0)) @ normal)
    if height.max() > PLANARITY * diameter:
        raise ValueError(f"{name} is not planar (a vertex is {height.max():.3g} m off its plane)")
    return poly, normal, area


def point_to_polygon(points, normals, polygon, *, two_sided: bool = False) -> np.ndarray:
    """Form factor from differential areas to a planar polygon, without occlusion.

    Lambert's contour formula, ``F = 1/(2 pi) sum_i beta_i (n . g_i)``, where edge i of the polygon
    subtends the angle ``beta_i`` at the point and ``g_i`` is the unit normal of the plane through
    the point and the edge. The polygon is first clipped to the half-space above the point's
    tangent plane (Sutherland-Hodgman, in `radiosity.formfactors.lambert.contour_one`), so a
    polygon partly behind the point gives the part in front, and one fully behind gives 0.

    Parameters
    ----------
    points : (m, 3) or (3,) float64, metres, the differential areas' positions
    normals : (m, 3) or (3,) float64, their unit normals (normalised here)
    polygon : (k, 3) float64, metres, planar, counter-clockwise seen from its front side
    two_sided : bool
        False (default): a point behind the polygon's plane sees its back side and gets 0.
        True: the polygon is seen from both sides.

    Returns
    -------
    (m,) float64, dimensionless, in [0, 1] (a float for a single (3,) point)
    """
    poly, poly_normal, _ = _check_polygon(polygon, "polygon")
    p = np.asarray(points, dtype=np.float64)
    n = np.asarray(normals, dtype=np.float64)
    single = p.ndim == 1
    p, n = np.atleast_2d(p), np.atleast_2d(n)
    p, n = np.broadcast_arrays(p, n)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points and normals must be (m, 3), got {p.shape}")
    n = n / np.linalg.norm(n, axis=1, keepdims=True)

    out = _point_to_polygon(p, n, poly, poly_normal, two_sided)
    return float(out[0]) if single else out


def _point_to_polygon(p, n, poly, poly_normal, two_sided: bool) -> np.ndarray:
    """`point_to_polygon` without input checks: p, n (m, 3), unit n; poly (k, 3) -> (m,)."""
    out = np.empty(p.shape[0])
    for start in range(0, p.shape[0], _POINT_BATCH):
        s = slice(start, start + _POINT_BATCH)
        out[s] = _contour_sum(p[s], n[s], poly)  # signed, > 0 seen from the front
    facing = (p - poly[0]) @ poly_normal
    if two_sided:
        out = np.where(facing != 0, np.abs(out), 0.0)  # a point in the polygon's plane gets 0
    else:
        out = np.where(facing > 0, np.maximum(out, 0.0), 0.0)
    return np.minimum(out, 1.0)


def contour_terms(ra: np.ndarray, rb: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Lambert's contour formula, edge by edge: ``beta (n . g)`` for edges from ``ra`` to ``rb``
    (..., 3), the edges' ends relative to the receiving point, ``beta`` the angle the edge
    subtends there, ``g = ra x rb / |ra x rb|`` the unit normal of the plane through the point
    and the edge, ``normals`` (..., 3) the point's unit normal (broadcast against the edges).
    Returns (...,) float64, 0 for an edge in line with the point. The form factor of a polygon
    is ``-1/(2 pi)`` times the sum over its edges, counter-clockwise about its front normal
    (positive seen from the front). The law's one copy is `radiosity.formfactors.lambert`'s edge
    term: `point_to_polygon` (by `lambert.contour_sums`), the hierarchy's links and the mirror
    images' clipped windows (`radiosity.transport.image_emitters`, through this function) sum it."""
    from radiosity.formfactors.lambert import edge_terms

    ra, rb, normals = np.broadcast_arrays(np.asarray(ra, np.float64), np.asarray(rb, np.float64),
                                          np.asarray(normals, np.float64))
    shape = ra.shape[:-1]
    out = np.empty(int(np.prod(shape, dtype=np.int64)))
    edge_terms(np.ascontiguousarray(ra.reshape(-1, 3)), np.ascontiguousarray(rb.reshape(-1, 3)),
               np.ascontiguousarray(normals.reshape(-1, 3)), out)
    return out.reshape(shape)


def _contour_sum(p: np.ndarray, n: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Lambert's contour sum over the polygon clipped above each point's tangent plane.

    p, n : (m, 3) points and unit normals; poly : (k, 3). Returns (m,) ``-1/(2 pi) sum beta n.g``,
    positive when the polygon's counter-clockwise side faces the point
    (`radiosity.formfactors.lambert`, the one compiled copy of the law).
    """
    from radiosity.formfactors.lambert import contour_sums

    return contour_sums(np.ascontiguousarray(p, dtype=np.float64), np.ascontiguousarray(n, dtype=np.float64),
                        np.ascontiguousarray(poly, dtype=np.float64))


# ---------------------------------------------------------------------------------------------
# Polygon to polygon


def _collapsed_gauss(order: int) -> tuple[np.ndarray, np.ndarray]:
    """Collapsed (Duffy) tensor Gauss-Legendre rule on the unit triangle (0,0), (1,0), (0,1).

    Returns barycentric-style coordinates (q, 2) as (xi, eta) and weights (q,) summing to 1
    (the rule integrates the mean over the triangle; multiply by the area).
    """
    x, w = np.polynomial.legendre.leggauss(order)
    x, w = 0.5 * (x + 1.0), 0.5 * w  # on [0, 1]
    xi = np.repeat(x, order)
    eta = np.tile(x, order) * (1.0 - xi)
    weight = np.repeat(w, order) * np.tile(w, order) * (1.0 - xi) * 2.0
    return np.stack([xi, eta], axis=1), weight


def _triangle_means(tris: np.ndarray, rule, receiver: np.ndarray, receiver_normal: np.ndarray,
                    normal: np.ndarray) -> np.ndarray:
    """Mean of `point_to_polygon` over each triangle (t, 3, 3) -> (t,), by the quadrature rule."""
    (pts, weight) = rule
    v0 = tris[:, 0][:, None, :]
    e1 = (tris[:, 1] - tris[:, 0])[:, None, :]
    e2 = (tris[:, 2] - tris[:, 0])[:, None, :]
    x = (v0 + pts[None, :, 0:1] * e1 + pts[None, :, 1:2] * e2).reshape(-1, 3)  # (t * q, 3)
    f = _point_to_polygon(x, np.broadcast_to(normal, x.shape), receiver, receiver_normal, False)
    return f.reshape(tris.shape[0], -1) @ weight


def _split4(tris: np.ndarray) -> np.ndarray:
    """Midpoint subdivision (t, 3, 3) -> (t, 4, 3, 3), orientation kept."""
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    ab, bc, ca = 0.5 * (a + b), 0.5 * (b + c), 0.5 * (c + a)
    return np.stack([np.stack([a, ab, ca], 1), np.stack([ab, b, bc], 1),
                     np.stack([ca, bc, c], 1), np.stack([bc, ca, ab], 1)], axis=1)


def polygon_to_polygon(p1, p2, *, order: int = 5, rtol: float = QUADRATURE_RTOL) -> float:
    """Form factor F12 from polygon 1 to polygon 2, without occlusion.

    ``F12 = 1/A1 * integral over A1 of point_to_polygon(x, n1, p2) dA``, by a collapsed tensor
    Gauss-Legendre rule (``order**2`` points per triangle) on the triangles of polygon 1, globally
    adaptive: every leaf triangle carries its integral by the rule on its four midpoint children
    and, as its error estimate, the change from the rule on itself; the leaves with the largest
    changes are split until the changes sum to less than ``rtol`` of the total. Polygon 2 is first
    clipped to the half-space above polygon 1's plane and polygon 1 to the half-space in front of
    polygon 2's plane (nothing else sees or is seen), which leaves an integrand that is smooth
    inside polygon 1, with a log-singular derivative at an edge the polygons share; the splitting
    resolves that.

    Parameters
    ----------
    p1, p2 : (k, 3) float64, metres, planar, counter-clockwise about their front normals
    order : int >= 1, Gauss-Legendre points per direction on each triangle
    rtol : float, relative accuracy target (the summed change under refinement)

    Returns
    -------
    float, dimensionless, in [0, 1]
    """
    poly1, n1, area1 = _check_polygon(p1, "p1")
    poly2, n2, _ = _check_polygon(p2, "p2")
    # quick exits: polygon 2 entirely behind polygon 1, or polygon 1 entirely behind polygon 2
    if np.all((poly2 - poly1[0]) @ n1 <= 0) or np.all((poly1 - poly2[0]) @ n2 <= 0):
        return 0.0

    # Only the part of polygon 2 above polygon 1's plane is seen, and only the part of polygon 1
    # in front of polygon 2's plane sees it: clip both first, so the integrand has no kinks
    # inside the integration domain (polygon 1 is clipped triangle by triangle, which keeps every
    # piece convex).
    seen = clip_polygon(poly2, (poly2 - poly1[0]) @ n1)
    pieces = []
    for tri in triangulate_polygon(poly1, n1):
        part = clip_polygon(tri, (tri - poly2[0]) @ n2)
        pieces += [(part[0], part[a], part[a + 1]) for a in range(1, part.shape[0] - 1)]
    if seen.shape[0] < 3 or not pieces:
        return 0.0
    leaves = np.array(pieces)
    leaves = leaves[0.5 * np.linalg.norm(np.cross(leaves[:, 1] - leaves[:, 0],
                                                  leaves[:, 2] - leaves[:, 0]), axis=1) > 0]
    if leaves.shape[0] == 0:
        return 0.0
    rule = _collapsed_gauss(int(order))

    def integrals(tris):
        """Triangles (t, 3, 3) -> their integrals (t,) m2 by the rule on their four children,
        the changes (t,) m2 from the rule on the triangles themselves, and the children
        (t, 4, 3, 3)."""
        area = 0.5 * np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]),
                                    axis=1)
        kids = _split4(tris)
        both = np.concatenate([tris, kids.reshape(-1, 3, 3)])
        means = _triangle_means(both, rule, seen, n2, n1)
        coarse = area * means[:len(tris)]
        fine = (0.25 * area[:, None] * means[len(tris):].reshape(-1, 4)).sum(axis=1)
        return fine, np.abs(fine - coarse), kids

    value, error, kids = integrals(leaves)  # per leaf: m2, m2, children
    for _ in range(QUADRATURE_MAX_ROUNDS):
        target = rtol * abs(value.sum()) + QUADRATURE_ATOL * area1
        if error.sum() <= target or value.size >= QUADRATURE_MAX_LEAVES:
            break
        # split the fewest leaves that carry enough of the error to meet the target
        order_err = np.argsort(error)[::-1]
        need = np.searchsorted(np.cumsum(error[order_err]), error.sum() - target) + 1
        split = np.zeros(value.size, dtype=bool)
        split[order_err[:need]] = True
        new_value, new_error, new_kids = integrals(kids[split].reshape(-1, 3, 3))
        value = np.concatenate([value[~split], new_value])
        error = np.concatenate([error[~split], new_error])
        kids = np.concatenate([kids[~split], new_kids])
    return float(min(max(value.sum() / area1, 0.0), 1.0))


# ---------------------------------------------------------------------------------------------
# Howell's catalogue (J. R. Howell, A Catalog of Radiation Heat Transfer Configuration Factors)


def parallel_rectangles(a, b, c):
    """Between two identical, directly opposed, parallel rectangles (Howell C-11).

    Parameters
    ----------
    a, b : float or array, metres, the rectangles' sides
    c : float or array, metres, the distance between their planes

    Returns
    -------
    float or array, F12 = F21
    """
    x = np.asarray(a, dtype=np.float64) / c
    y = np.asarray(b, dtype=np.float64) / c
    x2, y2 = x * x, y * y
    sx, sy = np.sqrt(1.0 + x2), np.sqrt(1.0 + y2)
    f = (0.5 * np.log((1.0 + x2) * (1.0 + y2) / (1.0 + x2 + y2))
         + x * sy * np.arctan(x / sy) + y * sx * np.arctan(y / sx)
         - x * np.arctan(x) - y * np.arctan(y))
    return _out(2.0 / (math.pi * x * y) * f)


def perpendicular_rectangles(l, w, h):
    """From one rectangle to another sharing its edge of length ``l``, at 90 degrees (Howell C-14).

    Parameters
    ----------
    l : float or array, metres, the common edge
    w : float or array, metres, the width of rectangle 1 (the one the factor is from)
    h : float or array, metres, the width of rectangle 2

    Returns
    -------
    float or array, F12 (and ``F21 = F12 * w / h``)
    """
    W = np.asarray(w, dtype=np.float64) / l
    H = np.asarray(h, dtype=np.float64) / l
    W2, H2 = W * W, H * H
    s = np.sqrt(W2 + H2)
    log_term = (np.log((1.0 + W2) * (1.0 + H2) / (1.0 + W2 + H2))
                + W2 * np.log(W2 * (1.0 + W2 + H2) / ((1.0 + W2) * (W2 + H2)))
                + H2 * np.log(H2 * (1.0 + W2 + H2) / ((1.0 + H2) * (W2 + H2))))
    f = W * np.arctan(1.0 / W) + H * np.arctan(1.0 / H) - s * np.arctan(1.0 / s) + 0.25 * log_term
    return _out(f / (math.pi * W))


def point_to_parallel_rectangle(a, b, c):
    """From a differential area to a parallel a x b rectangle, its normal through a corner.

    Howell's catalogue, section B (plane element to a plane parallel rectangle, the element's
    normal passing through a corner of the rectangle)::

        F = 1/(2 pi) [X / sqrt(1+X^2) atan(Y / sqrt(1+X^2)) + Y / sqrt(1+Y^2) atan(X / sqrt(1+Y^2))]

    with ``X = a / c``, ``Y = b / c``.

    Parameters
    ----------
    a, b : float or array, metres, the rectangle's sides
    c : float or array, metres, the distance from the element to the rectangle's plane

    Returns
    -------
    float or array
    """
    x = np.asarray(a, dtype=np.float64) / c
    y = np.asarray(b, dtype=np.float64) / c
    sx, sy = np.sqrt(1.0 + x * x), np.sqrt(1.0 + y * y)
    return _out((x / sx * np.arctan(y / sx) + y / sy * np.arctan(x / sy)) / (2.0 * math.pi))


def _out(value: np.ndarray):
    """A Python float for a 0-d result, the array otherwise."""
    return float(value) if np.ndim(value) == 0 else value
