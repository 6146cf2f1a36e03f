"""Visibility of links: a few Embree shadow rays between stratified sample points of the nodes.

Link t casts SAMPLES rays, from r's sample point i to s's sample point (i + t) mod SAMPLES (a
different pairing per link, so neighbouring links do not share their blind spots); a link that
carries much of the threshold and whose rays all agree is cast again with every pair of sample
points (SAMPLES^2 rays: a shadow's edge that four rays missed, `radiosity.transport.hierarchy.
refine`). Each ray is
weighted by the kernel of its pair (cos_r cos_s / d^2; a cluster end counts 1) and the link's
visibility is the weighted fraction that arrives: 1 where nothing is in the way, the product of
the panes' Fresnel transmittances along rays through clear glass
(`radiosity.transport.specular.transmission`), 0 behind an opaque surface.

Ends are lifted off their surface by the surface offset along their normal. A cluster's members
face many ways: its end of a ray is a sample point whose member faces the other end (a ray from
a member's back would be stopped by the member itself).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from radiosity.transport.hierarchy.tree import CLUSTER, SAMPLES

#: links traced per batch (SAMPLES rays each)
BATCH_LINKS = 1 << 18


@njit(cache=True, nogil=True)
def _facing_point(node, i, tx, ty, tz, points, point_normal):  # pragma: no cover - compiled
    """The first of a cluster's sample points, from i on, whose member faces the target
    (a ray from a member's back would be stopped by the member itself); i if none does."""
    for k in range(SAMPLES):
        j = (i + k) % SAMPLES
        if ((tx - points[node, j, 0]) * point_normal[node, j, 0] + (ty - points[node, j, 1]) * point_normal[node, j, 1]
                + (tz - points[node, j, 2]) * point_normal[node, j, 2]) > 0.0:
            return j
    return i


@njit(cache=True, parallel=True)
def link_rays(rs, ss, kind, normal, points, point_normal, s_normal, s_points, s_point_normal, offset, n_rays,
              origins, dirs, tmax, weight):  # pragma: no cover
    """Fill the n_rays rays of each link (rs[t], ss[t]) (SAMPLES: point i to point (i + t) mod
    SAMPLES; SAMPLES^2: every pair): origins, unit dirs (m * n_rays, 3), tmax (m * n_rays,) m
    and kernel weights (m * n_rays,). A cluster's end is the first of its sample points, from
    the paired one on, whose member faces the other end. The source's geometry is its own
    (s_normal, s_points, s_point_normal), the receiver's for straight links, its image in a
    reflector for links by way of one."""
    for t in prange(len(rs)):
        r, s = rs[t], ss[t]
        for k in range(n_rays):
            i0 = k % SAMPLES
            j = (i0 + t) % SAMPLES if n_rays == SAMPLES else k // SAMPLES
            i = i0
            if kind[r] == CLUSTER:
                i = _facing_point(r, i0, s_points[s, j, 0], s_points[s, j, 1], s_points[s, j, 2], points, point_normal)
            if kind[s] == CLUSTER:
                j = _facing_point(s, j, points[r, i, 0], points[r, i, 1], points[r, i, 2], s_points, s_point_normal)
            q = t * n_rays + k
            vx = s_points[s, j, 0] - points[r, i, 0]
            vy = s_points[s, j, 1] - points[r, i, 1]
            vz = s_points[s, j, 2] - points[r, i, 2]
            d = math.sqrt(vx * vx + vy * vy + vz * vz)
            if d <= 0.0:
                d = 1e-30
            wx, wy, wz = vx / d, vy / d, vz / d
            w = 1.0
            if kind[r] != CLUSTER:
                ox, oy, oz = normal[r, 0], normal[r, 1], normal[r, 2]
                w *= max(wx * ox + wy * oy + wz * oz, 0.0)
            else:
                ox, oy, oz = point_normal[r, i, 0], point_normal[r, i, 1], point_normal[r, i, 2]
                if wx * ox + wy * oy + wz * oz <= 0.0:
                    ox, oy, oz = wx, wy, wz
            if kind[s] != CLUSTER:
                tx, ty, tz = s_normal[s, 0], s_normal[s, 1], s_normal[s, 2]
                w *= max(-(wx * tx + wy * ty + wz * tz), 0.0)
            else:
                tx, ty, tz = s_point_normal[s, j, 0], s_point_normal[s, j, 1], s_point_normal[s, j, 2]
                if wx * tx + wy * ty + wz * tz >= 0.0:
                    tx, ty, tz = -wx, -wy, -wz
            ax = points[r, i, 0] + offset * ox
            ay = points[r, i, 1] + offset * oy
            az = points[r, i, 2] + offset * oz
            bx = s_points[s, j, 0] + offset * tx
            by = s_points[s, j, 1] + offset * ty
            bz = s_points[s, j, 2] + offset * tz
            ux, uy, uz = bx - ax, by - ay, bz - az
            length = math.sqrt(ux * ux + uy * uy + uz * uz)
            if length <= 0.0:
                ux, uy, uz, length = wx, wy, wz, 0.0
            else:
                ux, uy, uz = ux / length, uy / length, uz / length
            origins[q, 0], origins[q, 1], origins[q, 2] = ax, ay, az
            dirs[q, 0], dirs[q, 1], dirs[q, 2] = ux, uy, uz
            tmax[q] = max(length * (1.0 - 1e-6), 0.0)
            weight[q] = w / (d * d)


@njit(cache=True)
def weighted_fraction(passed, weight, m, n_rays):  # pragma: no cover - compiled
    """(m,) the kernel-weighted fraction of each link's n_rays rays that arrive (plain mean
    where every weight is 0)."""
    out = np.empty(m)
    for t in range(m):
        sw = 0.0
        sp = 0.0
        plain = 0.0
        for i in range(t * n_rays, (t + 1) * n_rays):
            sw += weight[i]
            sp += weight[i] * passed[i]
            plain += passed[i]
        out[t] = sp / sw if sw > 0.0 else plain / n_rays
    return out


class Visibility:
    """Casts links' shadow rays on an Embree scene of the mesh's patches.

    engine : raytrace.intersect.Intersector; offset : m, the surface offset; panes : None, or
    (tri_patch (nt,), patch_normal (np, 3), SpecularPatches) when clear panes let light through.
    """

    def __init__(self, tree, engine, offset: float, panes=None):
        self.tree, self.engine, self.offset, self.panes = tree, engine, float(offset), panes
        self.rays = 0

    def __call__(self, rs: np.ndarray, ss: np.ndarray, *, dense: bool = False) -> np.ndarray:
        """(m,) visibility in [0, 1] of links (rs, ss): SAMPLES rays each, or SAMPLES^2 (every
        pair of sample points) where ``dense``."""
        n_rays = SAMPLES * SAMPLES if dense else SAMPLES
        out = np.empty(len(rs))
        t = self.tree
        per = max(1, BATCH_LINKS * SAMPLES // n_rays)
        for a in range(0, len(rs), per):
            r, s = rs[a:a + per], ss[a:a + per]
            m = len(r)
            o = np.empty((m * n_rays, 3))
            d = np.empty((m * n_rays, 3))
            tmax = np.empty(m * n_rays)
            w = np.empty(m * n_rays)
            link_rays(r, s, t.kind, t.normal, t.points, t.point_normal, t.normal, t.points, t.point_normal,
                      self.offset, n_rays, o, d, tmax, w)
            passed = self.passed(o, d, tmax)
            out[a:a + m] = weighted_fraction(passed, w, m, n_rays)
            self.rays += m * n_rays
        return out

    def passed(self, origins, dirs, tmax) -> np.ndarray:
        """(k,) float64 fraction of each segment's light that arrives."""
        if self.panes is None:
            return (~self.engine.occluded(origins, dirs, tmax)).astype(np.float64)
        from radiosity.transport.specular import transmission

        tri_patch, patch_normal, spec = self.panes
        return transmission(self.engine, tri_patch, patch_normal, spec, origins, dirs, tmax, self.offset)
