"""Ray-cast form factors with Embree: the fallback where no GL context can be made, and the
cross-check of the hemicube (and, on a software rasterizer, the faster of the two).

For each element, N rays start at stratified points on the element (so the row is the
area-averaged form factor, not the centroid's) in stratified cosine-weighted directions; the patch
each ray hits first gets 1/N. A cosine-weighted ray density is exactly the form-factor kernel, so
F[e, p] is the fraction of rays landing on p. Rays that hit the back of a patch count towards the
element's back fraction (an element inside furniture sees nothing else).

Seeds are derived from the element index (one stream per block of SEED_BLOCK elements, and rows
are handed out in whole blocks), so a row is reproducible whatever the chunking: in one process,
or on a dask cluster (``client``).
"""

from __future__ import annotations

import math
import time

import numpy as np
from numba import njit

from radiosity.scene import tolerances
from raytrace.optics.frame import frame_scalar
from raytrace.sampling import cosine_direction

#: rays traced per batch (bounds memory: about 100 bytes a ray)
BATCH_RAYS = 1 << 20
#: elements sharing one random stream; chunks of rows are whole blocks
SEED_BLOCK = 64


def _element_samples(mesh, elems, n_rays, rng, offset=0.0, out=None):
    """Origins (k*n, 3) on the elements, lifted ``offset`` metres along their normals, and world
    directions (k*n, 3), stratified; written into ``out`` (two such float64 arrays) where given.

    The random numbers are drawn here, in one fixed order per stream (the strata's fill-in cells,
    the directions' jitter u then v, the positions' permutation of the strata, their jitter u
    then v); `_element_rays` maps them to rays."""
    k = len(elems)
    side = int(math.isqrt(n_rays))
    n_strat = side * side
    # stratified (u, v) for directions, an independent stratified set for positions
    cells = np.arange(n_rays)
    cell = np.where(cells < n_strat, cells, rng.integers(0, n_strat, size=n_rays))
    ju, jv = rng.random((k, n_rays)), rng.random((k, n_rays))
    perm = rng.permuted(np.tile(cell, (k, 1)), axis=1)
    pu, pv = rng.random((k, n_rays)), rng.random((k, n_rays))
    corners = mesh.elem_corners[elems]
    origins, dirs = out if out is not None else (np.empty((k * n_rays, 3)), np.empty((k * n_rays, 3)))
    _element_rays(cell, ju, jv, perm, pu, pv, side, mesh.vertices, corners,
                  np.ascontiguousarray(mesh.elem_normal[elems], dtype=np.float64), float(offset),
                  origins.reshape(k, n_rays, 3), dirs.reshape(k, n_rays, 3))
    return origins, dirs


