"""What rays that leave the scene see: a sky above the horizon and a ground below it.

The render pass knows no sky models (this package never imports `radiosity`): the radiosity
side tabulates its sky into an `Environment` (`Environment.tabulate`), a luminance table over
the upper hemisphere in (cos Z, azimuth) around ``up``, read by bilinear interpolation (periodic
in azimuth), and a constant ground luminance below the horizon. A camera path that misses every
triangle adds its weight times the environment's luminance toward its direction
(`raytrace.integrator.render`'s ``environment``), so the sky shows through windows and in
mirrors. The sun's disc is not in the table (its direct light is in the solution).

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

    def radiance(self, dirs) -> np.ndarray:
        """(m, 3) cd/m2 (the luminance on each channel) toward unit directions (m, 3)."""
        return np.repeat(self.luminance(dirs)[:, None], 3, axis=1)
