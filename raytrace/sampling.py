"""Sample generators for the ray engine: directions, tangent frames, points on surfaces.

Every function maps given uniform numbers (or a given `numpy.random.Generator`) to samples, so
the caller controls the random stream and the stratification. The per-sample kernels with
branches (`cosine_hemisphere`, and `cosine_direction`, its law for one sample, for compiled
callers) are compiled with numba; `frame_from_normal` is the tangent frame
of `raytrace.optics.frame`, re-exported here; the linear maps
(`sample_triangle`, `sample_parallelogram`) are single numpy expressions and broadcast.
`mis_weight` is the one heuristic that combines two strategies sampling the same light
(multiple importance sampling: the renderer's shadow rays with its gather and cosine rays, the
medium's light samples with its phase-sampled rays).

Shapes: m samples; vectors are (m, 3) float64. Points are in metres, directions are unit vectors.
"""

from __future__ import annotations

import numba
import numpy as np

from raytrace.optics.frame import frame_from_normal  # noqa: F401  (the one frame law, re-exported)


@numba.njit(cache=True, nogil=True)
def disk_point(u1, u2):  # pragma: no cover - compiled
    """Shirley-Chiu concentric map of one point of [0, 1)^2 onto the unit disk (area
    preserving, and it keeps stratification): (x, y) with x^2 + y^2 <= 1."""
    a = 2.0 * u1 - 1.0
    b = 2.0 * u2 - 1.0
    if a == 0.0 and b == 0.0:
        return 0.0, 0.0
    if abs(a) > abs(b):
        r = a
        phi = 0.25 * np.pi * (b / a)
    else:
        r = b
        phi = 0.5 * np.pi - 0.25 * np.pi * (a / b)
    return r * np.cos(phi), r * np.sin(phi)


def concentric_disk(u: np.ndarray) -> np.ndarray:
    """Shirley-Chiu concentric map of the unit square onto the unit disk (`disk_point`).

    u : (m, 2) float64 in [0, 1)^2. Returns (m, 2) float64 points with x^2 + y^2 <= 1.
    """
    u = np.ascontiguousarray(u, dtype=np.float64)
    out = np.empty((len(u), 2))
    _disk_many(u, out)
    return out


@numba.njit(cache=True, nogil=True)
def _disk_many(u, out):  # pragma: no cover - compiled
    for i in range(u.shape[0]):
        out[i, 0], out[i, 1] = disk_point(u[i, 0], u[i, 1])


@numba.njit(cache=True, nogil=True)
def cosine_direction(u1, u2):  # pragma: no cover - compiled
    """One cosine-weighted direction (x, y, z) on the upper hemisphere from one point of
    [0, 1)^2 (`cosine_hemisphere`'s law, for compiled callers)."""
    x, y = disk_point(u1, u2)
    # Malley: lift the disk point onto the hemisphere
    return x, y, np.sqrt(max(0.0, 1.0 - x * x - y * y))


