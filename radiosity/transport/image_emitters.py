"""Emitting polygons seen by way of planar mirrors and panes: image emitters (Wallace, Cohen and
Greenberg 1987's virtual sources, for area sources), clipped to the reflectors' outlines as
seen from each receiving point.

A chain (r_1, ..., r_k) is the light path emitter -> r_1 -> ... -> r_k -> receiver. Unfolded
about the reflectors' planes it is a straight line from the receiver to the *image* of the
emitter, Q = R_k ... R_1 (q), through the *windows* W_k = r_k, W_{k-1} = R_k (r_{k-1}), ...,
W_1 = R_k ... R_2 (r_1) (R_j the reflection in r_j's plane). From a point x the image light is

    H = E_q * F(x, Q clipped to the windows) * w(x)

* F: Lambert's contour integral over the part of Q that x sees through all windows: Q and the
  windows projected from x into the last window's plane and intersected there (shapely), clipped
  to x's hemisphere. The form factor of a polygon depends only on the cone it subtends, so the
  projected polygon in the mirror's plane gives Q's clipped part exactly.
* w: the chain's weight times visibility, sum_k g_k w_k v_k / sum_k g_k over the emitter's
  stratified targets (`radiosity.transport.emitting_surfaces`) imaged by the chain, g_k the
  unfolded point-to-point kernel, w_k the product of the reflectors' weights at the
  path's incidence angles (a mirror's specular reflectance s, a pane's Fresnel slab reflectance
  R(theta) from `raytrace.optics.fresnel.slab`), v_k the shadow rays of every leg of the real
  path (through panes, weighted by their slab transmittance, where ``visibility`` says).

The chains are built once per scene (`image_chains`): each step clips what has been imaged so
far to the front of the next reflector (the part behind it cannot reach it), and the new window
to the front of the previous one (the light leaves a reflector, and the emitter, from the front),
so a chain whose clipped pieces are empty is dropped; so is one beyond ``depth`` reflections or
whose weight (mirrors' s, panes' R at normal incidence) falls under ``threshold``. A pane
reflects on both sides: it is two one-sided reflectors back to back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from radiosity.scene.tolerances import IMAGE_PLANE as PLANE_EPS

#: more image chains than this (many mirrors to a deep specular_depth) and the emitters stay in
#: the extended form factors, whose passes and ray trees are bounded otherwise
MAX_IMAGE_CHAINS = 64
#: a chain of at least this weight takes all the emitter's visibility targets; weaker chains
#: take a proportional share, at least MIN_CHAIN_TARGETS
STRONG_CHAIN = 0.5
MIN_CHAIN_TARGETS = 16


@dataclass(frozen=True)
class Reflector:
    """One planar reflecting side: outline (k, 3) m, unit normal (3,) of the reflecting side,
    ``plane`` the index of its polygon (a pane's two sides share it), and its law: a mirror's
    specular reflectance ``specular`` (luminous Y), or a pane (``ior``, internal
    ``transmittance`` Y) reflecting R_slab(theta)."""

    outline: np.ndarray
    normal: np.ndarray
    plane: int
    pane: bool
    specular: float = 0.0
    ior: float = 1.5
    transmittance: float = 1.0

    def weight(self, cos_i: np.ndarray) -> np.ndarray:
        """(m,) the fraction reflected at incidence cosines cos_i (m,)."""
        if not self.pane:
            return np.full(np.shape(cos_i), self.specular)
        from raytrace.optics.fresnel import slab

        return slab(np.clip(np.abs(cos_i), 0.0, 1.0), self.ior, self.transmittance)[0]

    @property
    def bound(self) -> float:
        """The weight a chain's threshold counts: s, or R_slab at normal incidence."""
        return float(self.weight(np.ones(1))[0])

    def reflect(self, points: np.ndarray) -> np.ndarray:
        """Points (..., 3) reflected in this reflector's plane."""
        return points - 2.0 * ((points - self.outline[0]) @ self.normal)[..., None] * self.normal


def scene_reflectors(scene) -> list:
    """The scene's planar mirrors (one side) and panes (both sides) as Reflectors."""
    from radiosity.scene.geometry import polygon_normal_area
    from radiosity.scene.materials import MIRROR, PANE, material_kinds

    kind, spec, ior, tau = material_kinds(scene.materials)
    out, plane = [], 0
    for s in scene.surfaces:
        for poly, mid in zip(s.polygons, s.material_ids):
            if kind[mid] not in (MIRROR, PANE):
                continue
            poly = np.asarray(poly, dtype=np.float64)
            n, _ = polygon_normal_area(poly)
            if kind[mid] == MIRROR:
                out.append(Reflector(poly, n, plane, False, specular=float(spec[mid])))
            else:
                for side in (1.0, -1.0):
                    out.append(Reflector(poly if side > 0 else poly[::-1].copy(), side * n, plane,
                                         True, ior=float(ior[mid]), transmittance=float(tau[mid])))
            plane += 1
    return out


@dataclass(frozen=True)
class ImageChain:
    """One emitter seen by way of reflectors (see the module doc), in the unfolded space.

    emitter : index of the emitting polygon; path : reflector indices, emitter side first
    image : (j, 3) m, the emitter's image clipped to what can reach the receivers; image_normal (3,)
    windows : the earlier windows W_1 .. W_{k-1} (each (j, 3) m, clipped), last W_k = path[-1]
    last : (j, 3) m, the last reflector's outline clipped to the front of the one before it
    targets : (K, 3) m, the emitter's targets imaged by the chain, areas (K,) m2 theirs
        (every stride-th of the emitter's: fewer for a weak chain, see `chain_targets`)
    weight : the chain's bound
    """

    emitter: int
    path: tuple
    image: np.ndarray
    image_normal: np.ndarray
    windows: tuple
    last: np.ndarray
    targets: np.ndarray
    areas: np.ndarray
    weight: float


def clip_front(poly: np.ndarray, point: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """The part (j, 3) of a planar polygon (k, 3) where (x - point) . normal >= 0
    (`radiosity.scene.geometry.clip_polygon_pieces`); empty (0, 3) where nothing (or only a
    sliver) is left. A polygon cut into several pieces gives its largest."""
    from radiosity.scene.geometry import clip_polygon_pieces, polygon_normal_area

    h = (poly - point) @ normal
    eps = PLANE_EPS * (1.0 + float(np.abs(poly).max()))
    if np.all(h <= eps):
        return np.zeros((0, 3))  # behind, or in the plane (a coplanar mirror sees nothing of it)
    if np.all(h >= 0):
        return poly
    pieces = [(polygon_normal_area(p)[1], p) for p in clip_polygon_pieces(poly, h)]
    pieces = [(a, p) for a, p in pieces if a > 0]
    if not pieces:
        return np.zeros((0, 3))
    return max(pieces, key=lambda ap: ap[0])[1]


def half_planes(a, b, c, extent: float):
    """Shapely polygons {(s, t): a s + b t + c >= 0} within |s|, |t| <= ``extent`` (each of a,
    b, c (m,)); the full square where a = b = 0 and c >= 0, an empty polygon where c < 0."""
    import shapely

    a, b, c = (np.asarray(x, dtype=np.float64) for x in (a, b, c))
    g = np.hypot(a, b)
    flat = g < 1e-12
    gs = np.where(flat, 1.0, g)
    e = np.stack([a, b], axis=1) / gs[:, None]          # into the half-plane
    d = np.stack([-e[:, 1], e[:, 0]], axis=1)            # along its edge
    p0 = -(c / gs)[:, None] * e                          # the point of the edge nearest 0
    L = 4.0 * extent + np.abs(c / gs)[:, None]
    ring = np.stack([p0 - L * d, p0 + L * d, p0 + L * d + 2 * L * e, p0 - L * d + 2 * L * e], axis=1)
    square = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float64) * 4.0 * extent
    ring[flat] = np.where((c[flat] >= 0)[:, None, None], square[None], 0.0)
    return shapely.polygons(ring)


def image_chains(emitters, reflectors, depth: int, threshold: float, *, limit: int | None = None):
    """The chains (`ImageChain`) of every emitting polygon (`EmittingPolygon`) through the
    reflectors, to ``depth`` reflections, weights down to ``threshold``, breadth first; None
    as soon as there are more than ``limit`` (the caller leaves the emitters to the form
    factors)."""
    out = []
    for ei, em in enumerate(emitters):
        # state: (path, image, normal, windows (earlier), last window, targets, weight)
        frontier = [((), em.outline, em.normal, (), None, em.points, 1.0)]
        for _ in range(max(0, depth)):
            nxt = []
            for path, image, normal, windows, last, targets, weight in frontier:
                prev_poly = em.outline if last is None else last
                prev_normal = em.normal if not path else reflectors[path[-1]].normal
                for ri, r in enumerate(reflectors):
                    if path and reflectors[path[-1]].plane == r.plane:
                        continue
                    w = weight * r.bound
                    if w < threshold:
                        continue
                    # the new window: the part of r in front of the emitter / previous reflector
                    window = clip_front(r.outline, prev_poly[0], prev_normal)
                    if len(window) < 3:
                        continue
                    # what has been imaged so far: the part in front of r
                    img = clip_front(image, r.outline[0], r.normal)
                    if len(img) < 3:
                        continue
                    prev = [] if last is None else [last]
                    wins = [clip_front(p, r.outline[0], r.normal) for p in (*windows, *prev)]
                    if any(len(p) < 3 for p in wins):
                        continue
                    # reflect everything in r: orientation flips, so reverse the outlines
                    img_r = r.reflect(img)[::-1].copy()
                    n_r = normal - 2.0 * (normal @ r.normal) * r.normal
                    wins_r = tuple(r.reflect(p)[::-1].copy() for p in wins)
                    stride = chain_stride(len(em.points), w)
                    chain = ImageChain(ei, path + (ri,), img_r, n_r, wins_r, window,
                                       r.reflect(targets)[::stride], em.areas[::stride], w)
                    out.append(chain)
                    if limit is not None and len(out) > limit:
                        return None
                    nxt.append((chain.path, img_r, n_r, wins_r, window, r.reflect(targets), w))
            frontier = nxt
    return out


def chain_stride(k: int, weight: float) -> int:
    """The stride over an emitter's k targets for a chain of ``weight``: all of them at
    STRONG_CHAIN and above, down to MIN_CHAIN_TARGETS for a weak chain (a pane's reflection,
    a deep one), whose light matters less and whose shadows are blurred by the distance."""
    want = max(MIN_CHAIN_TARGETS, int(round(k * min(1.0, weight / STRONG_CHAIN))))
    return max(1, k // want)


def chain_factors(points, normals, chain: ImageChain, reflectors, scale: float) -> np.ndarray:
    """(m,) the unoccluded form factors from points (m, 3) m with unit normals (m, 3) to the
    chain's image seen through its windows (see the module doc); 0 where nothing is seen."""
    import shapely

    from radiosity.formfactors.analytic import contour_terms
    from radiosity.scene.geometry import plane_frame, to_plane

    m = len(points)
    out = np.zeros(m)
    r = reflectors[chain.path[-1]]
    n_m = r.normal
    o, u, v = plane_frame(r.outline, n_m)
    d_x = (points - o) @ n_m
    facing = (points - chain.image[0]) @ chain.image_normal
    live = np.nonzero((d_x > PLANE_EPS * scale) & (facing > PLANE_EPS * scale))[0]
    if len(live) == 0:
        return out
    x, nx, dx = points[live], normals[live], d_x[live]
    last_xy = to_plane(chain.last, (o, u, v))
    extent = float(np.abs(last_xy).max()) + 1.0
    # the windows and the image projected from each point into the last window's plane
    projected = []
    lo = np.broadcast_to(last_xy.min(axis=0), (len(live), 2))
    hi = np.broadcast_to(last_xy.max(axis=0), (len(live), 2))
    for poly in (*chain.windows, chain.image):
        d_p = (poly - o) @ n_m                              # <= 0: behind the last window
        t = dx[:, None] / (dx[:, None] - np.minimum(d_p, 0.0)[None, :])
        xy = to_plane(x[:, None] + t[..., None] * (poly[None] - x[:, None]), (o, u, v))
        projected.append(xy)
        lo, hi = np.maximum(lo, xy.min(axis=1)), np.minimum(hi, xy.max(axis=1))
    # bounding boxes first: only points whose pieces' boxes overlap go to shapely
    sel = np.nonzero(np.all(lo < hi, axis=1))[0]
    if len(sel) == 0:
        return out
    live, x, nx = live[sel], x[sel], nx[sel]
    region = shapely.polygons(np.broadcast_to(last_xy, (len(live),) + last_xy.shape))
    for xy in projected:
        region = shapely.intersection(region, shapely.polygons(xy[sel]))
    # x's hemisphere in the plane: (o + s u + t v - x) . n_x > 0
    half = half_planes(nx @ u, nx @ v, np.einsum("ij,ij->i", o - x, nx), extent)
    region = shapely.intersection(region, half)
    parts, owner = shapely.get_parts(region, return_index=True)
    keep = shapely.get_type_id(parts) == 3  # polygons
    parts, owner = parts[keep], owner[keep]
    if len(parts) == 0:
        return out
    coords, ring = shapely.get_coordinates(shapely.get_exterior_ring(parts), return_index=True)
    P = o + coords[:, 0:1] * u + coords[:, 1:2] * v
    same = ring[:-1] == ring[1:]                            # consecutive vertices of one ring
    i = np.nonzero(same)[0]
    xo = x[owner[ring[i]]]
    term = contour_terms(P[i] - xo, P[i + 1] - xo, nx[owner[ring[i]]])
    per_ring = np.bincount(ring[i], weights=term, minlength=len(parts))
    f = np.bincount(owner, weights=np.abs(per_ring), minlength=len(live)) / (2.0 * math.pi)
    out[live] = np.minimum(f, 1.0)
    return out


def chain_weights(points, normals, chain: ImageChain, reflectors, intersector, offset: float, *,
                  visibility=None, chunk: int = 1 << 19) -> np.ndarray:
    """(m,) the chain's weight times visibility from points (m, 3) m with unit normals (m, 3)
    (see the module doc): over the imaged targets whose unfolded line passes every window, the
    kernel-weighted mean of the reflectors' weights at each bounce times the legs' visibility;
    the chain's bound where no target passes (a sliver of the image)."""
    from radiosity.scene.geometry import inside_planar_polygon
    from radiosity.transport.luminaires import shadowed_kernel

    m = len(points)
    out = np.full(m, chain.weight)
    T = chain.targets
    K = len(T)
    if m == 0 or K == 0:
        return out
    tn = np.broadcast_to(chain.image_normal, T.shape)
    per = max(1, chunk // K)
    unshadowed = lambda o, d, t: np.ones(len(o))  # noqa: E731 - the kernel alone
    for start in range(0, m, per):
        s = slice(start, start + per)
        for _, g, _ in shadowed_kernel(points[s], normals[s], T, tn, None, offset, chunk=per * K,
                                       visibility=unshadowed):
            b, k = np.nonzero(g > 0)
            if len(b) == 0:
                continue
            at = points[s][b] + offset * normals[s][b]
            target = T[k]
            geo = np.ones(len(b), dtype=bool)
            w = np.ones(len(b))
            for ri in reversed(chain.path):  # receiver side first
                r = reflectors[ri]
                d0 = (at - r.outline[0]) @ r.normal
                d1 = (target - r.outline[0]) @ r.normal
                geo &= (d0 > 0) & (d1 < 0)
                y = at + (d0 / np.where(geo, d0 - d1, 1.0))[:, None] * (target - at)
                idx = np.nonzero(geo)[0]
                if len(idx):
                    geo[idx] = inside_planar_polygon(y[idx], r.outline, r.normal)
                idx = np.nonzero(geo)[0]
                if len(idx) == 0:
                    break
                seg = target[idx] - at[idx]
                w[idx] *= r.weight(seg @ r.normal / np.linalg.norm(seg, axis=1))
                ym = y[idx] + offset * r.normal
                leg = ym - at[idx]
                w[idx] *= seen_fraction(intersector, visibility, at[idx], leg,
                                        np.linalg.norm(leg, axis=1) * (1 - 1e-7))
                at = at.copy()
                at[idx] = ym
                target = r.reflect(target)
            idx = np.nonzero(geo)[0]
            if len(idx):
                leg = target[idx] - at[idx]
                w[idx] *= seen_fraction(intersector, visibility, at[idx], leg,
                                        np.linalg.norm(leg, axis=1) * (1 - 1e-6) - offset)
            gk = g[b, k] * chain.areas[k] * geo
            den = np.bincount(b, weights=gk, minlength=g.shape[0])
            num = np.bincount(b, weights=gk * w, minlength=g.shape[0])
            blk = out[s]  # a view
            ok = den > 0
            blk[ok] = num[ok] / den[ok]
    return out


def seen_fraction(intersector, visibility, origins, legs, tmax) -> np.ndarray:
    """(m,) light passing segments origin + t leg / |leg|, 0 < t < tmax (m,) m: ``visibility``
    (`radiosity.transport.specular.transmission`, through panes) or plain occlusion."""
    if len(origins) == 0:
        return np.zeros(0)
    if visibility is not None:
        return visibility(origins, legs / np.linalg.norm(legs, axis=1)[:, None], tmax)
    return 1.0 - intersector.occluded(origins, legs, np.maximum(tmax, 0.0))


def image_light(points, normals, emitters, chains, reflectors, intersector, offset: float, scale: float,
                *, visibility=None) -> np.ndarray:
    """(m, 3) lux at points (m, 3) m with unit normals (m, 3): every chain's image light,
    E_q * F(x, clipped image) * weight (see the module doc)."""
    out = np.zeros((len(points), 3))
    for c in chains:
        f = chain_factors(points, normals, c, reflectors, scale)
        live = np.nonzero(f > 0)[0]
        if len(live) == 0:
            continue
        f[live] *= chain_weights(points[live], normals[live], c, reflectors, intersector, offset,
                                 visibility=visibility)
        out += f[:, None] * emitters[c.emitter].emittance[None, :]
    return out
