"""Conforming Delaunay triangulation of a planar polygon whose mesh must follow imprinted lines.

A block standing askew on a floor leaves its footprint, a rotated rectangle, in the floor's plane.
A tensor grid cannot follow those lines, and an element lying half under the block averages the
lit floor with the dark contact strip beside it. Such polygons are triangulated here so that every
outline edge and every imprinted segment is a union of triangle edges.

The points: the outline's corners, the imprint segments' ends and crossings, every constraint
edge (outline and imprint) cut into equal pieces no longer than the spacing h, and a triangular
lattice of spacing h inside, kept more than h/2 from every constraint edge (so a piece's
diametral circle holds no lattice point and the piece is a Delaunay edge). scipy's Delaunay
triangulates them; a piece still missing gets its midpoint, a triangle above the area limit the
midpoint of its longest edge, and the points are triangulated again until neither happens
(Ruppert's refinement, without his angle bound: the lattice already gives near-equilateral
triangles).

Everything is in 2-D polygon coordinates, metres; triangles are counter-clockwise.
"""

from __future__ import annotations

import math

import numpy as np

from radiosity.scene.geometry import inside_polygon

#: the lattice is spaced so its equilateral triangles fill this fraction of the area limit (the
#: larger triangles where it meets a constraint edge are split)
LATTICE_FILL = 0.95
#: lattice points closer than this (times the spacing) to a constraint edge are left out
CLEARANCE = 0.55
MAX_ROUNDS = 60


def conforming_triangles(outline: np.ndarray, segments: list, max_area: float, tol: float) -> np.ndarray:
    """Triangles (nt, 3, 2) float64, counter-clockwise, each of area <= max_area (m2), covering
    the simple polygon ``outline`` (k, 2) and having every outline edge and every segment of
    ``segments`` ((2, 2) arrays, already clipped to the polygon by `clip_segments`) among the
    unions of their edges. ``tol`` (m): points this close are one point."""
    h = math.sqrt(4.0 * LATTICE_FILL * max_area / math.sqrt(3.0))
    pieces = _split_at_crossings([(outline[i], outline[(i + 1) % len(outline)]) for i in range(len(outline))]
                                 + list(segments), tol)
    points, edges = _sample_edges(pieces, h, tol)
    lattice = _lattice(outline, h)
    if len(lattice):
        lattice = lattice[inside_polygon(lattice, outline)]
        lattice = lattice[_clearance(lattice, points[edges[:, 0]], points[edges[:, 1]], h) > CLEARANCE * h]
    pts = np.concatenate([points, lattice])
    constraint = {(min(a, b), max(a, b)) for a, b in edges.tolist()}
    for _ in range(MAX_ROUNDS):
        tris = _delaunay(pts)
        cent = pts[tris].mean(axis=1)
        tris = tris[inside_polygon(cent, outline)]
        have = set()
        for a, b, c in tris.tolist():
            have.update({(min(a, b), max(a, b)), (min(b, c), max(b, c)), (min(a, c), max(a, c))})
        missing = [e for e in constraint if e not in have]
        area = _area(pts[tris])
        big = tris[area > max_area]
        if not missing and not len(big):
            break
        new = []
        for a, b in missing:
            m = len(pts) + len(new)
            new.append(0.5 * (pts[a] + pts[b]))
            constraint.discard((a, b))
            constraint.update({(min(a, m), max(a, m)), (min(m, b), max(m, b))})
        if len(big):  # the midpoint of a too-large triangle's longest edge (once per edge)
            t = pts[big]
            side = np.linalg.norm(t - np.roll(t, -1, axis=1), axis=2)
            k = np.argmax(side, axis=1)
            a, b = big[np.arange(len(big)), k], big[np.arange(len(big)), (k + 1) % 3]
            for a, b in np.unique(np.sort(np.stack([a, b], axis=1), axis=1), axis=0):
                new.append(0.5 * (pts[a] + pts[b]))
                if (a, b) in constraint:
                    m = len(pts) + len(new) - 1
                    constraint.discard((a, b))
                    constraint.update({(a, m), (m, b)})
        pts = np.concatenate([pts, np.array(new)])
    return pts[tris]


