"""The sun in the render pass: parallel light from a disc at infinity (`SunLight`), and where
its light can enter a scene (`SunPortal`), from which its photons leave.

`SunLight`: light travelling along ``travel`` (unit), ``illuminance`` lux per channel on a
plane facing the sun (the ``[sun]`` table's direct-normal illuminance), from a disc of angular
radius ``angular_radius`` (the sun's 0.267 degrees by default; 0 for a parallel beam with sharp
shadows). A point with unit normal n receives ``E = illuminance * (n . w)`` per direction w
drawn uniformly in the disc's cone (`directions`), times what the shadow ray toward w lets
through (`raytrace.panes.PaneShadows`: clear panes pass it by their slab transmittance).

`SunPortal`: photons of a source at infinity must start somewhere. A square of side 2R (R the
radius of the scene's bounding sphere) perpendicular to ``travel``, a distance R before the
scene's centre, covers every ray that can meet the scene. It is split into ``cells x cells``
cells; ``probes x probes`` rays per cell from the square along ``travel`` find what each cell
sees first, and a cell is *open* where a probe's first hit is accepted (``accept``: by default
the front of any surface or either side of a transmitting one -- the back of an opaque wall,
the outside of a room, absorbs the sun and sends nothing in). The open cells are dilated by one
cell, and the cells that the corners and centroids of the ``mark`` triangles (the panes)
project into are opened too, so a window smaller than a cell is found wherever it lies.
`SunPortal.sample` draws photons uniformly over the open cells, each carrying
``illuminance * open area / n`` lm: unbiased for all the light that the probes see enter
(the dilation makes the test conservative), and no photon is spent on a roof.

Units: metres, lux, lm, radians. This module imports nothing from `radiosity`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .optics.colour import luminance
from .optics.frame import frame_from_normal

#: the sun's angular radius, radians (0.267 degrees: a disc of 0.53 degrees)
SUN_ANGULAR_RADIUS = math.radians(0.2667)
#: portal cells per side, and probe rays per cell side
PORTAL_CELLS = 256
PORTAL_PROBES = 2


def bounding_sphere(lo, hi) -> tuple[np.ndarray, float]:
    """(centre (3,) m, radius m) of the sphere round the box [lo, hi], a little larger (so
    light from a source at infinity that meets the box starts outside it)."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    return 0.5 * (lo + hi), max(0.5 * float(np.linalg.norm(hi - lo)), 1e-9) * 1.001


@dataclass(frozen=True)
class SunLight:
    """travel : (3,) unit, the direction the sunlight travels (from the sun into the scene);
    illuminance : (3,) lux per channel on a plane facing the sun; angular_radius : radians."""

    travel: np.ndarray
    illuminance: np.ndarray
    angular_radius: float = SUN_ANGULAR_RADIUS

    def __post_init__(self):
        d = np.asarray(self.travel, dtype=np.float64).reshape(3)
        n = float(np.linalg.norm(d))
        if not n > 0:
            raise ValueError("the sun's travel direction must be non-zero")
        e = np.asarray(self.illuminance, dtype=np.float64)
        e = np.full(3, float(e)) if e.ndim == 0 else e.reshape(3)
        if np.any(e < 0) or not np.all(np.isfinite(e)):
            raise ValueError("the sun's illuminance must be finite and >= 0")
        if not 0.0 <= float(self.angular_radius) < math.pi / 2:
            raise ValueError("the sun's angular radius must be in [0, pi/2)")
        object.__setattr__(self, "travel", d / n)
        object.__setattr__(self, "illuminance", e)
        object.__setattr__(self, "angular_radius", float(self.angular_radius))

    @property
    def toward(self) -> np.ndarray:
        """(3,) unit vector toward the sun's centre."""
        return -self.travel

    def directions(self, u) -> np.ndarray:
        """(m, 3) unit directions toward the sun, uniform in solid angle over its disc, from u
        (m, 2) in [0, 1)."""
        u = np.asarray(u, dtype=np.float64).reshape(-1, 2)
        w = np.broadcast_to(self.toward, (len(u), 3))
        if self.angular_radius == 0.0:
            return w.copy()
        cos = 1.0 - u[:, 0] * (1.0 - math.cos(self.angular_radius))
        sin = np.sqrt(np.maximum(0.0, 1.0 - cos * cos))
        phi = 2.0 * math.pi * u[:, 1]
        t, b = frame_from_normal(np.ascontiguousarray(w))
        out = (sin * np.cos(phi))[:, None] * t + (sin * np.sin(phi))[:, None] * b + cos[:, None] * w
        return out / np.linalg.norm(out, axis=1, keepdims=True)

    def irradiance(self, normals, toward) -> np.ndarray:
        """(m, 3) lux on surfaces of unit normals (m, 3) from one sun direction each (toward
        (m, 3), from `directions`), before shadowing."""
        cos = np.einsum("ij,ij->i", np.asarray(normals, dtype=np.float64), np.asarray(toward, dtype=np.float64))
        return np.maximum(cos, 0.0)[:, None] * self.illuminance[None, :]

    def describe(self) -> dict:
        return {"travel": self.travel.tolist(), "illuminance": self.illuminance.tolist(),
                "angular_radius_deg": math.degrees(self.angular_radius)}


