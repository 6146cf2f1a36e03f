"""Projection maps (Jensen 1996): which directions of a point source lead to a specular object,
so caustic photons are shot there only.

A point source's `raytrace.emitters.PointEmitter.sample` turns u in [0, 1)^2 into a direction;
the map is a grid of ``rows x cols`` cells over that u square. A cell is marked when any of
``sub x sub`` probe rays through it first hits a material that scatters specularly (mirror,
glossy, pane or glass, either side), and the marks are then dilated by one cell (the row and
column neighbours, the column index wrapping). The cells of the directions toward the vertices
and centroids of every specular triangle are marked too (`PointEmitter.sample_inverse`), so an
object smaller than a cell is found wherever it lies. Caustic photons take u uniform over the
marked cells; their weights are multiplied by the marked fraction of the square (the density of
u there is 1 / fraction), which keeps the caustic estimate unbiased for every specular object
the probes see. The group of emitting triangles has no map: its caustic photons leave in every
direction and those whose first event is not specular are dropped (unbiased, only slower).
"""

from __future__ import annotations

import numpy as np

#: cells of a projection map over the (u0, u1) square of a point source, and probes per cell side
PROJECTION_ROWS = 64
PROJECTION_COLS = 128
PROJECTION_PROBES = 3


class ProjectionMap:
    """Marked cells per point source of a `raytrace.photons.tracing.PhotonScene`.

    cells[j] : (c_j,) int64 flat indices (row * cols + col) of the marked cells of source j
    (sources 1, 2, ...; source 0, the emitting triangles, has none); fraction[j] = c_j / cells.
    """

    def __init__(self, ps, *, rows: int = PROJECTION_ROWS, cols: int = PROJECTION_COLS,
                 probes: int = PROJECTION_PROBES):
        self.rows, self.cols = int(rows), int(cols)
        self.cells: dict[int, np.ndarray] = {}
        self.fraction: dict[int, float] = {}
        s = int(probes)
        r, c, a, b = np.meshgrid(np.arange(rows), np.arange(cols), np.arange(s), np.arange(s), indexing="ij")
        u = np.stack([(r + (a + 0.5) / s) / rows, (c + (b + 0.5) / s) / cols], axis=-1).reshape(-1, 2)
        cell = (r * cols + c).reshape(-1)
        for j, src in enumerate(ps.sources):
            if j == 0 or src is None or j >= ps.n_lights:  # the sun's own portal is its map
                continue
            o, d, _ = src.sample(u)
            h = ps.isect.intersect(o, d, tmin=ps.offset)
            spec = np.zeros(len(u), bool)
            ok = h.triangle >= 0
            spec[ok] = ps.scatters[ps.scene.material[h.triangle[ok]]]
            grid = np.zeros(rows * cols, bool)
            grid[cell[spec]] = True
            # the cells toward every specular triangle's corners and centroid
            tri = ps.scene.triangles[ps.scatters[ps.scene.material]]
            if len(tri):
                pts = np.concatenate([tri.reshape(-1, 3), tri.mean(axis=1)])
                v = pts - np.asarray(src.position, dtype=np.float64)
                v /= np.maximum(np.linalg.norm(v, axis=1), 1e-300)[:, None]
                uv = src.sample_inverse(v)
                grid[(uv[:, 0] * rows).astype(np.int64) * cols + (uv[:, 1] * cols).astype(np.int64)] = True
            grid = grid.reshape(rows, cols)
            dil = grid.copy()
            dil[1:] |= grid[:-1]
            dil[:-1] |= grid[1:]
            dil |= np.roll(grid, 1, axis=1) | np.roll(grid, -1, axis=1)
            marked = np.flatnonzero(dil.reshape(-1))
            self.cells[j] = marked
            self.fraction[j] = marked.size / float(rows * cols)

    def sample(self, j: int, n: int, rng: np.random.Generator):
        """(u (n, 2) in the marked cells of source j, the marked fraction), or (None, 0.0) where
        the source sees no specular object."""
        marked = self.cells.get(j)
        if marked is None or not marked.size:
            return None, 0.0
        pick = marked[rng.integers(marked.size, size=n)]
        r, c = np.divmod(pick, self.cols)
        jit = rng.random((n, 2))
        u = np.stack([(r + jit[:, 0]) / self.rows, (c + jit[:, 1]) / self.cols], axis=1)
        return np.minimum(u, np.nextafter(1.0, 0.0)), self.fraction[j]
