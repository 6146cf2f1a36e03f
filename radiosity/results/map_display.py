"""Display of the illumination maps (`radiosity.transport.illumination_maps`) at texel resolution:
the maps' nodes as a VTK point cloud (``OUT/illumination_maps.vtp``), the elements under them
found by plane and extent (`elements_on_map`, for the glTF textures of
`radiosity.results.export.map_textures`), and a solution split to about texel size for the
render pass (`display_solution`)."""

from __future__ import annotations

import math

import numpy as np

from radiosity.transport.illumination_maps import IlluminationMaps, PlaneMap
from raytrace.optics.colour import LUMINOUS


def maps_polydata(maps: IlluminationMaps):
    """The maps as a pyvista.PolyData point cloud for display: one point per node with area
    (texel resolution), point arrays ``irradiance`` (n, 3) lux, ``illuminance`` (n,) lux (Y),
    ``area`` (n,) m2 (the node's share of its polygon: illuminance x area sums to the flux),
    ``polygon`` (n,) int64 (the receiving polygon's index)."""
    import pyvista as pv

    pts, e, poly, area = [np.zeros((0, 3))], [np.zeros((0, 3))], [np.zeros(0, np.int64)], [np.zeros(0)]
    for p, m in sorted(maps.maps.items()):
        ok = m.area.reshape(-1) > 0
        pts.append(m.node_points()[ok])
        e.append(m.irradiance.reshape(-1, 3)[ok])
        poly.append(np.full(int(ok.sum()), p, dtype=np.int64))
        area.append(m.area.reshape(-1)[ok])
    cloud = pv.PolyData(np.concatenate(pts))
    irr = np.concatenate(e)
    cloud.point_data["irradiance"] = irr
    cloud.point_data["illuminance"] = irr @ LUMINOUS
    cloud.point_data["polygon"] = np.concatenate(poly)
    cloud.point_data["area"] = np.concatenate(area)
    return cloud


def vtp_writer(maps: IlluminationMaps):
    """A writer(tmp_path, run_id) of the maps' point cloud (`maps_polydata`) as a .vtp."""

    def write(tmp, run_id):
        cloud = maps_polydata(maps)
        cloud.field_data["run_id"] = np.array([run_id])
        cloud.save(tmp, binary=True)

    return write


def elements_on_map(sol, m: PlaneMap, taken=None) -> np.ndarray:
    """(ne,) bool: the solution's elements lying on the map's polygon (same plane and facing,
    centroid within the node lattice), not already ``taken``."""
    diag = float(np.linalg.norm(np.ptp(sol.vertices, axis=0)))
    nu, nv = m.shape
    rel = sol.centroid - m.origin
    a, b = rel @ m.u / m.step[0], rel @ m.v / m.step[1]
    sel = ((sol.normal @ m.normal > 0.999) & (np.abs(rel @ m.normal) < 1e-6 * diag)
           & (a >= -0.5) & (a <= nu - 0.5) & (b >= -0.5) & (b <= nv - 0.5))
    return sel if taken is None else sel & ~taken


#: a display element is split into at most this many sub-elements per side
MAX_DISPLAY_SPLIT = 16
#: ... and only where the map's detail over it spans more than this fraction of its radiosity
DISPLAY_DETAIL = 0.05


def display_solution(sol):
    """The solution with the elements under the maps split to about texel size for display (the
    render pass reads the map's detail through it): each quadrilateral element (a parallelogram)
    of a mapped polygon becomes k x k sub-elements, k = its side over the texel (at most
    MAX_DISPLAY_SPLIT), whose radiosity is ``B + rho (E_map - mean E_map)``: the map's detail
    about the element's own value, so each element keeps its mean. Triangles, elements off the
    maps and elements whose detail spans less than DISPLAY_DETAIL of their radiosity are kept
    as they are. Returns ``sol`` itself where it has no maps."""
    from dataclasses import replace

    if sol.maps is None or not sol.maps.maps:
        return sol
    texel = sol.maps.texel
    taken = np.zeros(len(sol.area), dtype=bool)
    new_v, new_rows, parent, values = [], [], [], []
    nv0 = len(sol.vertices)
    count = nv0
    for m in sol.maps.maps.values():
        sel = np.flatnonzero(elements_on_map(sol, m, taken) & (sol.elem_corners[:, 3] >= 0))
        taken[sel] = True
        for e in sel:
            c = sol.elem_corners[e]
            a, b, d = sol.vertices[c[0]], sol.vertices[c[1]], sol.vertices[c[3]]
            k = int(np.clip(math.ceil(math.sqrt(sol.area[e]) / texel), 1, MAX_DISPLAY_SPLIT))
            g = np.arange(k + 1) / k
            s, t = np.meshgrid(g, g, indexing="ij")
            pts = a + s.reshape(-1, 1) * (b - a) + t.reshape(-1, 1) * (d - a)
            idx = count + np.arange((k + 1) ** 2).reshape(k + 1, k + 1)
            count += (k + 1) ** 2
            new_v.append(pts)
            rows = np.stack([idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(),
                             idx[:-1, 1:].ravel()], axis=1)
            gc = (np.arange(k) + 0.5) / k
            sc, tc = np.meshgrid(gc, gc, indexing="ij")
            centres = a + sc.reshape(-1, 1) * (b - a) + tc.reshape(-1, 1) * (d - a)
            e_map = m.sample(centres)
            detail = sol.reflectance[e] * (e_map - e_map.mean(axis=0))
            if np.ptp(detail @ LUMINOUS) <= DISPLAY_DETAIL * max(float(sol.radiosity[e] @ LUMINOUS), 1e-300):
                count -= (k + 1) ** 2  # no detail worth showing: the element stays whole
                new_v.pop()
                taken[e] = False
                continue
            values.append(sol.radiosity[e] + detail)
            new_rows.append(rows)
            parent.append(np.full(k * k, e))
    if not new_rows:
        return sol
    keep = np.flatnonzero(~taken)
    sub_parent = np.concatenate(parent)
    rows = np.concatenate(new_rows)
    vertices = np.concatenate([sol.vertices] + new_v)
    split = np.concatenate([np.full(len(r), len(r), dtype=np.float64) for r in new_rows])
    parent = np.concatenate([keep, sub_parent])
    per = lambda arr: arr[parent]  # noqa: E731
    return replace(
        sol, vertices=vertices, elem_corners=np.concatenate([sol.elem_corners[keep], rows]),
        radiosity=np.concatenate([sol.radiosity[keep]] + values),
        irradiance=per(sol.irradiance), direct=per(sol.direct), reflectance=per(sol.reflectance),
        emittance=per(sol.emittance), area=np.concatenate([sol.area[keep], sol.area[sub_parent] / split]),
        normal=per(sol.normal),
        centroid=np.concatenate([sol.centroid[keep], vertices[rows].mean(axis=1)]),
        surface_id=per(sol.surface_id), material_id=per(sol.material_id), patch_id=per(sol.patch_id),
        hidden=per(sol.hidden), caustic=per(sol.caustic),
        hanging=np.zeros((0, 3), dtype=np.int64), maps=None)
