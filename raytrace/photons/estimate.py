"""Density estimates from the k nearest photons (Jensen 1996, 2001).

Surface irradiance with a cone filter: photon p at distance d_p from the query point, inside
the radius r of the k-th nearest photon (or the maximum radius where fewer are found), weighs
``w_p = 1 - d_p / (c r)``; the estimate is

    E = sum_p w_p Phi_p / ((1 - 2 / (3 c)) pi r^2)            (lux, Phi in lm)

which is unbiased for a uniform photon density (the filter's mean over the disc is
1 - 2 / (3 c)). The reflected radiance of a diffuse surface is rho E / pi. Photons count only
where the surface they landed on faces the same way as the query's (normal . n >
`NORMAL_COS`) and they arrived on its front (direction . n < 0), so light on a wall does not
leak onto the floor in a corner or through a thin slab.

Volume (Jensen and Christensen 1998): the radiance scattered toward the eye per unit length,
sigma_s L_i = sum_p f(cos) Phi_p / (4/3 pi r^3), f the phase function (1/sr) at the angle between
the photon's direction of travel and the direction toward the eye.
"""

from __future__ import annotations

import numba
import numpy as np

#: Jensen's cone filter constant c >= 1 (1: the sharpest cone)
CONE_C = 1.0
#: a photon counts at a query point whose normal is within acos(NORMAL_COS) of its own
NORMAL_COS = 0.7


def volume_radiance(dist: np.ndarray, radius: np.ndarray, power: np.ndarray, phase: np.ndarray,
                    valid: np.ndarray) -> np.ndarray:
    """(m, 3) cd/m2 per metre: sigma_s L_i, the radiance scattered into the eye ray per unit
    length (the march multiplies by its step and the transmittance),
    sum_p f_p Phi_p / (4/3 pi r^3). dist (m, k) m, radius (m,) m, power (m, k, 3) lm,
    phase (m, k) 1/sr, valid (m, k) bool."""
    r = np.maximum(np.asarray(radius, dtype=np.float64), 1e-300)
    w = np.where(valid & np.isfinite(dist), phase, 0.0)
    return np.einsum("mk,mkc->mc", w, power) / (4.0 / 3.0 * np.pi * r ** 3)[:, None]


@numba.njit(cache=True, nogil=True)
def cone_irradiance(dist, idx, count, max_radius, qn, pnormal, pdir, ppower, c, out):  # pragma: no cover
    """The cone-filtered estimate above straight from a kd-tree answer: dist (m, k) m and idx (m, k)
    of the k nearest photons (idx = count where none), query normals qn (m, 3); photon normals,
    directions of travel and powers pnormal, pdir, ppower (count, 3); writes out (m, 3) lux.
    The radius is the k-th distance, or ``max_radius`` where fewer than k were found."""
    m, k = dist.shape
    norm0 = (1.0 - 2.0 / (3.0 * c)) * np.pi
    for q in range(m):
        r = dist[q, k - 1]
        if not r < np.inf:
            r = max_radius
        if r <= 0.0:
            r = 1e-300
        e0 = 0.0
        e1 = 0.0
        e2 = 0.0
        for j in range(k):
            i = idx[q, j]
            if i >= count:
                break
            cn = pnormal[i, 0] * qn[q, 0] + pnormal[i, 1] * qn[q, 1] + pnormal[i, 2] * qn[q, 2]
            if cn <= NORMAL_COS:
                continue
            cd = pdir[i, 0] * qn[q, 0] + pdir[i, 1] * qn[q, 1] + pdir[i, 2] * qn[q, 2]
            if cd >= 0.0:
                continue
            w = 1.0 - dist[q, j] / (c * r)
            if w <= 0.0:
                continue
            e0 += w * ppower[i, 0]
            e1 += w * ppower[i, 1]
            e2 += w * ppower[i, 2]
        a = norm0 * r * r
        out[q, 0] = e0 / a
        out[q, 1] = e1 / a
        out[q, 2] = e2 / a
