"""Light sources: one interface that the radiosity solve's first shot, the sensor grids and the
renderer all call, so every pass sees the same luminaires.

An `Emitter` answers three questions:

* ``intensity_toward(points) -> (m, 3) cd``: the luminous intensity it sends toward world points
  (for an area emitter, the far-field intensity of the whole emitter, from each triangle's
  centroid);
* ``sample(u) -> (origins (n, 3) m, directions (n, 3) unit, weights (n, 3) lm)``: emitted rays
  for light tracing (photons), from uniform numbers u in [0, 1); the weights are unbiased: their
  mean is ``flux()``;
* ``flux() -> (3,) lm``: the total flux per channel, colour and dimming included;

and, for shadow rays, ``illuminate(points, normals, offset[, u]) -> ShadowRays``: one shadow
segment per receiver point with the irradiance it carries when unblocked. The solve's first
shot, the grids and the renderer multiply that by their own visibility (occlusion, panes), so
with the same emitter object and the same visibility they compute the same number.

Two kinds:

* `PointEmitter`: a point luminaire at ``position`` with a ``frame`` (rows x, y, z of the
  luminaire in world coordinates; the photometric nadir is -z, C = 0 along +x, C = 90 along +y)
  and a candela ``table``: any object with ``intensity_dir(local (m, 3)) -> (m,) cd`` and
  ``flux() -> lm`` (`radiosity.scene.photometry.Photometry`, a (C, gamma) table), or
  `Isotropic` (a bare point source of I cd). ``color`` (3,) multiplies every channel
  (dimming x colour). E = I cos / d^2.
* `AreaEmitter`: emitting triangles (k, 3, 3) m with exitance M (k, 3) lm/m2 on their front
  (right-hand) side, Lambertian: radiance L = M / pi cd/m2.

This module imports nothing from `radiosity` (the tables arrive as objects).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np

from .optics.colour import luminance
from .sampling import cosine_hemisphere, frame_from_normal, sample_triangle


class IntensityTable(Protocol):
    """A luminaire's intensity distribution in its own frame (nadir -z)."""

    def intensity_dir(self, directions: np.ndarray) -> np.ndarray:
        """(m,) cd toward directions (m, 3) in the luminaire frame."""

    def flux(self) -> float:
        """Total flux, lm."""


@dataclass(frozen=True)
class Isotropic:
    """A uniform distribution of ``candela`` cd in every direction (flux 4 pi I lm)."""

    candela: float

    def intensity_dir(self, directions: np.ndarray) -> np.ndarray:
        return np.full(np.shape(directions)[:-1], float(self.candela))

    def flux(self) -> float:
        return 4.0 * math.pi * float(self.candela)


class ShadowRays(NamedTuple):
    """One shadow segment per receiver point (m points).

    origins : (m, 3) m, the receiver lifted ``offset`` along its normal
    directions : (m, 3) unit, toward the light
    tmax : (m,) m, segment length (stops ``offset`` short of the light)
    irradiance : (m, 3) lux on the receiver when the segment is unblocked, colour included
        (for an area emitter: an unbiased one-sample estimate)
    valid : (m,) bool, the light is in front of the receiver (irradiance 0 elsewhere)
    """

    origins: np.ndarray
    directions: np.ndarray
    tmax: np.ndarray
    irradiance: np.ndarray
    valid: np.ndarray