class SunPortal:
    """The open cells of a square before the scene through which the sun's photons leave (see
    the module docstring).

    sun : `SunLight`; triangles : (nt, 3, 3) m; intersect : callable (origins (m, 3), dirs
    (m, 3)) -> (triangle (m,) int64 or -1, backface (m,) bool); accept : callable (triangle (k,),
    backface (k,)) -> (k,) bool, the first hits that let light in (None: front faces, and both
    faces of the triangles in ``transmitting``); transmitting : (nt,) bool or None; mark : (nt,)
    bool or None, triangles whose corners and centroid open their cells (None: ``transmitting``).
    """

    def __init__(self, sun: SunLight, triangles, intersect, *, accept=None, transmitting=None, mark=None,
                 cells: int = PORTAL_CELLS, probes: int = PORTAL_PROBES):
        self.sun = sun
        tri = np.asarray(triangles, dtype=np.float64).reshape(-1, 3, 3)
        nt = len(tri)
        trans = np.zeros(nt, bool) if transmitting is None else np.asarray(transmitting, dtype=bool)
        mark = trans if mark is None else np.asarray(mark, dtype=bool)
        if accept is None:
            def accept(t, back):
                return ~back | trans[t]
        self.cells = int(cells)
        pts = tri.reshape(-1, 3)
        self.centre, self.radius = bounding_sphere(*((pts.min(axis=0), pts.max(axis=0)) if len(pts)
                                                     else (-np.ones(3), np.ones(3))))
        d = sun.travel
        self.e1, self.e2 = (v.reshape(3) for v in frame_from_normal(d[None, :]))
        self.origin = self.centre - self.radius * d  # the square's centre
        c, s = self.cells, int(probes)
        self.cell_size = 2.0 * self.radius / c
        i, j, a, b = np.meshgrid(np.arange(c), np.arange(c), np.arange(s), np.arange(s), indexing="ij")
        x = (i + (a + 0.5) / s).ravel() * self.cell_size - self.radius
        y = (j + (b + 0.5) / s).ravel() * self.cell_size - self.radius
        flat = (i * c + j).ravel()
        open_ = np.zeros(c * c, bool)
        if nt:
            o = self.origin[None, :] + x[:, None] * self.e1[None, :] + y[:, None] * self.e2[None, :]
            hit_tri, back = intersect(o, np.broadcast_to(d, o.shape).copy())
            got = np.flatnonzero(hit_tri >= 0)
            ok = got[accept(hit_tri[got], back[got])]
            open_[flat[ok]] = True
            if mark.any():
                mp = np.concatenate([tri[mark].reshape(-1, 3), tri[mark].mean(axis=1)])
                open_[self._cell_of(mp)] = True
        grid = open_.reshape(c, c)
        dil = grid.copy()
        dil[1:] |= grid[:-1]
        dil[:-1] |= grid[1:]
        dil[:, 1:] |= grid[:, :-1]
        dil[:, :-1] |= grid[:, 1:]
        self.open = np.flatnonzero(dil.ravel())
        #: m2 of the open cells, perpendicular to the light
        self.area = self.open.size * self.cell_size ** 2

    def _cell_of(self, points) -> np.ndarray:
        """Flat cell indices of points (m, 3) projected along the light onto the square."""
        v = np.asarray(points, dtype=np.float64) - self.origin[None, :]
        c = self.cells
        i = np.clip(((v @ self.e1 + self.radius) / self.cell_size).astype(np.int64), 0, c - 1)
        j = np.clip(((v @ self.e2 + self.radius) / self.cell_size).astype(np.int64), 0, c - 1)
        return i * c + j

    def flux(self) -> np.ndarray:
        """(3,) lm: the sun's light through the open cells."""
        return self.sun.illuminance * self.area

    def luminous_flux(self) -> float:
        return float(luminance(self.flux()))

    def sample(self, u) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Photons from u (n, 5) in [0, 1): u[:, 0] an open cell, u[:, 1:3] a point in it,
        u[:, 3:5] a direction in the sun's disc. Returns (origins (n, 3) m on the square,
        travel directions (n, 3), weights (n, 3) lm = illuminance * open area, mean = flux())."""
        u = np.asarray(u, dtype=np.float64).reshape(-1, 5)
        n = len(u)
        if not self.open.size:
            z = np.zeros((n, 3))
            return z, np.broadcast_to(self.sun.travel, (n, 3)).copy(), z
        k = self.open[np.minimum((u[:, 0] * self.open.size).astype(np.int64), self.open.size - 1)]
        i, j = np.divmod(k, self.cells)
        x = (i + u[:, 1]) * self.cell_size - self.radius
        y = (j + u[:, 2]) * self.cell_size - self.radius
        o = self.origin[None, :] + x[:, None] * self.e1[None, :] + y[:, None] * self.e2[None, :]
        d = -self.sun.directions(u[:, 3:5])
        w = np.broadcast_to(self.sun.illuminance * self.area, (n, 3)).copy()
        return o, d, w