def clip_segments(outline: np.ndarray, segments: np.ndarray, tol: float) -> list:
    """The parts of ``segments`` (m, 2, 2) strictly inside ``outline`` (k, 2), off its boundary
    by more than ``tol`` (a wall's bottom edge on the floor's outline imprints nothing), each at
    least ``tol`` long: a list of (2, 2) arrays."""
    out = []
    starts, ends = outline, np.roll(outline, -1, axis=0)
    segments = np.asarray(segments, dtype=np.float64).reshape(-1, 2, 2)
    if len(segments) == 0:
        return out
    # most segments (a neighbour's edges, on the outline or outside it) cross no outline edge:
    # those are decided by their midpoint at once; the rest are cut where they cross
    a, b = segments[:, 0], segments[:, 1]
    d, e = (b - a)[:, None, :], (ends - starts)[None]
    den = _cross(d.transpose(2, 0, 1), e.transpose(2, 0, 1))
    w = (starts[None] - a[:, None, :]).transpose(2, 0, 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t, u = _cross(w, e.transpose(2, 0, 1)) / den, _cross(w, d.transpose(2, 0, 1)) / den
    solid = np.abs(den) > 1e-12 * np.linalg.norm(d, axis=2) * np.linalg.norm(e, axis=2)
    hit = solid & (t > 0) & (t < 1) & (u >= -1e-9) & (u <= 1 + 1e-9)
    crossing = hit.any(axis=1)
    length = np.linalg.norm(b - a, axis=1)
    mid = 0.5 * (a + b)
    simple = ~crossing & (length > tol)
    keep = simple & inside_polygon(mid, outline)
    keep[keep] = _distance_to_segments(mid[keep], starts, ends) > tol
    out.extend(np.array(sg) for sg in segments[keep])
    for i in np.flatnonzero(crossing):
        ts = np.concatenate([[0.0, 1.0], t[i][hit[i]]])
        ts.sort()
        for t0, t1 in zip(ts[:-1], ts[1:]):
            if (t1 - t0) * length[i] <= tol:
                continue
            piece = a[i] + np.array([[t0], [t1]]) * (b[i] - a[i])
            centre = piece.mean(axis=0)[None]
            if inside_polygon(centre, outline)[0] and _distance_to_segments(centre, starts, ends)[0] > tol:
                out.append(piece)
    return out


def _cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def _area(tri: np.ndarray) -> np.ndarray:
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    return 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])


def _delaunay(pts: np.ndarray) -> np.ndarray:
    """Counter-clockwise triangles (nt, 3) int64 of the Delaunay triangulation, without slivers
    of zero area (cocircular lattice points)."""
    from scipy.spatial import Delaunay  # scipy.spatial: ~0.4 s of imports, only where a polygon is imprinted

    tris = Delaunay(pts).simplices.astype(np.int64)
    area = _area(pts[tris])
    flip = area < 0
    tris[flip] = tris[flip][:, [0, 2, 1]]
    scale = float(np.ptp(pts, axis=0).max()) ** 2
    return tris[np.abs(area) > 1e-12 * scale]


def _clearance(p: np.ndarray, a: np.ndarray, b: np.ndarray, h: float) -> np.ndarray:
    """(m,) distance from each point (m, 2) to the nearest of the segments a[i]-b[i] (each no
    longer than h), where that is below h; h elsewhere. Only the segments whose midpoint lies
    within 1.5 h are looked at, so memory stays linear in the points."""
    out = np.full(len(p), h)
    if len(a) == 0 or len(p) == 0:
        return out
    from scipy.spatial import cKDTree

    pairs = cKDTree(p).query_ball_tree(cKDTree(0.5 * (a + b)), 1.5 * h)
    i = np.repeat(np.arange(len(p)), [len(x) for x in pairs])
    if len(i) == 0:
        return out
    j = np.concatenate([np.asarray(x, dtype=np.int64) for x in pairs])
    d = b[j] - a[j]
    t = np.clip(((p[i] - a[j]) * d).sum(axis=1) / np.maximum((d * d).sum(axis=1), 1e-300), 0.0, 1.0)
    dist = np.linalg.norm(p[i] - (a[j] + t[:, None] * d), axis=1)
    np.minimum.at(out, i, dist)
    return out


