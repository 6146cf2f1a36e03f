"""Spherical triangles: the solid angle a triangle subtends at a point, and Arvo's map of the unit
square onto a spherical triangle. One copy of each law for every pass that needs them (the
renderer's emitter sampling, the sky through the openings, pixel solid angles, winding numbers).

- Solid angle (Van Oosterom and Strackee 1983): for corner vectors a, b, c from the point, of
  lengths la, lb, lc, the signed solid angle is

      Omega = 2 atan2(a . (b x c), la lb lc + (a . b) lc + (b . c) la + (c . a) lb),

  positive where the corners run counter-clockwise seen from the point. The law is written once,
  as a plain function of the nine coordinates and three lengths (`_solid_angle_law`), and both
  twins are made from that one source: numba compiles it for the kernels (`solid_angle_of`,
  `unit_solid_angle`) and numpy evaluates the same function on arrays (`solid_angles`), so the
  two give the same bits for the same numbers.
- Arvo's area-preserving map (Arvo 1995, "Stratified sampling of spherical triangles", in the
  robust form of pbrt-v4's SampleSphericalTriangle): `triangle_setup` holds the per-triangle
  constants (the angle at a, the angle sum, the side a-b, the tangent at a toward c),
  `triangle_map` takes (u0, u1) in the unit square to a unit direction, u0 sweeping the area of
  the sub-triangle a b c' from nothing to the whole, u1 running along the arc from b to c'; a
  uniform (u0, u1) gives a direction uniform in solid angle. `spherical_triangle_sample` is the
  same map for a triangle seen from a point (with the degenerate cases answered).

Vectors in the compiled kernels are 3-tuples (no allocation in the loops): `dot3`, `cross3`,
`sub3`, `add3`, `scale3`, `unit3` are their helpers; units: metres and steradians.
"""

from __future__ import annotations

import math

import numba
import numpy as np


def _solid_angle_law(ax, ay, az, bx, by, bz, cx, cy, cz, la, lb, lc):
    """The signed solid angle (sr) of the triangle with corner vectors a, b, c of lengths la,
    lb, lc (module doc). Scalars (compiled) or arrays (numpy): the one source of both twins."""
    det = ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx)
    den = (la * lb * lc + (ax * bx + ay * by + az * bz) * lc + (bx * cx + by * cy + bz * cz) * la
           + (cx * ax + cy * ay + cz * az) * lb)
    return 2.0 * np.arctan2(det, den)


#: the compiled twin of `_solid_angle_law`
_solid_angle_nb = numba.njit(cache=True, nogil=True, inline="always")(_solid_angle_law)


@numba.njit(cache=True, nogil=True, inline="always")
def dot3(a, b):  # pragma: no cover - compiled
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@numba.njit(cache=True, nogil=True, inline="always")
def cross3(a, b):  # pragma: no cover - compiled
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@numba.njit(cache=True, nogil=True, inline="always")
def sub3(a, b):  # pragma: no cover - compiled
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@numba.njit(cache=True, nogil=True, inline="always")
def add3(a, b):  # pragma: no cover - compiled
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@numba.njit(cache=True, nogil=True, inline="always")
def scale3(f, a):  # pragma: no cover - compiled
    return (f * a[0], f * a[1], f * a[2])


@numba.njit(cache=True, nogil=True, inline="always")
def unit3(a):  # pragma: no cover - compiled
    return scale3(1.0 / math.sqrt(dot3(a, a)), a)


@numba.njit(cache=True, nogil=True, inline="always")
def solid_angle_of(a, b, c):  # pragma: no cover - compiled
    """Signed solid angle (sr) of the triangle with corner vectors a, b, c (3-tuples, any
    lengths) from the point they start at."""
    return _solid_angle_nb(a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2],
                           math.sqrt(dot3(a, a)), math.sqrt(dot3(b, b)), math.sqrt(dot3(c, c)))


@numba.njit(cache=True, nogil=True, inline="always")
def unit_solid_angle(a, b, c):  # pragma: no cover - compiled
    """Signed solid angle (sr) of the spherical triangle of unit vectors a, b, c (3-tuples)."""
    return _solid_angle_nb(a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2], 1.0, 1.0, 1.0)


def solid_angles(a, b, c, *, unit: bool = False) -> np.ndarray:
    """Signed solid angles (...,) sr of triangles with corner vectors a, b, c (..., 3) (the
    numpy twin of the compiled law); ``unit``: the vectors are unit (their lengths taken as 1)."""
    a, b, c = (np.asarray(x, dtype=np.float64) for x in (a, b, c))
    if unit:
        la = lb = lc = 1.0
    else:
        la, lb, lc = (np.sqrt(np.einsum("...i,...i", x, x)) for x in (a, b, c))
    return _solid_angle_law(a[..., 0], a[..., 1], a[..., 2], b[..., 0], b[..., 1], b[..., 2],
                            c[..., 0], c[..., 1], c[..., 2], la, lb, lc)


