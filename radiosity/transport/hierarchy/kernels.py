"""The form factor of a link, the BF oracle and the splitting of links, compiled.

A link (r, s) lets receiver node r gather from source node s: r's irradiance (lux, per unit of
s's radiosity) is F_rs, the area average over r of the form factor to s. The estimate, from
r's SAMPLES points x_i (each standing for 1/SAMPLES of r's area):

- s a leaf (one element) or a planar node that covers a parallelogram (a block of a gridded
  polygon, `Tree.outline`): Lambert's exact point-to-polygon factor at each x_i
  (`radiosity.formfactors.lambert`; the polygon clipped to the half-space above x_i).
- s larger: each of s's SAMPLES points y_j stands for a disc of a_j = A_s / SAMPLES, and
  F(x -> disc) = a_j cos_x cos_y / (pi d^2 + a_j) (the disc approximation, finite at d -> 0);
  a cluster is one disc at its area-weighted centroid, of its projected area toward x (from
  its half-axis areas).
- r a cluster: six factors, one per half-axis channel (the cos taken about e_k), each at the
  centroid of the members that channel reaches (`Tree.channel_centroid`).

Visibility is not in these factors: `radiosity.transport.hierarchy.visibility` multiplies it in.

The receiver's geometry and the source's come as two tuples (`geometry`): the same tree's for
straight links, the tree's mirror image in a reflector's plane for the source of a link by way
of that mirror or pane (`radiosity.transport.hierarchy.specular`): the receiver sees the
source's image through the reflector's aperture.

Classification of a candidate link (`classify`):
- DROP: nothing flows (coplanar nodes of one polygon; one node wholly behind the other's plane;
  a factor of 0);
- SPLIT_R / SPLIT_S: refine by subdividing the receiver / the source: where one node contains the
  other (the root linked to itself at the start), where the two are closer than NEAR_FIELD times
  the sum of their bounding radii (the estimate above assumes separated nodes), or where the BF
  oracle's transported power B_s F_rs A_r exceeds the threshold (Hanrahan, Salzman and Aupperle
  1991); the larger node (by area) is split, a leaf never;
- FINAL: a link to keep (its visibility still to be cast).

The oracle, with b_s the largest radiosity among the source's leaves: b_s A_r times the largest
of the range of the factor over the receiver's sample points (refine the receiver where it
varies across it: its leaves inherit the average), the range over the source's points (its parts
send unequally: refine it; a bright spot in it would send with the average), and BF_SHARE F
(Hanrahan's BF, scaled). A second test is relative to the receiver (its threshold per receiver
node, `radiosity.transport.hierarchy.transport.receiver_thresholds`): the range of the source's
leaves' radiosity times A_r times the factor's range over the source's points, the most that
sending the source's mean can be off where the bright part of the source is the part the
receiver sees best (a wall lit at its top, seen by the ceiling panel beside it); above it the
source is split.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from radiosity.formfactors.lambert import contour_one
from radiosity.transport.hierarchy.tree import CLUSTER, LEAF, PLANAR, SAMPLES

DROP, FINAL, SPLIT_R, SPLIT_S = 0, 1, 2, 3
#: two nodes closer than this times the sum of their bounding radii (centre to centre) are split
#: until one side is a leaf: the sample estimate is for separated nodes
NEAR_FIELD = 1.5
#: a cluster is one disc at its centroid: it stands for its members only this far (times the sum
#: of the radii; its error is about (radius / distance)^2)
CLUSTER_FAR_FIELD = 3.0
#: below this times the sum of the bounding radii the receiver's average takes a 3 x 3 Gauss rule
FINE_RULE = 3.0
#: a planar node of no simple shape (no outline: triangles, conforming meshes) is split below
#: this times the sum of the radii (it has neither the fine rule nor an exact factor)
ROUGH_NEAR_FIELD = 2.0
#: the oracle: a link's error is the largest of the power it carries times the range of its
#: factor over the receiver's sample points, over the source's, and BF_SHARE times the factor
#: itself (Hanrahan's BF oracle, scaled)
BF_SHARE = 0.25


@njit(cache=True, nogil=True, inline="always")
def _axis(k):  # pragma: no cover - compiled
    """Unit vector of half-axis k (+x, -x, +y, -y, +z, -z)."""
    v = np.zeros(3)
    v[k // 2] = 1.0 if k % 2 == 0 else -1.0
    return v


def geometry(tree):
    """The tuple of per-node geometry the kernels read (normal, axes, points, corners, outline,
    centroid, lower, upper, centre, point_normal, cluster_row, channel_centroid), as the tree
    holds it."""
    return (tree.normal, tree.axes, tree.points, tree.corners, tree.outline, tree.centroid, tree.lower,
            tree.upper, tree.centre, tree.point_normal, tree.cluster_row, tree.channel_centroid)


@njit(cache=True, nogil=True)
def _projected(axes, s, wx, wy, wz):  # pragma: no cover - compiled
    """Projected area (m2) of cluster s toward the unit direction w."""
    return (axes[s, 0] * max(wx, 0.0) + axes[s, 1] * max(-wx, 0.0) + axes[s, 2] * max(wy, 0.0)
            + axes[s, 3] * max(-wy, 0.0) + axes[s, 4] * max(wz, 0.0) + axes[s, 5] * max(-wz, 0.0))


@njit(cache=True, nogil=True)
def _behind(lower, upper, node, px, py, pz, nx, ny, nz):  # pragma: no cover - compiled
    """Whether the whole bounding box of ``node`` is on or behind the plane through p with
    normal n."""
    best = -np.inf
    for c in range(8):
        x = upper[node, 0] if c & 1 else lower[node, 0]
        y = upper[node, 1] if c & 2 else lower[node, 1]
        z = upper[node, 2] if c & 4 else lower[node, 2]
        best = max(best, (x - px) * nx + (y - py) * ny + (z - pz) * nz)
    return best <= 0.0


#: Gauss-Legendre abscissae and weights on [0, 1], 3 points
_G3 = (0.5 - 0.5 * math.sqrt(0.6), 0.5, 0.5 + 0.5 * math.sqrt(0.6))
_W3 = (5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0)
#: Dunavant's 6-point rule on a triangle (degree 4, positive weights): barycentric (l0, l1), weight
_T6_A, _T6_B = 0.445948490915965, 0.091576213509771
_T6 = ((1.0 - 2.0 * _T6_A, _T6_A, 0.223381589678011), (_T6_A, 1.0 - 2.0 * _T6_A, 0.223381589678011),
       (_T6_A, _T6_A, 0.223381589678011), (1.0 - 2.0 * _T6_B, _T6_B, 0.109951743655322),
       (_T6_B, 1.0 - 2.0 * _T6_B, 0.109951743655322), (_T6_B, _T6_B, 0.109951743655322))


@njit(cache=True, nogil=True)
def _point_factor(px, py, pz, nx, ny, nz, s, kind, elem, area, n_corners, first_child, n_child, G,
                  exact_src, fine_src, per_src, w):  # pragma: no cover - compiled
    """F from the point p (unit normal n) to source s (geometry G); adds w times each source
    sample point's kernel to per_src (the disc estimates only; ``fine_src``: over s's children's
    points). A cluster is taken at its area-weighted centroid as a disc of its projected area
    toward p (its sample points give per_src only)."""
    normal, axes, points, corners, outline, centroid = G[0], G[1], G[2], G[3], G[4], G[5]
    if exact_src:
        e = elem[s]
        poly = corners[e] if kind[s] == LEAF else outline[s]
        nv = n_corners[e] if kind[s] == LEAF else 4
        facing = ((px - poly[0, 0]) * normal[s, 0] + (py - poly[0, 1]) * normal[s, 1]
                  + (pz - poly[0, 2]) * normal[s, 2])
        if facing <= 0.0:
            return 0.0
        return max(contour_one(px, py, pz, nx, ny, nz, poly, nv), 0.0)
    f = 0.0
    if fine_src:
        # a planar source of no simple shape, near: its children's sample points (4 x finer)
        for c in range(first_child[s], first_child[s] + n_child[s]):
            a_c = area[c] / SAMPLES
            for j in range(SAMPLES):
                vx = points[c, j, 0] - px
                vy = points[c, j, 1] - py
                vz = points[c, j, 2] - pz
                d2 = vx * vx + vy * vy + vz * vz
                if d2 <= 0.0:
                    continue
                d = math.sqrt(d2)
                wx, wy, wz = vx / d, vy / d, vz / d
                cos_r = wx * nx + wy * ny + wz * nz
                if cos_r <= 0.0:
                    continue
                cos_s = -(wx * normal[s, 0] + wy * normal[s, 1] + wz * normal[s, 2])
                if cos_s <= 0.0:
                    continue
                k = cos_r * cos_s * a_c / (math.pi * d2 + a_c)
                f += k
                per_src[j] += w * k
        return f
    a_j = area[s] / SAMPLES
    if kind[s] == CLUSTER:
        vx = centroid[s, 0] - px
        vy = centroid[s, 1] - py
        vz = centroid[s, 2] - pz
        d2 = vx * vx + vy * vy + vz * vz
        if d2 > 0.0:
            d = math.sqrt(d2)
            wx, wy, wz = vx / d, vy / d, vz / d
            cos_r = wx * nx + wy * ny + wz * nz
            if cos_r > 0.0:
                proj = _projected(axes, s, -wx, -wy, -wz)
                f = cos_r * proj / (math.pi * d2 + proj)
    for j in range(SAMPLES):
        vx = points[s, j, 0] - px
        vy = points[s, j, 1] - py
        vz = points[s, j, 2] - pz
        d2 = vx * vx + vy * vy + vz * vz
        if d2 <= 0.0:
            continue
        d = math.sqrt(d2)
        wx, wy, wz = vx / d, vy / d, vz / d
        cos_r = wx * nx + wy * ny + wz * nz
        if cos_r <= 0.0:
            continue
        if kind[s] == CLUSTER:
            proj = _projected(axes, s, -wx, -wy, -wz) / SAMPLES
        else:
            proj = a_j * max(-(wx * normal[s, 0] + wy * normal[s, 1] + wz * normal[s, 2]), 0.0)
        k = cos_r * proj / (math.pi * d2 + a_j)
        if kind[s] != CLUSTER:
            f += k
        per_src[j] += w * k
    return f


@njit(cache=True, nogil=True)
def link_factor(r, s, kind, elem, area, n_corners, has_outline, first_child, n_child, Gr, Gs, near,
                out, spread):  # pragma: no cover - compiled
    """Unoccluded factors of link (r, s), receiver geometry Gr, source geometry Gs: out[0] for a
    leaf or planar receiver, out[0:6] for a cluster's six channels. Returns the power-weighted
    factor F_eff (r's received power per unit of B_s, divided by A_r); spread[0] the range of
    F_eff over r's quadrature points (how much it varies across the receiver), spread[1] over
    s's sample points (as if all of s shone like each of them: how it varies across the source).

    The receiver's average: over its SAMPLES points, or, where the source's factor is exact and
    the two are ``near``, a 3 x 3 Gauss rule on a parallelogram receiver (a leaf, or a node with
    an outline; 0.3 % at half the near-field distance, where 2 x 2 Gauss points are off by 2 %)
    or Dunavant's 6-point rule on a triangle leaf."""
    normal, axes, points, corners, outline, centroid = Gr[0], Gr[1], Gr[2], Gr[3], Gr[4], Gr[5]
    s_normal, s_points = Gs[0], Gs[2]
    for k in range(6):
        out[k] = 0.0
    exact_src = kind[s] == LEAF or has_outline[s]
    fine_src = near and kind[s] == PLANAR and not exact_src
    per_src = np.zeros(SAMPLES)
    dummy = np.zeros(SAMPLES)
    lo_r, hi_r = np.inf, -np.inf
    if kind[r] != CLUSTER:
        nx, ny, nz = normal[r, 0], normal[r, 1], normal[r, 2]
        rule = 0  # 0: the node's sample points, 4: 3 x 3 Gauss on a parallelogram, 3: triangle
        poly = corners[0]
        if near and exact_src:
            if kind[r] == LEAF:
                poly = corners[elem[r]]
                rule = 4 if n_corners[elem[r]] == 4 else 3
            elif has_outline[r]:
                poly = outline[r]
                rule = 4
        total = 0.0
        if rule == 3:
            for q in range(6):
                l0, l1, wq = _T6[q]
                l2 = 1.0 - l0 - l1
                px = l0 * poly[0, 0] + l1 * poly[1, 0] + l2 * poly[2, 0]
                py = l0 * poly[0, 1] + l1 * poly[1, 1] + l2 * poly[2, 1]
                pz = l0 * poly[0, 2] + l1 * poly[1, 2] + l2 * poly[2, 2]
                f = _point_factor(px, py, pz, nx, ny, nz, s, kind, elem, area, n_corners, first_child,
                                  n_child, Gs, exact_src, fine_src, per_src, 0.0)
                total += wq * f
                lo_r = min(lo_r, f)
                hi_r = max(hi_r, f)
        elif rule == 4:
            ax, ay, az = poly[0, 0], poly[0, 1], poly[0, 2]
            ux, uy, uz = poly[1, 0] - ax, poly[1, 1] - ay, poly[1, 2] - az
            vx, vy, vz = poly[3, 0] - ax, poly[3, 1] - ay, poly[3, 2] - az
            for a in range(3):
                for b in range(3):
                    px = ax + _G3[a] * ux + _G3[b] * vx
                    py = ay + _G3[a] * uy + _G3[b] * vy
                    pz = az + _G3[a] * uz + _G3[b] * vz
                    f = _point_factor(px, py, pz, nx, ny, nz, s, kind, elem, area, n_corners, first_child,
                                      n_child, Gs, exact_src, fine_src, per_src, 0.0)
                    total += _W3[a] * _W3[b] * f
                    lo_r = min(lo_r, f)
                    hi_r = max(hi_r, f)
        else:
            for i in range(SAMPLES):
                f = _point_factor(points[r, i, 0], points[r, i, 1], points[r, i, 2], nx, ny, nz, s, kind,
                                  elem, area, n_corners, first_child, n_child, Gs, exact_src, fine_src,
                                  per_src, 1.0)
                total += f / SAMPLES
                lo_r = min(lo_r, f)
                hi_r = max(hi_r, f)
        out[0] = min(total, 1.0)
        f_eff = out[0]
    else:
        # a receiving cluster: each channel where its receivers are (the A c_k-weighted centroid
        # of its members: a door head under a lintel gathers at the head's height, not the
        # pair's centroid); the range over its sample points
        cc = Gr[11][Gr[10][r]]
        for ch in range(6):
            ex = _axis(ch)
            out[ch] = _point_factor(cc[ch, 0], cc[ch, 1], cc[ch, 2], ex[0], ex[1], ex[2], s,
                                    kind, elem, area, n_corners, first_child, n_child, Gs, exact_src,
                                    False, per_src, axes[r, ch] / area[r])
        for i in range(SAMPLES):
            f_point = 0.0
            for ch in range(6):
                ex = _axis(ch)
                f = _point_factor(points[r, i, 0], points[r, i, 1], points[r, i, 2], ex[0], ex[1], ex[2], s,
                                  kind, elem, area, n_corners, first_child, n_child, Gs, exact_src, False,
                                  dummy, 0.0)
                f_point += axes[r, ch] / area[r] * f
            lo_r = min(lo_r, f_point)
            hi_r = max(hi_r, f_point)
        f_eff = 0.0
        for k in range(6):
            out[k] = min(out[k], 1.0)
            f_eff += axes[r, k] * out[k]
        f_eff /= area[r]
    spread[0] = hi_r - lo_r
    lo_s, hi_s = np.inf, -np.inf
    if kind[s] != CLUSTER:
        # how much each part of the source sends to r: the factor from s's sample points to r
        exact_rec = kind[r] == LEAF or has_outline[r]
        for j in range(SAMPLES):
            f = _point_factor(s_points[s, j, 0], s_points[s, j, 1], s_points[s, j, 2], s_normal[s, 0],
                              s_normal[s, 1], s_normal[s, 2], r, kind, elem, area, n_corners, first_child,
                              n_child, Gr, exact_rec, near and kind[r] == PLANAR and not exact_rec, dummy, 0.0)
            lo_s = min(lo_s, f)
            hi_s = max(hi_s, f)
        spread[1] = (hi_s - lo_s) * area[s] / area[r]  # in units of F_rs (reciprocity)
    else:
        for j in range(SAMPLES):
            lo_s = min(lo_s, per_src[j])
            hi_s = max(hi_s, per_src[j])
        spread[1] = hi_s - lo_s
    return f_eff


@njit(cache=True, nogil=True)
def _split_side(r, s, kind, area):  # pragma: no cover - compiled
    """SPLIT_R or SPLIT_S for the larger node (by ``area``, or in the near field its bounding
    radius) that is no leaf, FINAL if both are leaves."""
    r_ok = kind[r] != LEAF
    s_ok = kind[s] != LEAF
    if r_ok and (area[r] >= area[s] or not s_ok):
        return SPLIT_R
    if s_ok:
        return SPLIT_S
    return FINAL


@njit(cache=True, nogil=True)
def _seg_distance(px, py, pz, ax, ay, az, bx, by, bz):  # pragma: no cover - compiled
    """Distance from point p to the segment a-b."""
    ux, uy, uz = bx - ax, by - ay, bz - az
    vx, vy, vz = px - ax, py - ay, pz - az
    uu = ux * ux + uy * uy + uz * uz
    t = 0.0 if uu <= 0.0 else min(max((vx * ux + vy * uy + vz * uz) / uu, 0.0), 1.0)
    dx, dy, dz = vx - t * ux, vy - t * uy, vz - t * uz
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, parallel=True)
def classify(rs, ss, kind, lo, hi, polygon, elem, area, n_corners, has_outline, first_child, n_child,
             radius, Gr, Gs, mirror, b_oracle, eps, out_f, out_err, out_status):  # pragma: no cover
    """Factors (m, 6), oracle power (m,) and status (m,) of candidate links (rs[i], ss[i])
    (see the module docstring); b_oracle (n, 2) each node's largest luminous radiosity and the
    range of its leaves' (lm/m2); eps (n, 2) per receiver node, lm: the threshold of the oracle's
    error, and of the error of sending the source's mean where both its radiosity and the factor
    vary across it (the source's radiosity range x the factor's range over its points).

    mirror : (10,) float64, all zero for straight links; else the reflector of a link by way of a
    mirror or pane: its plane's point (3), unit normal (3), aperture centre (3) and radius, Gs the
    tree's image in that plane. Such a link joins a receiver and a source both in front of the
    plane, through the aperture; a node may see its own image."""
    normal, points, lower, upper, centre = Gr[0], Gr[2], Gr[6], Gr[7], Gr[8]
    s_normal, s_points, s_lower, s_upper, s_centre = Gs[0], Gs[2], Gs[6], Gs[7], Gs[8]
    via = mirror[3] != 0.0 or mirror[4] != 0.0 or mirror[5] != 0.0
    for t in prange(len(rs)):
        r, s = rs[t], ss[t]
        out_err[t] = 0.0
        for k in range(6):
            out_f[t, k] = 0.0
        planar_r = kind[r] != CLUSTER
        planar_s = kind[s] != CLUSTER
        if via:
            # both in front of the reflector, and the aperture between the receiver and the image
            if (_behind(lower, upper, r, mirror[0], mirror[1], mirror[2], mirror[3], mirror[4], mirror[5])
                    or _behind(lower, upper, s, mirror[0], mirror[1], mirror[2], mirror[3], mirror[4],
                               mirror[5])):
                out_status[t] = DROP
                continue
            if _seg_distance(mirror[6], mirror[7], mirror[8], centre[r, 0], centre[r, 1], centre[r, 2],
                             s_centre[s, 0], s_centre[s, 1], s_centre[s, 2]) > mirror[9] + max(radius[r], radius[s]):
                out_status[t] = DROP
                continue
        else:
            if lo[r] < hi[s] and lo[s] < hi[r]:  # one contains the other
                if planar_r and planar_s:
                    out_status[t] = DROP  # the same polygon
                elif hi[r] - lo[r] >= hi[s] - lo[s]:
                    out_status[t] = SPLIT_R
                else:
                    out_status[t] = SPLIT_S
                continue
            if planar_r and planar_s and polygon[r] == polygon[s]:
                out_status[t] = DROP
                continue
        # exact culling: a planar node sees nothing behind its plane, and is seen from its front only
        if planar_r and _behind(s_lower, s_upper, s, points[r, 0, 0], points[r, 0, 1], points[r, 0, 2],
                                normal[r, 0], normal[r, 1], normal[r, 2]):
            out_status[t] = DROP
            continue
        if planar_s and _behind(lower, upper, r, s_points[s, 0, 0], s_points[s, 0, 1], s_points[s, 0, 2],
                                s_normal[s, 0], s_normal[s, 1], s_normal[s, 2]):
            out_status[t] = DROP
            continue
        dx = centre[r, 0] - s_centre[s, 0]
        dy = centre[r, 1] - s_centre[s, 1]
        dz = centre[r, 2] - s_centre[s, 2]
        d2 = dx * dx + dy * dy + dz * dz
        reach = CLUSTER_FAR_FIELD if (kind[r] == CLUSTER or kind[s] == CLUSTER) else NEAR_FIELD
        if d2 < (reach * (radius[r] + radius[s])) ** 2:
            side = _split_side(r, s, kind, radius)  # in the near field: the larger bounding radius
            if side != FINAL:
                out_status[t] = side
                continue
        spread = np.zeros(2)
        near = d2 < (FINE_RULE * (radius[r] + radius[s])) ** 2
        rough = d2 < (ROUGH_NEAR_FIELD * (radius[r] + radius[s])) ** 2
        if rough and planar_r and kind[r] != LEAF and not has_outline[r]:
            # no fine rule for a receiver of no simple shape: resolve it while it is this near
            out_status[t] = SPLIT_R
            continue
        if rough and planar_s and kind[s] != LEAF and not has_outline[s]:
            # nor an exact factor to such a source
            out_status[t] = SPLIT_S
            continue
        if not (kind[s] == LEAF or has_outline[s]):
            # between FINE_RULE and twice that, such a source is taken at its children's points
            near = d2 < (2.0 * FINE_RULE * (radius[r] + radius[s])) ** 2
        f_eff = link_factor(r, s, kind, elem, area, n_corners, has_outline, first_child, n_child, Gr, Gs,
                            near, out_f[t], spread)
        if f_eff <= 0.0:
            out_status[t] = DROP
            continue
        power = b_oracle[s, 0] * area[r]
        err_r = power * spread[0]
        err_s = power * spread[1]
        err = max(err_r, err_s, BF_SHARE * power * f_eff)
        out_err[t] = err
        uneven = b_oracle[s, 1] * area[r] * spread[1] > eps[r, 1]
        if err <= eps[r, 0] and not uneven:
            out_status[t] = FINAL
        elif uneven and err <= eps[r, 0]:
            out_status[t] = _split_varying(r, s, kind, False)
        elif max(err_r, err_s) >= BF_SHARE * power * f_eff:
            # the factor varies across one side more than the other: split that side
            out_status[t] = _split_varying(r, s, kind, err_r >= err_s)
        else:
            out_status[t] = _split_side(r, s, kind, area)