def _distance_to_segments(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(m,) distance from each point (m, 2) to the nearest segment a[i]-b[i] ((s, 2) each)."""
    if len(a) == 0:
        return np.full(len(p), np.inf)
    d = b - a
    dd = np.maximum((d * d).sum(axis=1), 1e-300)
    t = np.clip(((p[:, None, :] - a[None]) * d[None]).sum(axis=2) / dd[None], 0.0, 1.0)
    q = a[None] + t[..., None] * d[None]
    return np.sqrt(((p[:, None, :] - q) ** 2).sum(axis=2)).min(axis=1)


def _split_at_crossings(pieces: list, tol: float) -> list:
    """Cut every segment where another crosses it or ends on it, and drop repeats: what is left
    meets only at shared ends (two coincident edges, a block face's and its neighbour's, are one)."""
    out, seen = [], set()
    for i, (a, b) in enumerate(pieces):
        d = b - a
        length = float(np.linalg.norm(d))
        if length <= tol:
            continue
        ts = [0.0, 1.0]
        for j, (p, q) in enumerate(pieces):
            if i == j:
                continue
            e = q - p
            den = _cross(d, e)
            if abs(den) > 1e-12 * length * np.linalg.norm(e):
                t, u = _cross(p - a, e) / den, _cross(p - a, d) / den
                if 0.0 < t < 1.0 and -1e-9 <= u <= 1.0 + 1e-9:
                    ts.append(float(t))
            for r in (p, q):  # an end of the other lying on this one (a T, or a collinear overlap)
                t = float((r - a) @ d) / length**2
                if 0.0 < t < 1.0 and abs(_cross(d, r - a)) / length <= tol:
                    ts.append(t)
        ts.sort()
        for t0, t1 in zip(ts[:-1], ts[1:]):
            if (t1 - t0) * length <= tol:
                continue
            s0, s1 = a + t0 * d, a + t1 * d
            key = tuple(sorted([tuple(np.round(s0 / tol).astype(np.int64)), tuple(np.round(s1 / tol).astype(np.int64))]))
            if key not in seen:
                seen.add(key)
                out.append((s0, s1))
    return out


def _sample_edges(pieces: list, h: float, tol: float):
    """Points (n, 2) on the pieces, each cut into equal parts no longer than h, and the parts as
    index pairs (e, 2) int64; ends within ``tol`` of each other are merged."""
    pts, pairs = [], []
    for a, b in pieces:
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / h - 1e-9))
        base = len(pts)
        pts.extend(a + (b - a) * (k / n) for k in range(n + 1))
        pairs.extend((base + k, base + k + 1) for k in range(n))
    pts = np.array(pts)
    # merge coincident points, the first of a cluster standing for it
    from scipy.spatial import cKDTree

    groups = cKDTree(pts).query_ball_point(pts, tol)
    rep = np.array([min(g) for g in groups])
    keep, index = np.unique(rep, return_inverse=True)
    pairs = index[np.array(pairs)]
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    return pts[keep], np.unique(np.sort(pairs, axis=1), axis=0)


def _lattice(outline: np.ndarray, h: float) -> np.ndarray:
    """A triangular lattice of spacing h over the outline's bounding box (m, 2), jittered by a
    thousandth of h so that no four points are exactly cocircular."""
    lo, hi = outline.min(axis=0), outline.max(axis=0)
    dy = h * math.sqrt(3.0) / 2.0
    rows = np.arange(lo[1] + 0.5 * dy, hi[1], dy)
    pts = []
    for r, y in enumerate(rows):
        x = np.arange(lo[0] + (0.25 if r % 2 == 0 else 0.75) * h, hi[0], h)
        pts.append(np.stack([x, np.full(len(x), y)], axis=1))
    if not pts:
        return np.zeros((0, 2))
    pts = np.concatenate(pts)
    jitter = np.random.default_rng(0).uniform(-1e-3, 1e-3, size=pts.shape) * h
    return pts + jitter
