"""Sensor grids' own illumination maps (Arvo 1986, as `radiosity.transport.illumination_maps`).

A sensor grid is a receiving rectangle with a map of its own (`grid_caustic`, `SensorMap`),
taking the rays that cross it from its front (a grid lying on a surface takes those landing
there): each point reads the mean irradiance over a box round it as wide as the grid's spacing
(as the texel where that is finer), so a caustic is resolved at the spacing the user asked
for, and the rays are as many as that kernel needs (`ray_count` at the finer of the two, at
GRID_RAYS_PER_TEXEL). A work plane in the air under a glass ball gets its caustic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from radiosity.transport.illumination_maps import light_path_batches, map_objects, scene_triangles, tracer

#: rays per kernel of a sensor grid (`grid_caustic`): its points are what users read,
#: one by one (the 95th-percentile point of a faceted reflector's beam on a 1 cm grid is 6 % off
#: with these, 14 % with the maps' 64)
GRID_RAYS_PER_TEXEL = 256


@dataclass
class SensorMap:
    """A sensor grid's own map (`grid_caustic`): a box kernel round each of its points.

    The grid's points are its cells' centres, ``origin + (i + 1/2) su u + (j + 1/2) sv v``
    (`radiosity.transport.sensors.lattice_for`). A point takes the flux of the rays crossing the
    rectangle of sides ``kernel`` (ku, kv) centred on it, over that rectangle's area: the mean
    irradiance there, resolved at the grid's own spacing (at the map texel where that is
    finer), never spread beyond the point's own cell.

    origin (3,) m; u, v (3,) unit axes; normal (3,) unit (the receiving side); step (su, sv) m,
    the spacing; kernel (ku, kv) m, at most the spacing; shape (nu, nv) points; flux (nu, nv, 3)
    lm.
    """

    origin: np.ndarray
    u: np.ndarray
    v: np.ndarray
    normal: np.ndarray
    step: tuple
    kernel: tuple
    shape: tuple
    flux: np.ndarray = None

    def __post_init__(self):
        if self.flux is None:
            self.flux = np.zeros(tuple(self.shape) + (3,))

    def _cells(self, points):
        """(i (m,), j (m,) int64 cell indices, offsets (m, 2) m from the cell centres)."""
        rel = np.asarray(points, float) - self.origin
        a, b = rel @ self.u / self.step[0], rel @ self.v / self.step[1]
        i = np.clip(np.floor(a).astype(np.int64), 0, self.shape[0] - 1)
        j = np.clip(np.floor(b).astype(np.int64), 0, self.shape[1] - 1)
        return i, j, np.column_stack([(a - i - 0.5) * self.step[0], (b - j - 0.5) * self.step[1]])

    def splat(self, points, flux) -> None:
        """Add flux (m, 3) lm crossing the grid's plane at points (m, 3) m to the kernels
        holding them."""
        i, j, off = self._cells(points)
        ok = (np.abs(off[:, 0]) <= 0.5 * self.kernel[0]) & (np.abs(off[:, 1]) <= 0.5 * self.kernel[1])
        flat = self.flux.reshape(-1, 3)
        idx = i[ok] * self.shape[1] + j[ok]
        for c in range(3):
            np.add.at(flat[:, c], idx, np.asarray(flux)[ok, c])

    def at(self, points) -> np.ndarray:
        """(m, 3) lux at grid points (m, 3) m: the kernel's flux over its area."""
        i, j, _ = self._cells(points)
        return self.flux[i, j] / (self.kernel[0] * self.kernel[1])


def sensor_map(axes, shape, texel: float) -> SensorMap:
    """The `SensorMap` of a grid with axes (origin, u, v) (rectangle origin + [0, 1] u + [0, 1]
    v) and shape (nu, nv) points, its kernel the spacing or ``texel`` m where that is finer."""
    origin, u, v = (np.asarray(a, float) for a in axes)
    lu, lv = float(np.linalg.norm(u)), float(np.linalg.norm(v))
    su, sv = lu / shape[0], lv / shape[1]
    n = np.cross(u, v)
    return SensorMap(origin=origin, u=u / lu, v=v / lv, normal=n / np.linalg.norm(n),
                     step=(su, sv), kernel=(min(su, texel), min(sv, texel)), shape=tuple(shape))


def grid_texel(grids: list, texel: float) -> float:
    """m, the finest kernel of ``grids`` ((points, axes, shape) each, see `grid_caustic`) and
    ``texel``: what the grids' rays are counted for (`ray_count`)."""
    steps = [float(np.linalg.norm(a)) / n for _, axes, shape in grids for a, n in zip(axes[1:], shape)]
    return min([texel] + steps)


def crossings(paths, origin, u, v, *, reach: float = 0.0):
    """The path segments crossing the rectangle origin + [0, 1] u + [0, 1] v from its front
    (against u x v): (points (m, 3) m, flux (m, 3) lm). A segment that ends within ``reach`` m
    beyond the plane crosses it: a grid lying on a surface takes the rays that land there."""
    origin, u, v = (np.asarray(a, float) for a in (origin, u, v))
    n = np.cross(u, v)
    n /= np.linalg.norm(n)
    o, d, L = paths.seg_origin, paths.seg_dir, paths.seg_length
    dn = d @ n
    front = dn < 0
    t = np.where(front, ((origin - o) @ n) / np.where(front, dn, -1.0), -1.0)
    hit = np.flatnonzero(front & (t > 0) & (t <= L + reach))
    x = o[hit] + t[hit, None] * d[hit]
    rel = x - origin
    a, b = rel @ u / (u @ u), rel @ v / (v @ v)
    inside = (a >= 0) & (a <= 1) & (b >= 0) & (b <= 1)
    return x[inside], paths.seg_flux[hit[inside]]


def grid_caustic(scene, grids: list, texel: float, specular_depth: int, *, dim=None) -> list:
    """(k, 3) lux per grid (``grids``: (points (k, 3) m at the lattice's cell centres, axes
    (origin, u, v), shape (nu, nv)) of each): the maps' light crossing each grid's rectangle
    from its front, each point's the mean over its kernel (`SensorMap`: the grid's spacing, or
    ``texel`` m where that is finer). The rays are traced through the scene's polygons, as many
    per object as `ray_count` gives for the finest kernel at GRID_RAYS_PER_TEXEL,
    ``specular_depth`` as the solve's; zeros where the scene has no map objects."""
    objects = map_objects(scene)
    if not objects or not scene.luminaires:
        return [np.zeros((len(g[0]), 3)) for g in grids]
    from radiosity.transport.luminaires import make_sources

    maps = [sensor_map(axes, shape, texel) for _, axes, shape in grids]
    tris, mat, surf = scene_triangles(scene)
    engine, optics, offset = tracer(scene, tris, mat, surf, objects)
    for paths in light_path_batches(engine, optics, objects, make_sources(scene, dim=dim),
                                    grid_texel(grids, texel), max_events=2 * specular_depth,
                                    offset=offset, per_texel=GRID_RAYS_PER_TEXEL):
        for m, (_, (origin, u, v), _) in zip(maps, grids):
            m.splat(*crossings(paths, origin, u, v, reach=offset))
    return [m.at(pts) if len(pts) else np.zeros((0, 3)) for m, (pts, _, _) in zip(maps, grids)]