@njit(cache=True, nogil=True)
def _element_rays(cell, ju, jv, perm, pu, pv, side, vertices, corners, normals, offset,
                  origins, dirs):  # pragma: no cover - compiled
    """The rays of k elements from their random numbers (`_element_samples`), in place.

    cell (n,) int64: ray j's direction stratum; perm (k, n) int64: its position stratum; ju, jv,
    pu, pv (k, n) float64 uniform jitters; side: strata per axis; vertices (v, 3) metres; corners
    (k, 4) int (-1: a triangle); normals (k, 3) unit; offset: metres off the surface.
    origins, dirs (k, n, 3) float64 out. A parallelogram's point is ``a + s (b - a) + t (d - a)``,
    a triangle's ``a + s ((b - a) + t (c - b))`` with ``s = sqrt(u)``; a direction is the
    cosine-weighted `cosine_direction` in the normal's `frame_scalar` frame."""
    for e in range(corners.shape[0]):
        a = vertices[corners[e, 0]]
        b = vertices[corners[e, 1]]
        quad = corners[e, 3] >= 0
        e2 = vertices[corners[e, 3]] - a if quad else vertices[corners[e, 2]] - b
        e1 = b - a
        nx, ny, nz = normals[e, 0], normals[e, 1], normals[e, 2]
        tx, ty, tz, bx, by, bz = frame_scalar(nx, ny, nz)
        for j in range(cell.shape[0]):
            px = (perm[e, j] % side + pu[e, j]) / side
            t = (perm[e, j] // side + pv[e, j]) / side
            for c in range(3):
                if quad:
                    p = a[c] + px * e1[c] + t * e2[c]
                else:
                    p = a[c] + math.sqrt(px) * (e1[c] + t * e2[c])
                origins[e, j, c] = p + offset * normals[e, c]
            u = (cell[j] % side + ju[e, j]) / side
            v = (cell[j] // side + jv[e, j]) / side
            x, y, z = cosine_direction(u, v)
            dirs[e, j, 0] = x * tx + y * bx + z * nx
            dirs[e, j, 1] = x * ty + y * by + z * ny
            dirs[e, j, 2] = x * tz + y * bz + z * nz


@njit(cache=True)
def _count(patch_of_ray, back, n_rays, n_elems, n_patches, scratch, touched,
           out_indptr, out_indices, out_values, out_back):
    """Per element, the fraction of its rays ending on each patch (sorted CSR pieces)."""
    w = 1.0 / n_rays
    nnz = 0
    out_indptr[0] = 0
    for e in range(n_elems):
        nt = 0
        nb = 0
        for r in range(e * n_rays, (e + 1) * n_rays):
            if back[r]:
                nb += 1
                continue
            p = patch_of_ray[r]
            if p < 0:
                continue
            if scratch[p] == 0.0:
                touched[nt] = p
                nt += 1
            scratch[p] += w
        ids = np.sort(touched[:nt])
        for k in range(nt):
            out_indices[nnz] = ids[k]
            out_values[nnz] = scratch[ids[k]]
            scratch[ids[k]] = 0.0
            nnz += 1
        out_indptr[e + 1] = nnz
        out_back[e] = nb * w
    return nnz


class RaycastWorker:
    """An Embree scene of ``mesh``'s patches; ``rows(elems (k,) int64)`` returns (indptr,
    indices, values, back, stats) for those elements (see `raycast_rows`)."""

    def __init__(self, mesh, n_rays, threads, seed, specular, max_depth, min_weight):
        from raytrace.intersect import Intersector

        self.mesh, self.n_rays, self.seed = mesh, int(n_rays), seed
        self.specular = specular if specular is not None and specular.any else None
        self.max_depth, self.min_weight = max_depth, min_weight
        self.triangles, self.tri_patch = mesh.patch_triangles()
        self.engine = Intersector(self.triangles, threads=threads)
        self.offset = tolerances.SURFACE_OFFSET * mesh.diagonal
        self.scratch = np.zeros(mesh.n_patches)
        self.touched = np.zeros(mesh.n_patches, dtype=np.int64)
        n_threads = getattr(self.engine, "threads", threads)
        self.name = f"Embree (embreex), {n_threads} threads"

    def samples(self, elems):
        """Origins (``offset`` off the surface) and directions (len(elems) * n_rays, 3), one random
        stream per SEED_BLOCK consecutive elements: a block is always drawn whole and the rows
        asked for picked from it, so a subset of the elements (a zone's, ascending) gets the same
        rays as the whole mesh's run (whose chunks are whole blocks)."""
        n = self.n_rays
        blocks = elems // SEED_BLOCK
        cuts = np.flatnonzero(np.diff(blocks)) + 1
        origins, dirs = np.empty((len(elems) * n, 3)), np.empty((len(elems) * n, 3))
        at = 0
        for e in np.split(elems, cuts):
            b = int(e[0] // SEED_BLOCK)
            full = np.arange(b * SEED_BLOCK, min((b + 1) * SEED_BLOCK, self.mesh.n_elements))
            rng = np.random.default_rng([self.seed, b])
            rows = slice(at * n, (at + len(e)) * n)
            if len(e) == len(full) and np.all(e == full):  # the whole block: drawn in place
                _element_samples(self.mesh, full, n, rng, self.offset, out=(origins[rows], dirs[rows]))
            else:
                o, d = _element_samples(self.mesh, full, n, rng, self.offset)
                pick = ((e - full[0])[:, None] * n + np.arange(n)).ravel()
                origins[rows], dirs[rows] = o[pick], d[pick]
            at += len(e)
        return origins, dirs

    def rows(self, elems):
        mesh, n_rays, npatch = self.mesh, self.n_rays, self.mesh.n_patches
        t_start = time.perf_counter()
        per_batch = max(SEED_BLOCK, BATCH_RAYS // n_rays // SEED_BLOCK * SEED_BLOCK)
        indptr, indices, values = [np.zeros(1, np.int64)], [], []
        back = np.zeros(len(elems))
        t_trace = 0.0
        for start in range(0, len(elems), per_batch):
            sel = elems[start:start + per_batch]
            k = len(sel)
            origins, dirs = self.samples(sel)
            t0 = time.perf_counter()
            if self.specular is not None:
                from radiosity.formfactors.ray_trees import trace_tree

                owner = np.repeat(np.arange(k), n_rays)
                ae, ap, aw, be = trace_tree(self.engine, self.tri_patch, mesh.patch_normal,
                                            self.specular, origins, dirs, owner, 1.0 / n_rays,
                                            self.offset, self.max_depth, self.min_weight,
                                            deposit="received")
                t_trace += time.perf_counter() - t0
                key = ae * npatch + ap
                uniq, inv = np.unique(key, return_inverse=True)
                val = np.bincount(inv, weights=aw)
                rows = uniq // npatch
                indptr.append(np.searchsorted(rows, np.arange(1, k + 1)) + indptr[-1][-1])
                indices.append((uniq % npatch).astype(np.int32))
                values.append(val.astype(np.float32))
                back[start:start + k] = np.bincount(be, minlength=k) / n_rays
                continue
            hits = self.engine.intersect(origins, dirs)
            t_trace += time.perf_counter() - t0
            patch_of_ray = np.where(hits.triangle >= 0, self.tri_patch[np.maximum(hits.triangle, 0)], -1)
            cap = int(min(k * n_rays, k * npatch))
            o_ptr = np.zeros(k + 1, np.int64)
            o_idx = np.zeros(cap, np.int32)
            o_val = np.zeros(cap, np.float64)
            o_back = np.zeros(k)
            nnz = _count(patch_of_ray, hits.backface, n_rays, k, npatch, self.scratch,
                         self.touched, o_ptr, o_idx, o_val, o_back)
            indptr.append(o_ptr[1:] + indptr[-1][-1])
            indices.append(o_idx[:nnz])
            values.append(o_val[:nnz].astype(np.float32))
            back[start:start + k] = o_back
        stats = {"renderer": self.name, "rays": int(len(elems) * n_rays), "trace_seconds": t_trace,
                 "busy_seconds": time.perf_counter() - t_start}
        return (np.concatenate(indptr), np.concatenate([np.zeros(0, np.int32)] + indices),
                np.concatenate([np.zeros(0, np.float32)] + values), back, stats)

    def release(self):
        self.engine = None


def raycast_rows(mesh, n_rays, *, workers=1, progress=False, seed=0, specular=None,
                 max_depth=8, min_weight=1e-3, client=None, elements=None):
    """(indptr, indices, values, back, stats) of ray-cast rows for every element of ``mesh``
    (or for ``elements`` (k,) int64 only, in their order, seeded as in the whole mesh).

    n_rays : rays per element; workers : Embree threads (in this process).
    specular : radiosity.scene.materials.SpecularPatches or None: with mirrors or panes in the scene,
    the rows are extended form factors built from ray trees (depth ``max_depth``, branches
    below ``min_weight`` of a primary ray dropped).
    client : a dask.distributed Client: the rows are split over its workers (each builds its own
    Embree scene once); the matrix is the same as in one process (seeds per element block).
    """
    from radiosity.formfactors.parallel import run_rows

    args = (mesh, n_rays, workers if client is None else None, seed, specular, max_depth, min_weight)
    # in this process Embree's threads do the splitting: one row computer, no pool
    rows = np.arange(mesh.n_elements, dtype=np.int64) if elements is None else np.asarray(elements, np.int64)
    out = run_rows(RaycastWorker, args, (rows,), workers=1,
                   progress=progress, label="rays", client=client, align=SEED_BLOCK)
    stats = out[4]
    t_trace = float(stats.pop("trace_seconds", 0.0)) or stats["busy_seconds"]
    stats["trace_seconds"] = t_trace
    stats["mrays_per_second"] = len(rows) * n_rays / t_trace / 1e6 if t_trace > 0 else 0.0
    if client is None:
        stats["rows_ran_on"] = {"where": "local", "processes": 1, "threads": workers}
    return out
