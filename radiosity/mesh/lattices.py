"""Lattices of patches and elements: a parallelogram as a tensor grid, a triangle as k^2 similar
triangles (each cut again into m^2 elements), and the pairing of a mesh file's triangles into
parallelograms that can be gridded.

Each mesher appends to a `radiosity.mesh.build.MeshBuilder` (vertices, element and patch corner
rows, one hemicube item per polygon). Lengths in metres, areas in m2; parameters along an edge
are in [0, 1].
"""

from __future__ import annotations

import math

import numpy as np

from radiosity.scene import tolerances
from radiosity.scene.geometry import polygon_normal_area


def is_parallelogram(poly: np.ndarray) -> bool:
    diag = np.linalg.norm(poly[2] - poly[0]) + np.linalg.norm(poly[3] - poly[1])
    return bool(np.linalg.norm(poly[0] + poly[2] - poly[1] - poly[3]) <= 1e-6 * diag)


def grid_counts(la: float, lb: float, max_area: float) -> tuple[int, int]:
    """Cells along two edges of lengths la, lb (m): cell area <= max_area and cells no more
    elongated than tolerances.MAX_ASPECT."""
    side = math.sqrt(max_area)
    na, nb = max(1, math.ceil(la / side - 1e-9)), max(1, math.ceil(lb / side - 1e-9))
    while (la / na) * (lb / nb) > max_area * (1 + 1e-9):
        if la / na >= lb / nb:
            na += 1
        else:
            nb += 1
    ratio = tolerances.MAX_ASPECT
    na = max(na, math.ceil(la / (ratio * lb / nb) - 1e-9))
    nb = max(nb, math.ceil(lb / (ratio * la / na) - 1e-9))
    return na, nb


def breakpoints(length: float, cuts, side: float) -> np.ndarray:
    """Patch boundaries along one edge, as parameters in [0, 1]: the imprint ``cuts`` (snapped
    away when closer than side/4 to another boundary) and then each interval cut into equal
    pieces no longer than ``side`` metres."""
    fixed = [0.0, 1.0]
    snap = 0.25 * side / length
    for c in sorted(cuts):
        if all(abs(c - f) > snap for f in fixed):
            fixed.append(c)
    fixed.sort()
    out = [0.0]
    for lo, hi in zip(fixed[:-1], fixed[1:]):
        n = max(1, math.ceil((hi - lo) * length / side - 1e-9))
        out.extend(lo + (hi - lo) * np.arange(1, n + 1) / n)
    return np.array(out)


def grid_quad(out, poly, max_patch, max_elem, surface, material, polygon, cuts=((), ())):
    """Mesh a parallelogram as a tensor grid of patches, each a grid of elements. ``cuts`` are
    parameters along the two edges where another surface touches this one (see `edge_cuts`)."""
    o, a, b = poly[0], poly[1] - poly[0], poly[3] - poly[0]
    la, lb = np.linalg.norm(a), np.linalg.norm(b)
    pa, pb = grid_counts(la, lb, max_patch)
    side_a, side_b = la / pa, lb / pb
    s_patch = breakpoints(la, cuts[0], side_a)
    t_patch = breakpoints(lb, cuts[1], side_b)
    ea, eb = grid_counts(side_a, side_b, max_elem)
    # element lattice: every patch interval cut into pieces no longer than the element side
    s_el, s_owner = element_breaks(s_patch, la, side_a / ea)
    t_el, t_owner = element_breaks(t_patch, lb, side_b / eb)
    na, nb = len(s_el) - 1, len(t_el) - 1
    grid = o + s_el[:, None, None] * a + t_el[None, :, None] * b  # (na+1, nb+1, 3)
    base = out.add_vertices(grid.reshape(-1, 3))

    def vid(i, j):
        return base + i * (nb + 1) + j

    npa, npb = len(s_patch) - 1, len(t_patch) - 1
    i, j = np.meshgrid(np.arange(na), np.arange(nb), indexing="ij")
    patch_of = s_owner[i] * npb + t_owner[j]
    order = np.argsort(patch_of.ravel(), kind="stable")  # elements patch by patch
    i, j = i.ravel()[order], j.ravel()[order]
    elem = np.stack([vid(i, j), vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1)], axis=1)
    # patch corners on the element lattice
    s_first = np.searchsorted(s_owner, np.arange(npa))
    s_last = np.searchsorted(s_owner, np.arange(npa), side="right")
    t_first = np.searchsorted(t_owner, np.arange(npb))
    t_last = np.searchsorted(t_owner, np.arange(npb), side="right")
    pi, pj = np.meshgrid(np.arange(npa), np.arange(npb), indexing="ij")
    pi, pj = pi.ravel(), pj.ravel()
    patch = np.stack([vid(s_first[pi], t_first[pj]), vid(s_last[pi], t_first[pj]),
                      vid(s_last[pi], t_last[pj]), vid(s_first[pi], t_last[pj])], axis=1)
    first = out.add_patches(patch)
    out.items.append(("quad", np.array(poly, dtype=np.float64), s_patch, t_patch, first))
    out.elems.append(elem)
    out.elem_patch.append(first + patch_of.ravel()[order])
    out.patch_info.append(np.tile([surface, material, polygon], (len(patch), 1)))


