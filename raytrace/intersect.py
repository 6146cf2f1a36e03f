"""Ray-triangle intersection on an Embree BVH (through the ``embreex`` bindings).

The ray engine's only geometric query: given rays, which triangle is hit first and how far away,
or is anything hit at all before a given distance. Everything outside this module is float64 and
metres; Embree works in float32, so the triangles and ray origins are shifted to the scene centre
before the conversion (this keeps the float32 rounding relative to the scene size, not to its
distance from the world origin), and the hit distance of every hit is recomputed in float64 from
the hit triangle's plane (except for grazing rays, ``|cos| < _GRAZING_COS``, which keep Embree's
float32 distance).

Conventions
-----------
* Directions need not be unit vectors; they are normalised, and every distance (``t``, ``tmin``,
  ``tmax``) is in metres along the ray.
* A triangle's normal is the right-hand normal ``(v1 - v0) x (v2 - v0)`` (counter-clockwise
  v0, v1, v2 seen from the front). A ray that hits the triangle from behind (``d . n > 0``) is a
  back-face hit; back faces are hit like front faces (no culling).
* Ray interval boundaries ``tmin``/``tmax`` are resolved in float32 (relative precision about
  1e-7 of the scene size): a surface within that distance of ``tmin`` or ``tmax`` may fall on
  either side.

This module never imports `radiosity`.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numba
import numpy as np

#: rays handed to Embree per batch (bounds the float32 copies and the result arrays)
CHUNK_RAYS = 1 << 20
#: below this many rays a batch is not split over threads
_MIN_RAYS_PER_THREAD = 4096
#: a hit whose |cos| between ray and triangle normal is below this keeps Embree's float32 distance
#: (the float64 plane intersection loses more than float32 precision for such grazing rays)
_GRAZING_COS = 1e-9


@dataclass(frozen=True)
class Hits:
    """The first hit along each ray.

    triangle : (m,) int64, index into the intersector's triangles, -1 for a miss
    t : (m,) float64, metres from the ray origin to the hit, ``inf`` for a miss
    backface : (m,) bool, the ray hit the side opposite the triangle's right-hand normal
        (False for a miss)
    """

    triangle: np.ndarray
    t: np.ndarray
    backface: np.ndarray

    @property
    def hit(self) -> np.ndarray:
        """(m,) bool, the ray hit something."""
        return self.triangle >= 0


@numba.njit(cache=True, nogil=True)
def _embree_rays(o, d, lo, hi, centre, o32, d32, far32):  # pragma: no cover - compiled
    """Fill Embree's float32 inputs for a block of b rays; False if a ray is invalid.

    o, d : (b, 3) float64 origins and directions (any length); lo, hi : (b,) tmin, tmax;
    centre : (3,) scene centre. Outputs: o32 (b, 3) the point at tmin relative to the centre,
    d32 (b, 3) unit directions, far32 (b,) ``max(tmax - tmin, 0)`` (Embree has no tnear here).
    """
    for i in range(o.shape[0]):
        length = np.sqrt(d[i, 0] ** 2 + d[i, 1] ** 2 + d[i, 2] ** 2)
        if not (length > 0.0 and np.isfinite(length)):
            return False
        for k in range(3):
            if not np.isfinite(o[i, k]):
                return False
            u = d[i, k] / length
            o32[i, k] = (o[i, k] - centre[k]) + lo[i] * u
            d32[i, k] = u
        far32[i] = max(hi[i] - lo[i], 0.0)
    return True


@numba.njit(cache=True, nogil=True)
def _first_hits(o, d, lo, hi, centre, prim, normal, offset,
                triangle, t, backface):  # pragma: no cover - compiled
    """Turn Embree's primitive ids for a block of b rays into hits.

    The distance is recomputed in float64 from the hit triangle's plane (``normal`` (n, 3) unit
    normals, ``offset`` (n,) plane offsets relative to ``centre``) and clamped into [lo, hi].
    Writes triangle (b,) int64, t (b,), backface (b,); t is NaN for a grazing hit, whose
    distance the caller takes from Embree.
    """
    for i in range(o.shape[0]):
        p = prim[i]
        if p < 0 or hi[i] < lo[i]:
            triangle[i] = -1
            t[i] = np.inf
            backface[i] = False
            continue
        length = np.sqrt(d[i, 0] ** 2 + d[i, 1] ** 2 + d[i, 2] ** 2)
        dn = 0.0
        on = 0.0
        for k in range(3):
            dn += d[i, k] * normal[p, k]
            on += (o[i, k] - centre[k]) * normal[p, k]
        dn /= length
        triangle[i] = p
        if abs(dn) > _GRAZING_COS:
            t[i] = min(max((offset[p] - on) / dn, lo[i]), hi[i])
        else:
            t[i] = np.nan
        backface[i] = dn > 0.0


class Intersector:
    """Embree BVH over triangles.

    Parameters
    ----------
    triangles : (n, 3, 3) float64, metres; ``triangles[i, j]`` is vertex j of triangle i.
        Converted to float32 internally, relative to the scene centre for precision.
    threads : int or None
        Threads used per query (Embree releases the GIL while tracing); default: the CPUs this
        process may run on.

    Raises
    ------
    RuntimeError
        embreex cannot be imported.
    ValueError
        ``triangles`` has the wrong shape or holds non-finite values.
    """

    def __init__(self, triangles: np.ndarray, *, threads: int | None = None):
        try:
            from embreex import rtcore_scene
            from embreex.mesh_construction import TriangleMesh
        except ImportError as exc:
            raise RuntimeError("Embree (embreex) is not installed: pip install embreex") from exc

        tri = np.asarray(triangles, dtype=np.float64)
        if tri.ndim != 3 or tri.shape[1:] != (3, 3):
            raise ValueError(f"triangles must have shape (n, 3, 3), got {tri.shape}")
        if not np.all(np.isfinite(tri)):
            raise ValueError("triangles hold non-finite coordinates")

        self._n = int(tri.shape[0])
        if threads is None:
            threads = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (
                os.cpu_count() or 1)
        self._threads = max(1, int(threads))

        if self._n:
            lo, hi = tri.reshape(-1, 3).min(axis=0), tri.reshape(-1, 3).max(axis=0)
        else:
            lo = hi = np.zeros(3)
        #: (3,) float64 metres, origin of the float32 frame handed to Embree
        self._centre = 0.5 * (lo + hi)

        # float64 plane of every triangle, to recompute hit distances and the facing
        v0 = tri[:, 0]
        normal = np.cross(tri[:, 1] - v0, tri[:, 2] - v0)
        length = np.linalg.norm(normal, axis=1)
        #: (n, 3) unit right-hand normals (0 for a degenerate triangle)
        self._normal = normal / np.where(length > 0, length, 1.0)[:, None]
        self._offset = np.einsum("ij,ij->i", self._normal, v0 - self._centre)  # (n,) metres

        self._scene = None
        if self._n:
            self._scene = rtcore_scene.EmbreeScene()
            local = np.ascontiguousarray(tri - self._centre, dtype=np.float32)
            self._mesh = TriangleMesh(self._scene, local)  # keep the geometry alive
            # the first query commits (builds) the BVH; do it here, before threads share it
            self._scene.run(np.zeros((1, 3), np.float32), np.ones((1, 3), np.float32))

    @property
    def triangle_count(self) -> int:
        """Number of triangles in the BVH."""
        return self._n

    @property
    def threads(self) -> int:
        """Threads a query is split over."""
        return self._threads

    # -----------------------------------------------------------------------------------------

    def intersect(self, origins, directions, *, tmin=0.0, tmax=np.inf) -> Hits:
        """First hit along each ray within ``[tmin, tmax]``.

        Parameters
        ----------
        origins : (m, 3) float64, metres
        directions : (m, 3) float64, any non-zero length (normalised here)
        tmin, tmax : float or (m,) float64, metres along the unit direction, 0 <= tmin

        Returns
        -------
        Hits
            ``t`` in metres, recomputed in float64 from the hit triangle's plane (clamped into
            ``[tmin, tmax]``).
        """
        o, d, lo, hi = self._prepare(origins, directions, tmin, tmax)
        m = o.shape[0]
        hits = Hits(np.full(m, -1, dtype=np.int64), np.full(m, np.inf), np.zeros(m, dtype=bool))
        if self._scene is not None:
            self._for_blocks(m, lambda s: self._intersect_block(o[s], d[s], lo[s], hi[s], hits, s))
        return hits

    def occluded(self, origins, directions, tmax, *, tmin=0.0) -> np.ndarray:
        """Whether anything is hit within ``[tmin, tmax]`` (shadow rays; any hit, not the first).

        Parameters
        ----------
        origins : (m, 3) float64, metres (offset them off their surface beforehand)
        directions : (m, 3) float64, any non-zero length (normalised here)
        tmax : float or (m,) float64, metres; pass the distance to the target minus a margin
        tmin : float or (m,) float64, metres, default 0

        Returns
        -------
        (m,) bool
        """
        o, d, lo, hi = self._prepare(origins, directions, tmin, tmax)
        m = o.shape[0]
        blocked = np.zeros(m, dtype=bool)
        if self._scene is not None:
            def block(s):
                blocked[s] = self._trace(o[s], d[s], lo[s], hi[s], "OCCLUDED") != -1
            self._for_blocks(m, block)
        return blocked

    # -----------------------------------------------------------------------------------------

    @staticmethod
    def _prepare(origins, directions, tmin, tmax):
        """Validated float64 arrays: origins (m, 3), directions (m, 3), tmin (m,), tmax (m,)."""
        o = np.ascontiguousarray(origins, dtype=np.float64)
        d = np.ascontiguousarray(directions, dtype=np.float64)
        if o.ndim != 2 or o.shape[1] != 3 or d.shape != o.shape:
            raise ValueError(f"origins and directions must both be (m, 3), got {o.shape} "
                             f"and {d.shape}")
        m = o.shape[0]
        lo, hi = np.empty(m), np.empty(m)  # fresh writable copies: one numba signature
        lo[:], hi[:] = tmin, tmax
        if np.any(~np.isfinite(lo)) or np.any(lo < 0) or np.any(np.isnan(hi)):
            raise ValueError("tmin must be finite and >= 0, tmax must not be NaN")
        return o, d, lo, hi

    def _for_blocks(self, m: int, work) -> None:
        """Call ``work(slice)`` over blocks covering ``range(m)``, ``self._threads`` at a time.

        A block holds at most ``CHUNK_RAYS / threads`` rays, so at most ``CHUNK_RAYS`` rays'
        temporaries are alive at once. Exceptions in a block are re-raised here.
        """
        if m == 0:
            return
        threads = min(self._threads, max(1, m // _MIN_RAYS_PER_THREAD))
        size = min(-(-m // threads), max(1, CHUNK_RAYS // threads))
        blocks = [slice(a, min(a + size, m)) for a in range(0, m, size)]
        if threads == 1:
            for s in blocks:
                work(s)
            return
        with ThreadPoolExecutor(max_workers=threads) as pool:
            for future in [pool.submit(work, s) for s in blocks]:
                future.result()

    def _trace(self, o, d, lo, hi, query):
        """One Embree query on a block of b rays: o, d (b, 3), lo, hi (b,) float64.

        Returns Embree's (b,) int32 answer: the primitive id for ``INTERSECT``, the geometry id
        (0 hit, -1 none) for ``OCCLUDED``; -1 where ``tmax < tmin``.
        """
        b = o.shape[0]
        o32, d32, far32 = np.empty((b, 3), np.float32), np.empty((b, 3), np.float32), np.empty(
            b, np.float32)
        if not _embree_rays(o, d, lo, hi, self._centre, o32, d32, far32):
            raise ValueError("ray origins and directions must be finite, directions non-zero")
        if query == "DISTANCE":  # Embree's own hit distance (from tmin), float32
            return self._scene.run(o32, d32, dists=far32, output=1)["tfar"]
        res = self._scene.run(o32, d32, dists=far32, query=query)
        res[hi < lo] = -1
        return res

    def _intersect_block(self, o, d, lo, hi, hits: Hits, s: slice) -> None:
        """Trace a block of rays and write its first hits into ``hits[s]``."""
        prim = self._trace(o, d, lo, hi, "INTERSECT")
        t = hits.t[s]
        _first_hits(o, d, lo, hi, self._centre, prim, self._normal, self._offset,
                    hits.triangle[s], t, hits.backface[s])
        grazing = np.flatnonzero(np.isnan(t))  # rare: trace these again for Embree's distance
        if grazing.size:
            g_lo, g_hi = lo[grazing], hi[grazing]
            far = self._trace(o[grazing], d[grazing], g_lo, g_hi, "DISTANCE")
            t[grazing] = np.clip(g_lo + far.astype(np.float64), g_lo, g_hi)
