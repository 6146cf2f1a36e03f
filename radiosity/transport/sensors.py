"""Where a sensor grid's points lie: the lattice of a ``[[grids]]`` entry and the points left out
of it. Used by the grids of every kind, the annual path's daylight coefficients and the glare's
eye points alike.

Work planes lie ``height`` above the floor (the lowest upward-facing elements) over its outline,
``margin`` in from its edges, the lattice along the plan's axes (`radiosity.scene.tasks
.plan_axes`); points off the floor are left out. Rectangle grids span ``origin`` + ``u`` +
``v``, normal u x v. Points of either kind inside a solid (by the winding number of the scene's
envelope, `radiosity.mesh.envelope`) or on a surface are left out too.

Points at cell centres, metres; the element geometry comes from the `radiosity.transport.points
.SceneRays` the points are traced with (its ``vertices``, ``elem_corners``, ``normals``,
``centroids``).
"""

from __future__ import annotations

import math

import numpy as np

from radiosity.scene import tolerances


def floor_level(normals, centroids, vertices, up) -> float | None:
    """The floor's level along ``up`` (m): the lowest of the upward-facing elements (unit
    normals (ne, 3) within 8 degrees of up, centroids (ne, 3)), or None where none faces up."""
    up = np.asarray(up, dtype=np.float64)
    floor = normals @ up > 0.99
    if not floor.any():
        return None
    return float((centroids @ up)[floor].min())


def lattice_for(grid, rays, up: np.ndarray, scene_path=None):
    """(origin, u, v, nu, nv, normal) of a grid's point lattice; points at cell centres.
    rays : the `SceneRays` of the elements (a work plane's floor is found on them)."""
    from radiosity.scene.tasks import plan_axes

    if grid.height is None:
        u, v = grid.u, grid.v
        nu = max(1, round(np.linalg.norm(u) / grid.spacing))
        nv = max(1, round(np.linalg.norm(v) / grid.spacing))
        n = np.cross(u, v)
        return grid.origin, u, v, nu, nv, n / np.linalg.norm(n)
    up = up / np.linalg.norm(up)
    e1, e2 = plan_axes(up)
    base = floor_level(rays.normals, rays.centroids, rays.vertices, up)
    if base is None:
        from radiosity.scene.errors import InputError

        raise InputError(scene_path, f"grids.{grid.name}", "the scene has no upward-facing floor for a work plane")
    floor = rays.normals @ up > 0.99
    level = rays.centroids @ up
    on_floor = floor & (level < base + 1e-6 * max(1.0, abs(base)) + 1e-9)
    corners = rays.elem_corners[on_floor]
    pts = rays.vertices[corners[corners >= 0]]
    c1, c2 = pts @ e1, pts @ e2
    lo1, hi1 = c1.min() + grid.margin, c1.max() - grid.margin
    lo2, hi2 = c2.min() + grid.margin, c2.max() - grid.margin
    nu = max(1, math.floor((hi1 - lo1) / grid.spacing + 1e-9))
    nv = max(1, math.floor((hi2 - lo2) / grid.spacing + 1e-9))
    # centre the lattice in the available range: spacing exact, the remainder split evenly
    s1 = lo1 + 0.5 * ((hi1 - lo1) - nu * grid.spacing)
    s2 = lo2 + 0.5 * ((hi2 - lo2) - nv * grid.spacing)
    origin = s1 * e1 + s2 * e2 + (base + grid.height) * up
    return origin, e1 * nu * grid.spacing, e2 * nv * grid.spacing, nu, nv, up


def grid_points(grid, rays, up, scene_path=None, *, envelope):
    """Points of a grid, with the points inside solids or on a surface dropped (both kinds of
    grid) and, for work planes, the points off the floor.

    Each point is first lifted by the surface offset along the grid's normal, so a lattice lying
    on a surface (a floor, a desk top) looks from just above it. Then a point is dropped

    * inside a solid: the generalized winding number of some component of the scene's envelope
      (``envelope``: `radiosity.mesh.envelope.Envelope`) exceeds 1/2 there, which no ray's
      direction decides (a column's top flush with the ceiling, a box on the floor);
    * on a surface: a surface crosses a short segment through the point (length 2 x
      `radiosity.scene.tolerances.GRID_ON_SURFACE` x the scene diagonal) along any of three
      orthogonal directions (a column's face or edge through the lattice), except the grid's
      own supporting surface: a face parallel to the grid facing along its normal (the floor
      under a work plane at height 0, a desk top under a grid at its height) keeps the point;
    * (work planes) off the floor: the first surface straight below does not face up at it.

    rays : the elements' `radiosity.transport.points.SceneRays`. Returns (points (k, 3) m,
    normal (3,), shape (nu, nv), index (k,) flat lattice index of each point, axes (origin, u,
    v) m)."""
    origin, u, v, nu, nv, normal = lattice_for(grid, rays, np.asarray(up, dtype=np.float64), scene_path)
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    pts = origin + ((i.ravel() + 0.5) / nu)[:, None] * u + ((j.ravel() + 0.5) / nv)[:, None] * v
    index = np.arange(nu * nv)
    lifted = pts + rays.offset * normal
    ok = ~(on_surface(lifted, rays, support=normal) | (envelope.solid_winding(lifted, rays.offset) > 0.5))
    if grid.height is not None:
        down = rays.engine.intersect(lifted, np.tile(-normal, (len(pts), 1)))
        ok &= down.hit & ~down.backface
    pts, index = pts[ok], index[ok]
    return pts, normal, (nu, nv), index, (origin, u, v)


#: the probe directions of `on_surface`: an orthonormal frame turned off the axes, so that no
#: face of an axis-aligned room lies along one of them
_PROBES = np.linalg.qr(np.array([[0.8, 0.36, 0.48], [-0.28, 0.9, -0.33], [0.53, -0.24, -0.81]]))[0].T


def on_surface(points, rays, *, support=None) -> np.ndarray:
    """(m,) bool: a surface crosses the segment of length 2 x GRID_ON_SURFACE x the scene
    diagonal centred on the point (m, 3) along one of three orthogonal directions: the point
    lies on a face or an edge (within that distance of it). ``support`` (3,) unit: faces with
    this normal (parallel to a grid and facing along its normal: the surface it lies on) do
    not count."""
    reach = tolerances.GRID_ON_SURFACE * rays.diagonal
    m = len(points)
    out = np.zeros(m, dtype=bool)
    for d in _PROBES:
        dirs = np.tile(d, (m, 1))
        hits = rays.engine.intersect(points - reach * d, dirs, tmax=2.0 * reach)
        hit = np.asarray(hits.hit, dtype=bool)
        if support is not None and hit.any():
            n = rays.normals[rays.tri_elem[np.maximum(hits.triangle, 0)]]
            hit &= ~(n @ np.asarray(support, dtype=np.float64) > 1.0 - tolerances.GRID_SUPPORT_COS)
        out |= hit
    return out
