"""Portals: the openings the sky is seen through, and sampling the directions through them.

A scene's *portals* are triangles that together cover its openings (`scene_portals`):

* its panes (polygons whose material transmits, `radiosity.scene.materials.PANE`), except
  the faces of glass solids (closed components of transmitting polygons only: objects in the
  room, not openings of it);
* its gaps: the loops of free edges of `radiosity.mesh.envelope` whose spanning surface is
  not covered by a surface (a loose polygon's own outline and a box's open bottom on the floor
  are covered; a roof opening or a window hole without a pane is not), triangulated in their
  plane (fanned from their centre where a loop is not planar).

The sky component at a point x with normal n is split between two estimators so that every
direction is counted exactly once (Bitterli et al. 2015, "Portal-masked environment map
sampling", in the spirit of a mixture with a partition of directions):

* directions through a portal: each portal triangle is clipped to the hemisphere above x and
  sampled by Arvo's area-preserving map of a spherical triangle (Arvo 1995, "Stratified
  sampling of spherical triangles"; the form of pbrt-v4's SampleSphericalTriangle), its unit
  square first warped by the bilinear fit of the receiver's cosine at the triangle's corners
  (pbrt-v4's warp for triangle lights, after Hart et al. 2020, "Practical product sampling by
  fitting and composing warps"): the pdf is bilinear(u) / Omega_k, nearly proportional to
  cos(theta). One jittered grid of (u1, u2) is spread over all triangles: opening j (Omega_j
  its clipped solid angle at x, Omega the sum over the J openings x sees) takes the share
  P_j = Omega_j / (2 Omega) + 1 / (2 J) of the samples, in proportion to solid angle but at
  least half an equal share (a defensive mixture: a small window beside a large one, or an
  opening seen only through a large glass roof, keeps its samples). Where portals overlap as
  seen from x (a pane behind a gap, an opening seen through another) a direction is counted
  by the first portal the ray from x meets (ties: the one listed first) and by no other, so
  the weight of a sample is cos(theta) / (N P_j bilinear(u) / Omega_j), or 0 where another
  portal comes first;
* every other direction: stratified cosine-weighted rays over the hemisphere, those that lie in
  a portal dropped (`in_portals`), the rest traced as before (they see the sky only where the
  envelope has an opening not found as a portal, or from points outside the room).

Triangles whose clipped solid angle at x is below `MIN_SOLID_ANGLE` are no portals at that point
(their few directions fall to the hemisphere's rays), so the two parts partition the sphere at
every point. Where x lies inside a *shell* (a component of the envelope that is closed, or
closed up by the portals filling its gaps: a room, `Portals.encloses`), every direction outside
the portals meets an opaque polygon of the shell first, so the hemisphere's rays are not cast
there at all; the sky component is then the portals' part alone. Solid angles by Van Oosterom and Strackee (1983). Units: metres, steradians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from raytrace.spherical import (add3, cross3, dot3, scale3, sub3, triangle_map, triangle_setup, unit3,
                               unit_solid_angle)

#: a portal triangle subtending less than this at a point (sr) is left to the hemisphere's rays
#: there (Arvo's map loses precision on tiny spherical triangles; 1e-9 sr is a 3 cm square at 1 km)
MIN_SOLID_ANGLE = 1e-9
#: the bilinear fit of the receiver's cosine over a portal triangle never goes below this
#: (pbrt-v4's floor: the warp must not starve a triangle's horizon corner)
COS_FLOOR = 0.01
#: two portals a ray meets at distances within this relative difference are met together; the
#: one listed first counts the direction
TIE = 1e-9
#: `Portals.enclosing` evaluates a shell's winding number at most this many times (points x
#: triangles) per call: beyond it (a building's whole envelope at every element) the points are
#: taken as not enclosed, and the hemisphere's rays run there
ENCLOSURE_BUDGET = 50_000_000
#: sample points per triangle of a gap loop's spanning surface in the covered-gap test
COVER_POINTS = 3  # per side: 9 sub-triangle centroids a triangle

GAP, PANE = 0, 1


@dataclass(frozen=True)
class Portals:
    """triangles : (K, 3, 3) float64, metres; opening : (K,) int64, the opening each belongs to;
    kind : (n_openings,) int64, GAP or PANE; outlines : list of the openings' (k, 3) outlines;
    shells : tuple of (triangles (T, 3, 3) float64 metres, openings (j,) int64): closed,
    consistently oriented surfaces, each a component's polygons and the portals filling its
    gaps, with the openings (its panes and gaps) through which alone the sky reaches a point
    inside it (`enclosing`), smallest first."""

    triangles: np.ndarray
    opening: np.ndarray
    kind: np.ndarray
    outlines: list
    shells: tuple = ()

    @property
    def any(self) -> bool:
        return len(self.triangles) > 0

    def enclosing(self, points) -> np.ndarray:
        """(m,) int64: the first (smallest) shell each point (m, 3) m lies inside (|winding
        number| > 1/2), -1 for none. Every direction from a point inside a shell crosses it:
        through an opaque polygon first (no sky), or through one of the shell's own openings,
        so that point's sky is the integral over those openings alone. -1 where the points x a
        shell's triangles exceed `ENCLOSURE_BUDGET` (the points are then treated as outside
        it: right, only slower)."""
        from radiosity.mesh.envelope import _winding_numbers

        points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        out = np.full(len(points), -1, dtype=np.int64)
        for i, (tris, _) in enumerate(self.shells):
            lo, hi = tris.reshape(-1, 3).min(axis=0), tris.reshape(-1, 3).max(axis=0)
            near = np.nonzero(np.all((points >= lo) & (points <= hi), axis=1) & (out < 0))[0]
            if not len(near) or len(near) * len(tris) > ENCLOSURE_BUDGET:
                continue
            w = np.zeros(len(near))
            _winding_numbers(np.ascontiguousarray(points[near]), tris, w)
            out[near[np.abs(w) > 0.5]] = i
        return out

    def subset(self, openings) -> "Portals":
        """These portals restricted to some openings (renumbered in their order), no shells."""
        openings = np.asarray(openings, dtype=np.int64)
        keep = np.isin(self.opening, openings)
        renumber = np.full(len(self.kind), -1, dtype=np.int64)
        renumber[openings] = np.arange(len(openings))
        return Portals(np.ascontiguousarray(self.triangles[keep]), renumber[self.opening[keep]],
                       self.kind[openings], [self.outlines[j] for j in openings])


def no_portals() -> Portals:
    return Portals(np.zeros((0, 3, 3)), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), [])


def scene_portals(scene, engine, envelope=None) -> Portals:
    """The portals of a scene (module doc). engine : a `raytrace.intersect.Intersector` over the
    scene's surfaces (the covered-gap test); envelope : its `radiosity.mesh.envelope
    .Envelope` (None: built here)."""
    from radiosity.mesh.envelope import scene_envelope
    from radiosity.scene.materials import PANE as PANE_KIND, material_kinds

    env = envelope if envelope is not None else scene_envelope(scene)
    if not env.polygons:
        return no_portals()
    kinds = material_kinds(scene.materials)[0][env.material]
    pane = kinds == PANE_KIND
    glass_solid = np.zeros(env.n_components, dtype=bool)
    for c in np.nonzero(env.closed)[0]:
        glass_solid[c] = bool(np.all(pane[env.component == c]))
    outlines, kind, source = [], [], []
    for i in np.nonzero(pane & ~glass_solid[env.component])[0]:
        outlines.append(env.polygons[i])
        kind.append(PANE)
        source.append(env.component[i])
    from radiosity.scene import tolerances

    reach = tolerances.CONTACT_DISTANCE * env.diagonal
    gap_of_loop = np.full(len(env.loops), -1)
    covered = _covered([outline_triangles(loop, tolerances.PLANARITY) for loop in env.loops], engine, reach)
    for i, loop in enumerate(env.loops):
        if not covered[i]:
            gap_of_loop[i] = len(outlines)
            outlines.append(loop)
            kind.append(GAP)
            source.append(env.loop_component[i])
    tris, opening = [], []
    for j, outline in enumerate(outlines):
        t = outline_triangles(outline, tolerances.PLANARITY)
        tris.append(t)
        opening.append(np.full(len(t), j))
    if not tris:
        return no_portals()
    tris_all = np.ascontiguousarray(np.concatenate(tris))
    opening = np.concatenate(opening).astype(np.int64)
    source = np.array(source, dtype=np.int64)
    # the shells: a component that is a consistently oriented surface whose free edges all close
    # into loops that are gaps, closed up by those gaps' portals (glass solids are not openings)
    shells, volume = [], []
    fan_component = env.component[env.fan_polygon]
    for c in range(env.n_components):
        loops_c = np.nonzero(env.loop_component == c)[0]
        if (glass_solid[c] or not env.manifold[c] or not env.rims_closed[c]
                or np.any(gap_of_loop[loops_c] < 0) or not np.all(env.loop_oriented[loops_c])):
            continue
        caps = tris_all[np.isin(opening, gap_of_loop[loops_c])]
        shell = np.ascontiguousarray(np.concatenate([env.fans[fan_component == c], caps]))
        own = np.nonzero(source == c)[0]
        if not len(own):
            continue  # a closed box: nothing inside it sees the sky
        shells.append((shell, own))
        volume.append(float(np.prod(np.ptp(shell.reshape(-1, 3), axis=0))))
    shells = tuple(shells[i] for i in np.argsort(volume, kind="stable"))
    return Portals(tris_all, opening, np.array(kind, dtype=np.int64), outlines, shells)


def outline_triangles(outline, planarity: float) -> np.ndarray:
    """(t, 3, 3) triangles covering a closed outline (k, 3): ear clipping in its plane where it is
    planar (within ``planarity`` x its diameter) and simple, else a fan from its centre (a
    surface spanning the loop, which every line through the loop crosses)."""
    from radiosity.scene.geometry import is_simple_polygon, polygon_normal_area, triangulate_polygon

    normal, area = polygon_normal_area(outline)
    diameter = float(np.max(np.linalg.norm(outline[:, None] - outline[None], axis=-1)))
    planar = area > 0 and np.max(np.abs((outline - outline.mean(axis=0)) @ normal)) <= planarity * diameter
    if planar and (len(outline) == 3 or is_simple_polygon(outline, normal)):
        return triangulate_polygon(outline, normal)
    c = outline.mean(axis=0)
    return np.stack([np.repeat(c[None], len(outline), axis=0), outline, np.roll(outline, -1, axis=0)], axis=1)


def _covered(spans, engine, reach) -> np.ndarray:
    """(n,) bool per loop (its spanning triangles (t, 3, 3) in ``spans``): a surface lies within
    ``reach`` (m) of every sample point of them (then the loop is a loose polygon's outline or an
    open side resting on a surface, not a gap)."""
    from radiosity.scene.geometry import subtriangle_centroids

    out = np.ones(len(spans), dtype=bool)
    if not spans:
        return out
    bary = subtriangle_centroids(COVER_POINTS)
    tris = np.concatenate(spans)
    loop = np.repeat(np.arange(len(spans)), [len(t) for t in spans])
    e1, e2 = tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    n = np.cross(e1, e2)
    size = np.linalg.norm(n, axis=1)
    flat = size > 0  # a sliver of a fan has no inside to test
    tris, loop, e1, e2, n = tris[flat], loop[flat], e1[flat], e2[flat], n[flat] / size[flat, None]
    pts = (tris[:, None, 0] + bary[None, :, 0:1] * e1[:, None] + bary[None, :, 1:2] * e2[:, None]).reshape(-1, 3)
    n = np.repeat(n, len(bary), axis=0)
    hits = engine.intersect(pts + reach * n, -n, tmax=2.0 * reach)
    missed = np.repeat(loop, len(bary))[~hits.hit]
    out[missed] = False
    return out


# ------------------------------------------------------------------------------------------
# compiled kernels (vectors as 3-tuples: no allocation in the loops)


@numba.njit(cache=True, inline="always")
def _row(m, i):  # pragma: no cover - compiled
    return (m[i, 0], m[i, 1], m[i, 2])


@numba.njit(cache=True, inline="always")
def _sample_linear(u, a, b):  # pragma: no cover - compiled
    """x in [0, 1] with density proportional to (1 - x) a + x b (a, b >= 0, not both 0)."""
    if u == 0.0 and a == 0.0:
        return 0.0
    x = u * (a + b) / (a + math.sqrt((1.0 - u) * a * a + u * b * b))
    return min(x, 1.0)


@numba.njit(cache=True, inline="always")
def _bilinear_pdf(x, y, w0, w1, w2, w3):  # pragma: no cover - compiled
    return 4.0 * ((1 - x) * (1 - y) * w0 + x * (1 - y) * w1 + (1 - x) * y * w2 + x * y * w3) / (w0 + w1 + w2 + w3)


@numba.njit(cache=True, inline="always")
def _hit_distance(x, w, tris, k):  # pragma: no cover - compiled
    """Distance t > 0 along the ray x + t w (unit w) to triangle k of tris (K, 3, 3), or -1
    where it misses (Moller-Trumbore, edges in)."""
    v0 = (tris[k, 0, 0], tris[k, 0, 1], tris[k, 0, 2])
    e1 = (tris[k, 1, 0] - v0[0], tris[k, 1, 1] - v0[1], tris[k, 1, 2] - v0[2])
    e2 = (tris[k, 2, 0] - v0[0], tris[k, 2, 1] - v0[1], tris[k, 2, 2] - v0[2])
    p = cross3(w, e2)
    det = dot3(e1, p)
    if det == 0.0:
        return -1.0
    inv = 1.0 / det
    s = sub3(x, v0)
    u = dot3(s, p) * inv
    if u < 0.0 or u > 1.0:
        return -1.0
    q = cross3(s, e1)
    v = dot3(w, q) * inv
    if v < 0.0 or u + v > 1.0:
        return -1.0
    t = dot3(e2, q) * inv
    return t if t > 0.0 else -1.0


@numba.njit(cache=True, inline="always")
def _plane_distance(x, w, tris, k):  # pragma: no cover - compiled
    """Distance along x + t w to the plane of triangle k (the ray is known to cross it)."""
    v0 = (tris[k, 0, 0], tris[k, 0, 1], tris[k, 0, 2])
    n = cross3((tris[k, 1, 0] - v0[0], tris[k, 1, 1] - v0[1], tris[k, 1, 2] - v0[2]),
               (tris[k, 2, 0] - v0[0], tris[k, 2, 1] - v0[1], tris[k, 2, 2] - v0[2]))
    den = dot3(w, n)
    return dot3(sub3(v0, x), n) / den if den != 0.0 else 0.0


@numba.njit(cache=True)
def _clipped(x, n, tris, min_omega, sub, sub_omega, sub_owner, active):  # pragma: no cover - compiled
    """Clip each triangle to the half-space above (x, n), fan the rest: fills sub (s, 3, 3) with
    the unit vectors from x to the corners of the pieces, sub_omega (s,), sub_owner (s,) (the
    triangle of each piece) and active (K,) for the triangles subtending at least min_omega;
    returns s."""
    s = 0
    poly = np.empty((4, 3))
    for k in range(tris.shape[0]):
        active[k] = False
        h0 = (tris[k, 0, 0] - x[0]) * n[0] + (tris[k, 0, 1] - x[1]) * n[1] + (tris[k, 0, 2] - x[2]) * n[2]
        h1 = (tris[k, 1, 0] - x[0]) * n[0] + (tris[k, 1, 1] - x[1]) * n[1] + (tris[k, 1, 2] - x[2]) * n[2]
        h2 = (tris[k, 2, 0] - x[0]) * n[0] + (tris[k, 2, 1] - x[1]) * n[1] + (tris[k, 2, 2] - x[2]) * n[2]
        if h0 <= 0.0 and h1 <= 0.0 and h2 <= 0.0:
            continue
        m = 0
        for j in range(3):
            jn = (j + 1) % 3
            hj = h0 if j == 0 else (h1 if j == 1 else h2)
            hn = h0 if jn == 0 else (h1 if jn == 1 else h2)
            if hj >= 0.0:
                for c in range(3):
                    poly[m, c] = tris[k, j, c] - x[c]
                m += 1
            if (hj >= 0.0) != (hn >= 0.0):
                f = hj / (hj - hn)
                for c in range(3):
                    poly[m, c] = tris[k, j, c] + f * (tris[k, jn, c] - tris[k, j, c]) - x[c]
                m += 1
        if m < 3:
            continue
        ok = True
        for j in range(m):
            if poly[j, 0] == 0.0 and poly[j, 1] == 0.0 and poly[j, 2] == 0.0:
                ok = False
        if not ok:
            continue
        total = 0.0
        first = s
        a = unit3(_row(poly, 0))
        for j in range(1, m - 1):
            b = unit3(_row(poly, j))
            c = unit3(_row(poly, j + 1))
            om = abs(unit_solid_angle(a, b, c))
            if om > 0.0:
                for r in range(3):
                    sub[s, 0, r] = a[r]
                    sub[s, 1, r] = b[r]
                    sub[s, 2, r] = c[r]
                sub_omega[s] = om
                sub_owner[s] = k
                total += om
                s += 1
        if total < min_omega:
            s = first
        else:
            active[k] = True
    return s


@numba.njit(cache=True)
def _portal_samples(points, normals, tris, opening, n_open, u, min_omega, dirs, weight):  # pragma: no cover - compiled
    """For each point i: directions dirs[i] (n, 3) through its portals from the jittered
    uniforms u[i] (n, 2), and their weights (n,) cos / (n pdf) (module doc); weight 0 where a
    point sees no portal."""
    k_tris = tris.shape[0]
    n_s = u.shape[1]
    sub = np.empty((2 * k_tris, 3, 3))
    sub_omega = np.empty(2 * k_tris)
    sub_owner = np.empty(2 * k_tris, dtype=np.int64)
    active = np.zeros(k_tris, dtype=np.bool_)
    mass = np.empty(2 * k_tris)
    setup = np.empty((2 * k_tris, 8))
    cosw = np.empty((2 * k_tris, 3))
    act = np.empty(k_tris, dtype=np.int64)
    open_omega = np.empty(n_open)
    density = np.empty(n_open)  # P_j / Omega_j: the pdf (per sr) over opening j
    for i in range(points.shape[0]):
        xp = _row(points, i)
        nrm = _row(normals, i)
        for q in range(n_s):
            weight[i, q] = 0.0
            dirs[i, q, 0] = nrm[0]
            dirs[i, q, 1] = nrm[1]
            dirs[i, q, 2] = nrm[2]
        s = _clipped(xp, nrm, tris, min_omega, sub, sub_omega, sub_owner, active)
        if s == 0:
            continue
        open_omega[:] = 0.0
        for j in range(s):
            open_omega[opening[sub_owner[j]]] += sub_omega[j]
        total = 0.0
        seen = 0
        for o in range(n_open):
            total += open_omega[o]
            if open_omega[o] > 0.0:
                seen += 1
        if total <= 0.0:
            continue
        for o in range(n_open):
            if open_omega[o] > 0.0:
                density[o] = (0.5 * open_omega[o] / total + 0.5 / seen) / open_omega[o]
            else:
                density[o] = 0.0
        n_act = 0
        for k in range(k_tris):
            if active[k]:
                act[n_act] = k
                n_act += 1
        for j in range(s):
            mass[j] = density[opening[sub_owner[j]]] * sub_omega[j]
            a, b, c = _row(sub[j], 0), _row(sub[j], 1), _row(sub[j], 2)
            st = triangle_setup(a, b, c)
            setup[j, 0], setup[j, 1], setup[j, 2], setup[j, 3], setup[j, 4] = st[0], st[1], st[2], st[3], st[4]
            setup[j, 5], setup[j, 6], setup[j, 7] = st[5][0], st[5][1], st[5][2]
            # the receiver's cosine at the corners, bilinear over Arvo's square: (u0, u1) = (0, 0)
            # and (1, 0) map to b, (0, 1) to a, (1, 1) to c
            cosw[j, 0] = max(COS_FLOOR, dot3(b, nrm))
            cosw[j, 1] = max(COS_FLOOR, dot3(a, nrm))
            cosw[j, 2] = max(COS_FLOOR, dot3(c, nrm))
        for q in range(n_s):
            target = u[i, q, 0]
            j = 0
            acc = 0.0
            while j < s - 1 and acc + mass[j] <= target:
                acc += mass[j]
                j += 1
            u0 = min(1.0, max(0.0, (target - acc) / mass[j]))
            w0, w2, w3 = cosw[j, 0], cosw[j, 1], cosw[j, 2]
            y = _sample_linear(u[i, q, 1], w0 + w0, w2 + w3)
            x = _sample_linear(u0, (1 - y) * w0 + y * w2, (1 - y) * w0 + y * w3)
            st = (setup[j, 0], setup[j, 1], setup[j, 2], setup[j, 3], setup[j, 4],
                  (setup[j, 5], setup[j, 6], setup[j, 7]))
            w = triangle_map(_row(sub[j], 0), _row(sub[j], 1), st, x, y)
            own = sub_owner[j]
            t_own = _plane_distance(xp, w, tris, own)
            first = True
            for r in range(n_act):
                k = act[r]
                if k != own:
                    t = _hit_distance(xp, w, tris, k)
                    if t > 0.0 and (t < t_own * (1.0 - TIE) or (t <= t_own * (1.0 + TIE) and k < own)):
                        first = False
                        break
            cos = dot3(w, nrm)
            dirs[i, q, 0] = w[0]
            dirs[i, q, 1] = w[1]
            dirs[i, q, 2] = w[2]
            if first and cos > 0.0:
                pdf = density[opening[own]] * _bilinear_pdf(x, y, w0, w0, w2, w3)
                weight[i, q] = cos / (n_s * pdf)


@numba.njit(cache=True)
def _in_portals(points, normals, dirs, tris, min_omega, out):  # pragma: no cover - compiled
    """out[i, q]: direction dirs[i, q] from points[i] lies in one of the point's portals."""
    k_tris = tris.shape[0]
    sub = np.empty((2 * k_tris, 3, 3))
    sub_omega = np.empty(2 * k_tris)
    sub_owner = np.empty(2 * k_tris, dtype=np.int64)
    active = np.zeros(k_tris, dtype=np.bool_)
    for i in range(points.shape[0]):
        x = _row(points, i)
        s = _clipped(x, _row(normals, i), tris, min_omega, sub, sub_omega, sub_owner, active)
        for q in range(dirs.shape[1]):
            out[i, q] = False
            if s == 0:
                continue
            w = (dirs[i, q, 0], dirs[i, q, 1], dirs[i, q, 2])
            for k in range(k_tris):
                if active[k] and _hit_distance(x, w, tris, k) > 0.0:
                    out[i, q] = True
                    break


def portal_samples(points, normals, portals: Portals, u) -> tuple[np.ndarray, np.ndarray]:
    """Directions through the portals from points (m, 3) m with unit normals (m, 3), one per
    uniform pair u (m, n, 2): (dirs (m, n, 3) unit, weights (m, n) sr, the estimator's
    Omega / (n c) cos theta: sum_q weight L(dir) V(dir) is the portals' part of the irradiance)."""
    points = np.ascontiguousarray(points, dtype=np.float64)
    normals = np.ascontiguousarray(normals, dtype=np.float64)
    u = np.ascontiguousarray(u, dtype=np.float64)
    m, n = u.shape[:2]
    dirs = np.empty((m, n, 3))
    weight = np.empty((m, n))
    _portal_samples(points, normals, np.ascontiguousarray(portals.triangles), portals.opening,
                    len(portals.kind), u, MIN_SOLID_ANGLE, dirs, weight)
    return dirs, weight


def in_portals(points, normals, dirs, portals: Portals) -> np.ndarray:
    """(m, n) bool: directions dirs (m, n, 3) from points (m, 3) with normals (m, 3) that lie in
    a portal of the point (the directions `portal_samples` covers)."""
    out = np.zeros(dirs.shape[:2], dtype=bool)
    if not portals.any or not dirs.size:
        return out
    _in_portals(np.ascontiguousarray(points, dtype=np.float64), np.ascontiguousarray(normals, dtype=np.float64),
                np.ascontiguousarray(dirs, dtype=np.float64), np.ascontiguousarray(portals.triangles),
                MIN_SOLID_ANGLE, out)
    return out