def element_breaks(breaks: np.ndarray, length: float, side: float):
    """Element breakpoints inside patch breakpoints; returns (params, owning patch per interval)."""
    params, owner = [0.0], []
    for k, (lo, hi) in enumerate(zip(breaks[:-1], breaks[1:])):
        n = max(1, math.ceil((hi - lo) * length / side - 1e-9))
        params.extend(lo + (hi - lo) * np.arange(1, n + 1) / n)
        owner.extend([k] * n)
    return np.array(params), np.array(owner, dtype=np.int64)


def grid_triangle(out, tri, max_patch, max_elem, surface, material, polygon, km=None):
    """Cut a triangle into k^2 similar patches, each into m^2 similar elements (``km`` = (k, m)
    where the caller fixes them, else the fewest that keep within the area limits)."""
    area = polygon_normal_area(tri)[1]
    k = max(1, math.ceil(math.sqrt(area / max_patch) - 1e-9))
    m = max(1, math.ceil(math.sqrt(area / (k * k) / max_elem) - 1e-9))
    if km is not None:
        k, m = km
    n = k * m
    # lattice points p(i, j) = v0 + i/n (v1 - v0) + j/n (v2 - v0), i + j <= n
    ii, jj = [], []
    for i in range(n + 1):
        for j in range(n + 1 - i):
            ii.append(i)
            jj.append(j)
    ii, jj = np.array(ii), np.array(jj)
    index = -np.ones((n + 1, n + 1), dtype=np.int64)
    index[ii, jj] = np.arange(len(ii))
    pts = tri[0] + (ii[:, None] / n) * (tri[1] - tri[0]) + (jj[:, None] / n) * (tri[2] - tri[0])
    base = out.add_vertices(pts)
    elems, cent = [], []
    for i in range(n):
        for j in range(n - i):
            elems.append([index[i, j], index[i + 1, j], index[i, j + 1], -1])
            cent.append(((3 * i + 1) / 3, (3 * j + 1) / 3))
            if i + j < n - 1:
                elems.append([index[i + 1, j], index[i + 1, j + 1], index[i, j + 1], -1])
                cent.append(((3 * i + 2) / 3, (3 * j + 2) / 3))
    elems = np.array(elems, dtype=np.int64)
    cent = np.array(cent) / m  # centroid in coarse lattice units
    ci, cj = np.floor(cent[:, 0]).astype(int), np.floor(cent[:, 1]).astype(int)
    up = (cent[:, 0] - ci) + (cent[:, 1] - cj) > 1.0
    # coarse triangles, numbered as the element loop above numbers fine ones
    coarse_id, patches = {}, []
    for i in range(k):
        for j in range(k - i):
            coarse_id[(i, j, False)] = len(patches)
            patches.append([index[i * m, j * m], index[(i + 1) * m, j * m], index[i * m, (j + 1) * m], -1])
            if i + j < k - 1:
                coarse_id[(i, j, True)] = len(patches)
                patches.append([index[(i + 1) * m, j * m], index[(i + 1) * m, (j + 1) * m],
                                index[i * m, (j + 1) * m], -1])
    patch_of = np.array([coarse_id[(a, b, bool(u))] for a, b, u in zip(ci, cj, up)])
    order = np.argsort(patch_of, kind="stable")
    elems = elems[order]
    elems[:, :3] += base
    patches = np.array(patches, dtype=np.int64)
    patches[:, :3] += base
    first = out.add_patches(patches)
    out.items.append(("tri", np.array(tri, dtype=np.float64), k, first))
    out.elems.append(elems)
    out.elem_patch.append(first + patch_of[order])
    out.patch_info.append(np.tile([surface, material, polygon], (len(patches), 1)))


def merge_parallelograms(polygons: list, material_ids: np.ndarray) -> list:
    """Pair up triangles of a mesh file that share an edge, lie in one plane, carry one material
    and together form a parallelogram (a CAD rectangle split in two): such pairs are meshed as
    grids, which avoids the slivers a thin rectangle's two triangles would give."""
    tris = [np.asarray(p) for p in polygons]
    out, used = [], [False] * len(tris)
    key = {}
    scale = max(float(np.ptp(np.concatenate(tris), axis=0).max()), 1e-30)

    def vkey(v):
        return tuple(np.round(v / scale * 1e7).astype(np.int64))

    for t, tri in enumerate(tris):
        if len(tri) != 3:
            continue
        for e in range(3):
            a, b = vkey(tri[e]), vkey(tri[(e + 1) % 3])
            key.setdefault((min(a, b), max(a, b)), []).append((t, e))
    for t, tri in enumerate(tris):
        if used[t]:
            continue
        if len(tri) == 3:
            n_t, _ = polygon_normal_area(tri)
            for e in range(3):
                a, b = vkey(tri[e]), vkey(tri[(e + 1) % 3])
                for s, f in key.get((min(a, b), max(a, b)), []):
                    if s == t or used[s] or material_ids[s] != material_ids[t]:
                        continue
                    other = tris[s]
                    n_s, _ = polygon_normal_area(other)
                    if np.dot(n_s, n_t) < 1 - 1e-9:
                        continue
                    # quad: tri[e+1], tri[e+2], tri[e], other's apex (opposite the shared edge)
                    quad = np.array([tri[(e + 1) % 3], tri[(e + 2) % 3], tri[e], other[(f + 2) % 3]])
                    if is_parallelogram(quad):
                        used[t] = used[s] = True
                        out.append((quad, int(material_ids[t])))
                        break
                if used[t]:
                    break
        if not used[t]:
            used[t] = True
            out.append((tri, int(material_ids[t])))
    return out