class Emitter(ABC):
    """What every light source answers (see the module docstring)."""

    @abstractmethod
    def flux(self) -> np.ndarray:
        """(3,) lm per channel."""

    @abstractmethod
    def intensity_toward(self, points: np.ndarray) -> np.ndarray:
        """(m, 3) cd toward world points (m, 3) m."""

    @abstractmethod
    def sample(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Emitted rays from uniform numbers u (n, d): (origins (n, 3), unit directions (n, 3),
        weights (n, 3) lm with mean flux())."""

    @abstractmethod
    def illuminate(self, points: np.ndarray, normals: np.ndarray, offset: float,
                   u: np.ndarray | None = None) -> ShadowRays:
        """Shadow segments from points (m, 3) with unit normals (m, 3) to the emitter."""


#: (rows, cols) of the equal-area grid `PointEmitter.sample_photometric` tabulates intensity on
PHOTOMETRIC_GRID = (32, 64)


def _sphere(u: np.ndarray) -> np.ndarray:
    """(n, 3) unit directions uniform on the sphere from u (n, 2) in [0, 1)."""
    z = 1.0 - 2.0 * u[:, 0]
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = 2.0 * math.pi * u[:, 1]
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


@dataclass(frozen=True)
class PointEmitter(Emitter):
    """A point luminaire (see the module docstring).

    position : (3,) float64 m; frame : (3, 3) float64, rows x, y, z of the luminaire
    table : `IntensityTable` (a photometry, or `Isotropic`); color : (3,) float64 multiplier
    """

    position: np.ndarray
    frame: np.ndarray = field(default_factory=lambda: np.eye(3))
    table: IntensityTable = field(default_factory=lambda: Isotropic(0.0))
    color: np.ndarray = field(default_factory=lambda: np.ones(3))

    def candela(self, directions: np.ndarray) -> np.ndarray:
        """(m,) cd toward unit world directions (m, 3) leaving the luminaire, before ``color``."""
        d = np.asarray(directions, dtype=np.float64)
        if len(d) == 0:
            return np.zeros(0)
        local = d @ np.asarray(self.frame, dtype=np.float64).T
        return np.asarray(self.table.intensity_dir(local), dtype=np.float64)

    def intensity_toward(self, points: np.ndarray) -> np.ndarray:
        """(m, 3) cd toward world points (m, 3) m (0 toward the luminaire's own position)."""
        v = np.asarray(points, dtype=np.float64) - self.position
        d = np.linalg.norm(v, axis=1)
        ok = d > 0
        cd = np.zeros(len(v))
        cd[ok] = self.candela(v[ok] / d[ok, None])
        return cd[:, None] * np.asarray(self.color, dtype=np.float64)[None, :]

    def luminous_flux(self) -> float:
        """lm before ``color``: the table's total flux."""
        return float(self.table.flux())

    def flux(self) -> np.ndarray:
        """(3,) lm: the table's flux times ``color``."""
        return self.luminous_flux() * np.asarray(self.color, dtype=np.float64)

    def sample(self, u: np.ndarray):
        """Rays from the luminaire: directions uniform on the sphere from u (n, 2) in [0, 1),
        weights 4 pi I(direction) color lm (mean = flux())."""
        u = np.asarray(u, dtype=np.float64)
        dirs = _sphere(u)
        w = 4.0 * math.pi * self.candela(dirs)
        origins = np.broadcast_to(np.asarray(self.position, dtype=np.float64), dirs.shape).copy()
        return origins, dirs, w[:, None] * np.asarray(self.color, dtype=np.float64)[None, :]

    def sample_photometric(self, u: np.ndarray):
        """Rays importance-sampled by the photometric distribution, from u (n, 2) in [0, 1):
        a cell of `PHOTOMETRIC_GRID` equal-area cells of `sample`'s (u0, u1) square is picked
        with probability p ~ 0.9 (its mean intensity share) + 0.1 / cells (defensive: every
        direction with light keeps a density), the point uniform in it; weights
        4 pi I(direction) / (p cells) color lm, with mean flux() and nearly equal powers."""
        u = np.asarray(u, dtype=np.float64)
        prob, cdf = self._photometric_table()
        rows, cols = PHOTOMETRIC_GRID
        k = np.minimum(np.searchsorted(cdf, u[:, 0] * cdf[-1], side="right"), len(cdf) - 1)
        lo = np.where(k > 0, cdf[np.maximum(k - 1, 0)], 0.0)
        f = np.clip((u[:, 0] - lo) / np.maximum(prob[k], 1e-300), 0.0, np.nextafter(1.0, 0.0))
        r, c = np.divmod(k, cols)
        uu = np.stack([(r + f) / rows, (c + u[:, 1]) / cols], axis=1)
        dirs = _sphere(uu)
        w = 4.0 * math.pi * self.candela(dirs) / (prob[k] * rows * cols)
        origins = np.broadcast_to(np.asarray(self.position, dtype=np.float64), dirs.shape).copy()
        return origins, dirs, w[:, None] * np.asarray(self.color, dtype=np.float64)[None, :]

    def _photometric_table(self):
        """(prob (cells,), cdf (cells,)) of `sample_photometric`, computed once per emitter."""
        cached = self.__dict__.get("_photometric")
        if cached is None:
            rows, cols = PHOTOMETRIC_GRID
            s = 4
            i, j, a, b = np.meshgrid(np.arange(rows), np.arange(cols), np.arange(s), np.arange(s), indexing="ij")
            uu = np.stack([((i + (a + 0.5) / s) / rows).ravel(), ((j + (b + 0.5) / s) / cols).ravel()], axis=1)
            mean = self.candela(_sphere(uu)).reshape(rows * cols, s * s).mean(axis=1)
            total = mean.sum()
            uniform = np.full(rows * cols, 1.0 / (rows * cols))
            prob = uniform if total <= 0 else 0.9 * mean / total + 0.1 * uniform
            cached = (prob, np.cumsum(prob))
            object.__setattr__(self, "_photometric", cached)
        return cached

    def sample_inverse(self, directions: np.ndarray) -> np.ndarray:
        """(m, 2) u in [0, 1) that `sample` maps to the unit world directions (m, 3) (its
        inverse: u0 = (1 - z) / 2, u1 = phi / 2 pi), so a projection map over u can mark the
        cells that lead toward given points."""
        d = np.asarray(directions, dtype=np.float64)
        u0 = 0.5 * (1.0 - np.clip(d[:, 2], -1.0, 1.0))
        u1 = np.mod(np.arctan2(d[:, 1], d[:, 0]) / (2.0 * math.pi), 1.0)
        top = np.nextafter(1.0, 0.0)
        return np.stack([np.minimum(u0, top), np.minimum(u1, top)], axis=1)

    def mirrored(self, plane_point, plane_normal) -> "PointEmitter":
        """The image of this luminaire in a plane (Wallace et al.'s virtual source): position
        reflected, frame reflected (a left-handed frame), so its intensity toward a point x is
        this luminaire's toward the reflection of x. Same class and other fields
        (`dataclasses.replace`). plane_point (3,) m, plane_normal (3,) unit."""
        from dataclasses import replace

        n = np.asarray(plane_normal, dtype=np.float64)
        house = np.eye(3) - 2.0 * np.outer(n, n)
        p = np.asarray(self.position, dtype=np.float64)
        q = np.asarray(plane_point, dtype=np.float64)
        return replace(self, position=p - 2.0 * ((p - q) @ n) * n,
                       frame=np.asarray(self.frame, dtype=np.float64) @ house)

    def illuminate(self, points, normals, offset: float, u=None) -> ShadowRays:
        """Shadow segments to the luminaire: from each point lifted ``offset`` along its normal,
        E = I(-w) cos / r^2 with w, r the unit direction and distance from the lifted point to
        the luminaire (``u`` is not used: a point source needs no sample)."""
        sr = self.illuminate_white(points, normals, offset)
        e = sr.irradiance[:, 0:1] * np.asarray(self.color, dtype=np.float64)[None, :]
        return sr._replace(irradiance=e)

    def illuminate_white(self, points, normals, offset: float) -> ShadowRays:
        """`illuminate` before ``color``: its irradiance column is (m, 1) lux."""
        p = np.asarray(points, dtype=np.float64)
        n = np.asarray(normals, dtype=np.float64)
        origins = p + offset * n
        w = np.asarray(self.position, dtype=np.float64) - origins
        r2 = np.einsum("ij,ij->i", w, w)
        r = np.sqrt(r2)
        dirs = w / np.maximum(r, 1e-300)[:, None]
        cos = np.einsum("ij,ij->i", dirs, n)
        valid = (r > 2.0 * offset) & (cos > 0)
        e = np.zeros(len(p))
        if valid.any():
            e[valid] = self.candela(-dirs[valid]) * cos[valid] / r2[valid]
        return ShadowRays(origins, dirs, r - offset, e[:, None], valid)


@dataclass(frozen=True)
class AreaEmitter(Emitter):
    """Lambertian emitting triangles.

    triangles : (k, 3, 3) float64 m, front = right-hand normal; exitance : (k, 3) float64 lm/m2
    (triangles of zero area or exitance are dropped). Derived: area (k,) m2, normal (k, 3),
    prob (k,) and cdf (k,): each triangle's share of the luminous power M_Y A, by which
    `sample` and `illuminate` pick triangles (the renderer's shadow rays use the same).
    """

    triangles: np.ndarray
    exitance: np.ndarray

    def __post_init__(self):
        t = np.asarray(self.triangles, dtype=np.float64).reshape(-1, 3, 3)
        m = np.asarray(self.exitance, dtype=np.float64).reshape(-1, 3)
        if len(t) != len(m):
            raise ValueError(f"{len(t)} triangles but {len(m)} exitance rows")
        cross = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
        area = 0.5 * np.linalg.norm(cross, axis=1)
        keep = (area > 0) & (m.max(axis=1) > 0)
        t, m, cross, area = t[keep], m[keep], cross[keep], area[keep]
        power = luminance(m) * area  # lm, luminous: triangles are picked by luminous power
        object.__setattr__(self, "triangles", t)
        object.__setattr__(self, "exitance", m)
        object.__setattr__(self, "area", area)
        object.__setattr__(self, "normal", cross / np.maximum(2.0 * area, 1e-300)[:, None])
        prob = power / power.sum() if len(power) else power
        object.__setattr__(self, "prob", prob)
        object.__setattr__(self, "cdf", np.cumsum(prob))

    def flux(self) -> np.ndarray:
        """(3,) lm: sum of M A over the triangles."""
        return (self.exitance * self.area[:, None]).sum(axis=0)

    def intensity_toward(self, points: np.ndarray) -> np.ndarray:
        """(m, 3) cd: sum over triangles of L A cos(theta), theta between the triangle's normal
        and the direction from its centroid to the point (far-field intensity)."""
        p = np.asarray(points, dtype=np.float64)
        c = self.triangles.mean(axis=1)
        v = p[:, None, :] - c[None]
        d = np.linalg.norm(v, axis=2)
        cos = np.einsum("mkj,kj->mk", v, self.normal) / np.maximum(d, 1e-300)
        g = np.maximum(cos, 0.0) * self.area[None] / math.pi
        return g @ self.exitance

    def _pick(self, u0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Triangle index for u0 (n,) by power, and u0 rescaled to [0, 1) within its stratum."""
        k = np.minimum(np.searchsorted(self.cdf, u0 * self.cdf[-1], side="right"), len(self.cdf) - 1)
        lo = np.where(k > 0, self.cdf[np.maximum(k - 1, 0)], 0.0)
        return k, np.clip((u0 - lo) / np.maximum(self.prob[k], 1e-300), 0.0, np.nextafter(1.0, 0.0))

    def sample(self, u: np.ndarray):
        """Rays from u (n, 5): u[:, 0] picks a triangle by power, u[:, 1:3] a point uniform on it,
        u[:, 3:5] a cosine-weighted direction about its normal; weights M A / p (mean = flux())."""
        u = np.asarray(u, dtype=np.float64)
        k, _ = self._pick(u[:, 0])
        t = self.triangles[k]
        o = sample_triangle(t[:, 0], t[:, 1], t[:, 2], u[:, 1], u[:, 2])
        n = self.normal[k]
        local = cosine_hemisphere(u[:, 3], u[:, 4])
        tt, bb = frame_from_normal(n)
        dirs = local[:, 0:1] * tt + local[:, 1:2] * bb + local[:, 2:3] * n
        w = self.exitance[k] * (self.area[k] / self.prob[k])[:, None]
        return o, dirs, w

    def illuminate(self, points, normals, offset: float, u=None) -> ShadowRays:
        """One shadow segment per point to a point on the emitter: u (m, 3), u[:, 0] picks the
        triangle by power, u[:, 1:3] the point uniform on it (area sampling);
        E = L cos_r cos_e A / (p d^2), an unbiased estimate of the emitter's irradiance."""
        p = np.asarray(points, dtype=np.float64)
        n = np.asarray(normals, dtype=np.float64)
        m = len(p)
        if u is None:
            raise ValueError("an area emitter needs u (m, 3) to place its shadow rays")
        u = np.asarray(u, dtype=np.float64)
        k, _ = self._pick(u[:, 0])
        t = self.triangles[k]
        q = sample_triangle(t[:, 0], t[:, 1], t[:, 2], u[:, 1], u[:, 2])
        origins = p + offset * n
        w = q - origins
        r2 = np.einsum("ij,ij->i", w, w)
        r = np.sqrt(r2)
        dirs = w / np.maximum(r, 1e-300)[:, None]
        cos_r = np.einsum("ij,ij->i", dirs, n)
        cos_e = -np.einsum("ij,ij->i", dirs, self.normal[k])
        valid = (r > 2.0 * offset) & (cos_r > 0) & (cos_e > 0)
        e = np.zeros((m, 3))
        g = np.where(valid, cos_r * cos_e / np.maximum(r2, 1e-300), 0.0)
        e[valid] = (self.exitance[k][valid] / math.pi) * (g * self.area[k] / self.prob[k])[valid, None]
        return ShadowRays(origins, dirs, r - offset, e, valid)

    def stratified_points(self, side: int, rng: np.random.Generator):
        """Jittered side x side points on every triangle (a stratified u1, sqrt-warped, times a
        stratified u2) for deterministic soft shadows at sensor points.

        Returns (points (k s^2, 3) m, normals (k s^2, 3), weights (k s^2, 3) = L dA, cd per unit
        cos: the irradiance at x is sum_j weights_j cos_r cos_e / d^2 over visible points)."""
        k = len(self.triangles)
        if k == 0:
            return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3))
        s = max(1, int(side))
        i, j = np.meshgrid(np.arange(s), np.arange(s), indexing="ij")
        u1 = (i.ravel()[None] + rng.random((k, s * s))) / s
        u2 = (j.ravel()[None] + rng.random((k, s * s))) / s
        t = self.triangles
        pts = sample_triangle(np.repeat(t[:, 0], s * s, axis=0), np.repeat(t[:, 1], s * s, axis=0),
                              np.repeat(t[:, 2], s * s, axis=0), u1.ravel(), u2.ravel())
        nrm = np.repeat(self.normal, s * s, axis=0)
        w = np.repeat(self.exitance / math.pi * (self.area / (s * s))[:, None], s * s, axis=0)
        return pts, nrm, w
