"""A solution's elements as a pyvista.PolyData: what the VTK files (`radiosity.results.export`),
the walkthrough, the web page and `Solution.mesh` show. pyvista is imported when it is built."""

from __future__ import annotations

import numpy as np


def solution_arrays(sol) -> tuple[dict, dict]:
    """The VTK files' arrays of ``sol`` (a `radiosity.results.solution.Solution`): ({cell array
    name: (ne, ...)}, {point array name: (nv, ...)}), in file order: cell arrays ``radiosity``
    (n, 3) lm/m2, ``irradiance`` (n, 3) lux, ``direct`` (n, 3) lux, ``caustic`` (n,) lux,
    ``illuminance`` (n,) lux, ``luminance`` (n,) cd/m2, ``reflectance``, ``emittance`` (n, 3),
    ``area`` (n,) m2, ``surface_id``, ``material_id``, ``patch_id`` (n,) int64, ``hidden`` (n,)
    uint8; point arrays ``radiosity`` and ``luminance`` interpolated to the vertices
    (`Solution.vertex_values`)."""
    cells = {"radiosity": sol.radiosity, "irradiance": sol.irradiance, "direct": sol.direct,
             "caustic": sol.caustic, "illuminance": sol.illuminance, "luminance": sol.luminance,
             "reflectance": sol.reflectance, "emittance": sol.emittance, "area": sol.area,
             "surface_id": sol.surface_id, "material_id": sol.material_id, "patch_id": sol.patch_id,
             "hidden": sol.hidden.astype(np.uint8)}
    # one reconstruction of both (its stencils and planes are per vertex, its fits per column):
    # half the export's time, the values within 1e-15 of two separate calls
    both = sol.vertex_values(np.column_stack([sol.radiosity, sol.luminance]))
    points = {"radiosity": np.ascontiguousarray(both[:, :3]), "luminance": np.ascontiguousarray(both[:, 3])}
    return cells, points


def to_polydata(sol):
    """The solution (a `radiosity.results.solution.Solution`) as a pyvista.PolyData, one cell
    per element, with the arrays of `solution_arrays`."""
    import pyvista as pv

    corners = sol.elem_corners
    sizes = np.where(corners[:, 3] >= 0, 4, 3)
    faces = np.concatenate([np.concatenate([[s], c[:s]]) for s, c in zip(sizes, corners)]) \
        if len(corners) < 1000 else _faces_fast(corners, sizes)
    mesh = pv.PolyData(sol.vertices.copy(), faces=faces.astype(np.int64))
    cells, points = solution_arrays(sol)
    for name, values in cells.items():
        mesh.cell_data[name] = values
    for name, values in points.items():
        mesh.point_data[name] = values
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