@numba.njit(cache=True, fastmath=False)
def _cosine_hemisphere_kernel(u1, u2, out):  # pragma: no cover - compiled
    for i in range(u1.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = cosine_direction(u1[i], u2[i])


def cosine_hemisphere(u1, u2) -> np.ndarray:
    """Cosine-weighted directions on the upper hemisphere (local frame, z up), Malley's method.

    A uniform point on the unit disk (Shirley-Chiu concentric map, which keeps stratification)
    is lifted to the hemisphere; the density is ``pdf(w) = cos(theta) / pi`` per steradian.

    Parameters
    ----------
    u1, u2 : (m,) float64, uniform numbers in [0, 1)

    Returns
    -------
    (m, 3) float64, unit directions with z >= 0
    """
    a = np.ascontiguousarray(np.ravel(u1), dtype=np.float64)
    b = np.ascontiguousarray(np.ravel(u2), dtype=np.float64)
    if a.shape != b.shape:
        raise ValueError(f"u1 and u2 must have the same length, got {a.shape} and {b.shape}")
    out = np.empty((a.shape[0], 3))
    _cosine_hemisphere_kernel(a, b, out)
    return out


def stratified_2d(n_x: int, n_y: int, rng: np.random.Generator) -> np.ndarray:
    """Jittered samples: one uniform point in each cell of an ``n_x`` by ``n_y`` grid.

    Parameters
    ----------
    n_x, n_y : int >= 1, strata along the first and second coordinate
    rng : numpy.random.Generator

    Returns
    -------
    (n_x * n_y, 2) float64 in [0, 1)^2; row ``i * n_y + j`` lies in cell (i, j)
    """
    if n_x < 1 or n_y < 1:
        raise ValueError(f"need at least one stratum per axis, got {n_x} x {n_y}")
    i, j = np.meshgrid(np.arange(n_x), np.arange(n_y), indexing="ij")
    jitter = rng.random((n_x * n_y, 2))
    s = np.empty((n_x * n_y, 2))
    s[:, 0] = (i.ravel() + jitter[:, 0]) / n_x
    s[:, 1] = (j.ravel() + jitter[:, 1]) / n_y
    # (i + u) / n can round up to exactly 1.0 for u just below 1; keep the half-open interval
    np.minimum(s, np.nextafter(1.0, 0.0), out=s)
    return s


def sample_triangle(v0, v1, v2, u1, u2) -> np.ndarray:
    """Uniform points on triangles (square-root parametrisation).

    ``p = (1 - sqrt(u1)) v0 + sqrt(u1) (1 - u2) v1 + sqrt(u1) u2 v2``.

    Parameters
    ----------
    v0, v1, v2 : (m, 3) or (3,) float64, metres, triangle vertices (broadcast)
    u1, u2 : (m,) float64, uniform numbers in [0, 1)

    Returns
    -------
    (m, 3) float64, metres
    """
    s = np.sqrt(np.asarray(u1, dtype=np.float64))[:, None]
    w = np.asarray(u2, dtype=np.float64)[:, None]
    v0 = np.asarray(v0, dtype=np.float64)
    return v0 + s * ((1.0 - w) * (np.asarray(v1, dtype=np.float64) - v0)
                     + w * (np.asarray(v2, dtype=np.float64) - v0))


def sample_parallelogram(o, a, b, u1, u2) -> np.ndarray:
    """Uniform points ``o + u1 a + u2 b`` on parallelograms.

    Parameters
    ----------
    o : (m, 3) or (3,) float64, metres, a corner
    a, b : (m, 3) or (3,) float64, metres, the edge vectors from that corner
    u1, u2 : (m,) float64, uniform numbers in [0, 1)

    Returns
    -------
    (m, 3) float64, metres
    """
    return (np.asarray(o, dtype=np.float64)
            + np.asarray(u1, dtype=np.float64)[:, None] * np.asarray(a, dtype=np.float64)
            + np.asarray(u2, dtype=np.float64)[:, None] * np.asarray(b, dtype=np.float64))


#: the heuristic of `mis_weight`: "power" (exponent 2; Veach 1997, pbrt's and Mitsuba's path
#: tracers) or "balance"
MIS_HEURISTIC = "power"


def mis_weight(n_f, pdf_f, n_g, pdf_g, heuristic: str | None = None) -> np.ndarray:
    """Multiple importance sampling (Veach and Guibas 1995): the weight of a sample drawn by
    strategy f, where strategy f takes ``n_f`` samples of density ``pdf_f`` and strategy g
    ``n_g`` of density ``pdf_g`` (both per steradian, at the sample's direction).

    balance: n_f p_f / (n_f p_f + n_g p_g); power: (n_f p_f)^2 / ((n_f p_f)^2 + (n_g p_g)^2).
    The weights of the two strategies sum to 1 wherever either density is positive, so
    ``sum over strategies of 1/n_i sum_j w_i f / p_i`` is unbiased; either bounds a term where
    the other strategy's density is large (f / p_f w_f <= f / (n_g p_g) for the balance
    heuristic). A density of 0 (f cannot draw the direction) gives f weight 0, and g weight 1.

    pdf_f, pdf_g : (m,) float64 1/sr (or broadcastable); n_f, n_g : sample counts;
    heuristic : "power" | "balance" | None (`MIS_HEURISTIC`)
    Returns (m,) float64 in [0, 1].
    """
    heuristic = MIS_HEURISTIC if heuristic is None else heuristic
    a = float(n_f) * np.asarray(pdf_f, dtype=np.float64)
    b = float(n_g) * np.asarray(pdf_g, dtype=np.float64)
    if heuristic == "balance":
        num, den = a, a + b
    elif heuristic == "power":
        num, den = a * a, a * a + b * b
    else:
        raise ValueError(f"heuristic must be 'power' or 'balance', got {heuristic!r}")
    return np.where(a > 0, num / np.where(den > 0, den, 1.0), 0.0)
