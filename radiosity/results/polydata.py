"""A solution's elements as a pyvista.PolyData: what the VTK files (`radiosity.results.export`),
the walkthrough, the web page and `Solution.mesh` show. pyvista is imported when it is built."""

from __future__ import annotations

import numpy as np


def to_polydata(sol):
    """The solution (a `radiosity.results.solution.Solution`) as a pyvista.PolyData, one cell
    per element: cell arrays ``radiosity`` (n, 3) lm/m2, ``irradiance`` (n, 3) lux, ``direct``
    (n, 3) lux, ``caustic`` (n,) lux, ``illuminance`` (n,) lux, ``luminance`` (n,) cd/m2,
    ``reflectance``, ``emittance`` (n, 3), ``area`` (n,) m2, ``surface_id``, ``material_id``,
    ``patch_id`` (n,) int64, ``hidden`` (n,) uint8; point arrays ``radiosity`` and
    ``luminance`` interpolated to the vertices (`Solution.vertex_values`)."""
    import pyvista as pv

    corners = sol.elem_corners
    sizes = np.where(corners[:, 3] >= 0, 4, 3)
    faces = np.concatenate([np.concatenate([[s], c[:s]]) for s, c in zip(sizes, corners)]) \
        if len(corners) < 1000 else _faces_fast(corners, sizes)
    mesh = pv.PolyData(sol.vertices.copy(), faces=faces.astype(np.int64))
    cd = mesh.cell_data
    cd["radiosity"] = sol.radiosity
    cd["irradiance"] = sol.irradiance
    cd["direct"] = sol.direct
    cd["caustic"] = sol.caustic
    cd["illuminance"] = sol.illuminance
    cd["luminance"] = sol.luminance
    cd["reflectance"] = sol.reflectance
    cd["emittance"] = sol.emittance
    cd["area"] = sol.area
    cd["surface_id"] = sol.surface_id
    cd["material_id"] = sol.material_id
    cd["patch_id"] = sol.patch_id
    cd["hidden"] = sol.hidden.astype(np.uint8)
    pd = mesh.point_data
    pd["radiosity"] = sol.vertex_values(sol.radiosity)
    pd["luminance"] = sol.vertex_values(sol.luminance)
    return mesh


def _faces_fast(corners, sizes):
    quad = sizes == 4
    out = np.empty(int((sizes + 1).sum()), dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(sizes + 1)[:-1]])
    out[starts] = sizes
    for k in range(4):
        sel = quad if k == 3 else np.ones(len(corners), bool)
        out[starts[sel] + 1 + k] = corners[sel, k]
    return out