@njit(cache=True, nogil=True)
def _split_varying(r, s, kind, receiver):  # pragma: no cover - compiled
    """Split the receiver (``receiver`` True) or the source, the other one where it is a leaf."""
    if receiver and kind[r] != LEAF:
        return SPLIT_R
    if kind[s] != LEAF:
        return SPLIT_S
    if kind[r] != LEAF:
        return SPLIT_R
    return FINAL


@njit(cache=True)
def expand(rs, ss, status, first_child, n_child):  # pragma: no cover - compiled
    """The children links of the links whose status is SPLIT_R (receiver's children x source)
    or SPLIT_S (receiver x source's children): (new receivers, new sources)."""
    total = 0
    for t in range(len(rs)):
        if status[t] == SPLIT_R:
            total += n_child[rs[t]]
        elif status[t] == SPLIT_S:
            total += n_child[ss[t]]
    out_r = np.empty(total, np.int64)
    out_s = np.empty(total, np.int64)
    k = 0
    for t in range(len(rs)):
        if status[t] == SPLIT_R:
            for c in range(first_child[rs[t]], first_child[rs[t]] + n_child[rs[t]]):
                out_r[k], out_s[k] = c, ss[t]
                k += 1
        elif status[t] == SPLIT_S:
            for c in range(first_child[ss[t]], first_child[ss[t]] + n_child[ss[t]]):
                out_r[k], out_s[k] = rs[t], c
                k += 1
    return out_r, out_s
