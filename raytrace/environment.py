"""What rays that leave the scene see: a sky above the horizon and a ground below it.

The render pass knows no sky models (this package never imports `radiosity`): the radiosity
side tabulates its sky into an `Environment` (`Environment.tabulate`), a luminance table over
the upper hemisphere in (cos Z, azimuth) around ``up``, read by bilinear interpolation (periodic
in azimuth), and a constant ground luminance below the horizon. A camera path that misses every
triangle adds its weight times the environment's luminance toward its direction
(`raytrace.integrator.render`'s ``environment``), so the sky shows through windows and in
mirrors. The sun's disc is not in the table (its direct light is in the solution).

Photons from the sky (`raytrace.photons.sources.SkyPhotons`) draw their directions with `sample`: a table
cell (or the ground) in proportion to its share of ``int L dw``, then a direction uniform in
solid angle within it (``dw = d(cos Z) d(phi)``, so uniform in the cell's (cos Z, phi)
rectangle); `pdf` is that density (1/sr), the cell's mean luminance over `flux` per unit area.

Units: cd/m2 (photometric, the same value on the three channels: a colourless sky).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: default table size (cos Z nodes, azimuth nodes): 0.3 % interpolation error on the CIE skies
TABLE_SHAPE = (65, 144)


@dataclass(frozen=True)
class Environment:
    """A tabulated sky and a uniform ground.

    up, e1 : (3,) float64 unit vectors: the zenith and the azimuth origin (horizontal);
        azimuth phi runs from e1 toward up x e1
    table : (nc, na) float64 cd/m2 at cos Z = linspace(0, 1, nc) and phi = 2 pi j / na
    ground : float, cd/m2 below the horizon
    """

    up: np.ndarray
    e1: np.ndarray
    table: np.ndarray
    ground: float = 0.0

    @classmethod
    def tabulate(cls, luminance, up, ground: float = 0.0, shape=TABLE_SHAPE) -> "Environment":
        """Sample ``luminance(dirs (n, 3)) -> (n,) cd/m2`` on the upper hemisphere about ``up``."""
        up = np.asarray(up, dtype=np.float64)
        up = up / np.linalg.norm(up)
        ref = np.array([1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        e1 = ref - (ref @ up) * up
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(up, e1)
        nc, na = shape
        mu = np.linspace(0.0, 1.0, nc)
        mu_eval = np.maximum(mu, 1e-6)  # the row at the horizon: just above it
        phi = 2 * np.pi * np.arange(na) / na
        s = np.sqrt(1.0 - mu_eval ** 2)
        dirs = (mu_eval[:, None, None] * up + s[:, None, None] * (np.cos(phi)[None, :, None] * e1
                                                                 + np.sin(phi)[None, :, None] * e2))
        table = np.asarray(luminance(dirs.reshape(-1, 3)), dtype=np.float64).reshape(nc, na)
        return cls(up=up, e1=e1, table=table, ground=float(ground))

    def luminance(self, dirs) -> np.ndarray:
        """(m,) cd/m2 toward unit directions (m, 3)."""
        dirs = np.atleast_2d(np.asarray(dirs, dtype=np.float64))
        nc, na = self.table.shape
        mu = dirs @ self.up
        e2 = np.cross(self.up, self.e1)
        phi = np.mod(np.arctan2(dirs @ e2, dirs @ self.e1), 2 * np.pi)
        x = np.clip(mu, 0.0, 1.0) * (nc - 1)
        i0 = np.minimum(np.floor(x).astype(np.int64), nc - 2)
        fx = x - i0
        y = phi / (2 * np.pi) * na
        j0 = np.floor(y).astype(np.int64) % na
        fy = y - np.floor(y)
        j1 = (j0 + 1) % na
        t = self.table
        sky = ((1 - fx) * ((1 - fy) * t[i0, j0] + fy * t[i0, j1])
               + fx * ((1 - fy) * t[i0 + 1, j0] + fy * t[i0 + 1, j1]))
        return np.where(mu > 0, sky, self.ground)

    # -----------------------------------------------------------------------------------------
    # sampling directions by luminance (for photons)

    def _cells(self) -> tuple[np.ndarray, float, float]:
        """(cell means (nc - 1, na) cd/m2 -- the mean of each cell's four corners --, the sky's
        int L dw over the upper hemisphere, the ground's over the lower one), cd sr / m2."""
        t = self.table
        mean = 0.25 * (t[:-1] + t[1:] + np.roll(t[:-1], -1, axis=1) + np.roll(t[1:], -1, axis=1))
        nc, na = t.shape
        cell_sr = (1.0 / (nc - 1)) * (2 * np.pi / na)
        return mean, float(mean.sum() * cell_sr), float(self.ground) * 2 * np.pi

    def flux(self, area: float = 1.0) -> float:
        """lm: ``area * int L dw`` over the whole sphere (sky and ground), the light that crosses
        a disc of ``area`` m2 held perpendicular to each direction in turn (the mean weight of a
        sky photon from a disc of that area)."""
        _, sky, ground = self._cells()
        return float(area) * (sky + ground)

    def horizontal_illuminance(self) -> float:
        """lux on an unobstructed horizontal plane facing up: ``int L cos Z dw`` over the sky,
        by the trapezoid rule over the table's nodes (its interpolation is bilinear)."""
        nc, na = self.table.shape
        mu = np.linspace(0.0, 1.0, nc)
        ring = self.table.mean(axis=1) * mu * 2 * np.pi
        return float(np.trapezoid(ring, mu) if hasattr(np, "trapezoid") else np.trapz(ring, mu))

    def sample(self, u) -> tuple[np.ndarray, np.ndarray]:
        """Directions toward the sky or the ground drawn by luminance from u (m, 3) in [0, 1):
        u[:, 0] picks a cell (or the ground) by its share of ``int L dw``, u[:, 1:3] the point
        in it. Returns (dirs (m, 3) unit, pointing away from the scene toward the sky, pdf (m,)
        1/sr). An environment that is black everywhere gives zero pdfs (and up)."""
        u = np.asarray(u, dtype=np.float64).reshape(-1, 3)
        m = len(u)
        mean, sky, ground = self._cells()
        total = sky + ground
        nc, na = self.table.shape
        if not total > 0:
            return np.tile(self.up, (m, 1)), np.zeros(m)
        cell_sr = (1.0 / (nc - 1)) * (2 * np.pi / na)
        w = np.append(mean.ravel() * cell_sr, ground * 1.0)
        cdf = np.cumsum(w)
        cdf /= cdf[-1]
        k = np.minimum(np.searchsorted(cdf, u[:, 0], side="right"), len(w) - 1)
        on_ground = k == len(w) - 1
        i, j = np.divmod(np.where(on_ground, 0, k), na)
        mu = np.where(on_ground, -u[:, 1], (i + u[:, 1]) / (nc - 1))
        phi = np.where(on_ground, 2 * np.pi * u[:, 2], 2 * np.pi * (j + u[:, 2]) / na)
        s = np.sqrt(np.maximum(0.0, 1.0 - mu * mu))
        e2 = np.cross(self.up, self.e1)
        dirs = (mu[:, None] * self.up + (s * np.cos(phi))[:, None] * self.e1
                + (s * np.sin(phi))[:, None] * e2)
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        dens = np.where(on_ground, ground / (2 * np.pi), mean.ravel()[np.where(on_ground, 0, k)])
        return dirs, dens / total

    def pdf(self, dirs) -> np.ndarray:
        """(m,) 1/sr: the density `sample` draws unit directions (m, 3) with."""
        dirs = np.atleast_2d(np.asarray(dirs, dtype=np.float64))
        mean, sky, ground = self._cells()
        total = sky + ground
        if not total > 0:
            return np.zeros(len(dirs))
        nc, na = self.table.shape
        mu = dirs @ self.up
        e2 = np.cross(self.up, self.e1)
        phi = np.mod(np.arctan2(dirs @ e2, dirs @ self.e1), 2 * np.pi)
        i = np.clip((mu * (nc - 1)).astype(np.int64), 0, nc - 2)
        j = np.clip((phi / (2 * np.pi) * na).astype(np.int64), 0, na - 1)
        return np.where(mu > 0, mean[i, j], ground / (2 * np.pi)) / total

    def radiance(self, dirs) -> np.ndarray:
        """(m, 3) cd/m2 (the luminance on each channel) toward unit directions (m, 3)."""
        return np.repeat(self.luminance(dirs)[:, None], 3, axis=1)