@numba.njit(cache=True, nogil=True, inline="always")
def angle_between(u, v):  # pragma: no cover - compiled
    """The angle between unit vectors u, v, accurate when they are nearly parallel or nearly
    opposite."""
    if dot3(u, v) < 0.0:
        d = add3(u, v)
        return math.pi - 2.0 * math.asin(min(1.0, math.sqrt(dot3(d, d)) / 2.0))
    d = sub3(v, u)
    return 2.0 * math.asin(min(1.0, math.sqrt(dot3(d, d)) / 2.0))


@numba.njit(cache=True, nogil=True, inline="always")
def triangle_setup(a, b, c):  # pragma: no cover - compiled
    """The per-triangle constants of Arvo's map for unit vectors a, b, c: (alpha, cos alpha,
    sin alpha, the angle sum alpha + beta + gamma (the solid angle is that minus pi), cos of the
    side a-b, the unit tangent at a toward c)."""
    n_ab = unit3(cross3(a, b))
    n_bc = unit3(cross3(b, c))
    n_ca = unit3(cross3(c, a))
    alpha = angle_between(n_ab, scale3(-1.0, n_ca))
    beta = angle_between(n_bc, scale3(-1.0, n_ab))
    gamma = angle_between(n_ca, scale3(-1.0, n_bc))
    return (alpha, math.cos(alpha), math.sin(alpha), alpha + beta + gamma, dot3(a, b),
            unit3(sub3(c, scale3(dot3(c, a), a))))


@numba.njit(cache=True, nogil=True, inline="always")
def triangle_map(a, b, setup, u0, u1):  # pragma: no cover - compiled
    """Arvo's map of (u0, u1) in [0, 1)^2 into the triangle set up by `triangle_setup`: a unit
    direction (3-tuple)."""
    alpha, cos_a, sin_a, a_pi, cos_c, t_ac = setup
    ap_pi = math.pi + u0 * (a_pi - math.pi)
    s_ap, c_ap = math.sin(ap_pi), math.cos(ap_pi)
    sin_phi = s_ap * cos_a - c_ap * sin_a
    cos_phi = c_ap * cos_a + s_ap * sin_a
    k1 = cos_phi + cos_a
    k2 = sin_phi - sin_a * cos_c
    den = (k2 * sin_phi + k1 * cos_phi) * sin_a
    cos_bp = (k2 + (k2 * cos_phi - k1 * sin_phi) * cos_a) / den if den != 0.0 else 1.0
    cos_bp = min(1.0, max(-1.0, cos_bp))
    sin_bp = math.sqrt(max(0.0, 1.0 - cos_bp * cos_bp))
    cp = add3(scale3(cos_bp, a), scale3(sin_bp, t_ac))
    cos_t = 1.0 - u1 * (1.0 - dot3(cp, b))
    sin_t = math.sqrt(max(0.0, 1.0 - cos_t * cos_t))
    g = sub3(cp, scale3(dot3(cp, b), b))
    lg = math.sqrt(dot3(g, g))
    if lg == 0.0:
        return b
    return unit3(add3(scale3(cos_t, b), scale3(sin_t / lg, g)))


@numba.njit(cache=True, nogil=True)
def spherical_triangle_sample(o, v0, v1, v2, u0, u1):  # pragma: no cover - compiled
    """A direction uniform in the solid angle the triangle (v0, v1, v2) subtends at o (3-tuples):
    (unit direction, solid angle sr); the solid angle is 0 (and the direction zero) where the
    triangle is degenerate as seen from o."""
    zero = (0.0, 0.0, 0.0)
    d0, d1, d2 = sub3(v0, o), sub3(v1, o), sub3(v2, o)
    if dot3(d0, d0) == 0.0 or dot3(d1, d1) == 0.0 or dot3(d2, d2) == 0.0:
        return zero, 0.0
    a, b, c = unit3(d0), unit3(d1), unit3(d2)
    for e in (cross3(a, b), cross3(b, c), cross3(c, a)):
        if dot3(e, e) == 0.0:
            return zero, 0.0
    setup = triangle_setup(a, b, c)
    area = setup[3] - math.pi
    if not area > 0.0:
        return zero, 0.0
    return triangle_map(a, b, setup, u0, u1), area


@numba.njit(cache=True)
def _sample_many(a, b, c, u, out):  # pragma: no cover - compiled
    setup = triangle_setup(a, b, c)
    for i in range(u.shape[0]):
        w = triangle_map(a, b, setup, u[i, 0], u[i, 1])
        out[i, 0], out[i, 1], out[i, 2] = w[0], w[1], w[2]


def sample_spherical_triangle(a, b, c, u) -> np.ndarray:
    """Unit directions (n, 3) in the spherical triangle of unit vectors a, b, c (3,), uniform in
    solid angle for u (n, 2) uniform on the unit square (Arvo's map, module doc)."""
    t = [tuple(float(v) for v in q) for q in (a, b, c)]
    u = np.ascontiguousarray(np.atleast_2d(u), dtype=np.float64)
    out = np.empty((len(u), 3))
    _sample_many(t[0], t[1], t[2], u, out)
    return out
