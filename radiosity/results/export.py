"""Write a solution's lit mesh for other tools: VTK (.vtp, .vtk, .vtu) through pyvista, glTF
(.glb) and PLY with tone-mapped vertex colours.

VTK files carry the cell arrays of DESIGN.md (radiosity, irradiance, illuminance, luminance,
reflectance, emittance, area, surface_id, material_id, patch_id) and the point arrays radiosity
and luminance interpolated to vertices.

The vertex colours are the project's one tone curve (`raytrace.optics.tonemap`, curve "clip"),
applied to the vertices' ``radiosity / pi`` (cd/m2) at the exposure of `solution_exposure` (the
95th percentile of the visible elements' luminance shown at 0.8, as in the viewer):

* glTF: ``COLOR_0`` holds the display-LINEAR values as float32 RGBA (glTF 2.0 defines vertex
  colours as linear; a viewer applies the sRGB curve itself). The material is unlit
  (``KHR_materials_unlit``), so a viewer shows the colours as they are: they ARE the lighting.
  Written by `glb_bytes` (a minimal GLB writer: positions, triangle indices, colours).
* PLY: 8-bit sRGB codes (`display_colors`), what PLY readers expect (written through trimesh).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from radiosity.errors import InputError
from radiosity.results.solution import Solution
from raytrace.atomic import atomic_write
from raytrace.optics import tonemap

FORMATS = (".vtp", ".vtk", ".vtu", ".glb", ".ply")  # and .html through radiosity.results.viewer


def to_polydata(sol: Solution):
    """The solution as a pyvista.PolyData, one cell per element."""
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


def solution_exposure(sol: Solution) -> float:
    """The automatic exposure (display units per cd/m2) of a solution's outputs: rule
    "percentile" of `raytrace.optics.tonemap.auto_exposure` on the luminance (cd/m2) of the
    visible elements (the 95th percentile is shown at 0.8)."""
    return tonemap.auto_exposure(sol.luminance[~sol.hidden], "percentile")


def display_linear(sol: Solution, exposure: float | None = None) -> np.ndarray:
    """(nv, 3) float64 display-linear vertex colours in [0, 1]: ``radiosity / pi`` at the
    vertices times ``exposure`` (None: `solution_exposure`), through the "clip" tone curve."""
    k = solution_exposure(sol) if exposure is None else float(exposure)
    return tonemap.tone_map(sol.vertex_values(sol.radiosity) / np.pi, k, curve="clip")


def display_colors(sol: Solution, exposure: float | None = None) -> np.ndarray:
    """(nv, 4) uint8 vertex colours: `display_linear` sRGB-encoded (`tonemap.to_srgb8`), alpha 255."""
    rgb = tonemap.to_srgb8(display_linear(sol, exposure))
    return np.concatenate([rgb, np.full((len(rgb), 1), 255, dtype=np.uint8)], axis=1)


def glb_bytes(vertices: np.ndarray, faces: np.ndarray, colors: np.ndarray) -> bytes:
    """A binary glTF 2.0 file of one triangle mesh.

    vertices : (nv, 3) float, metres; faces : (nf, 3) int, counter-clockwise seen from the lit
    side; colors : (nv, 3) float, display-linear in [0, 1] (COLOR_0, float32 VEC4, alpha 1).
    The material is unlit and one-sided.
    """
    import json
    import struct

    pos = np.ascontiguousarray(vertices, dtype=np.float32)
    idx = np.ascontiguousarray(faces, dtype=np.uint32).ravel()
    col = np.ascontiguousarray(np.concatenate([np.asarray(colors, dtype=np.float32),
                                               np.ones((len(pos), 1), np.float32)], axis=1))
    blobs = [pos.tobytes(), col.tobytes(), idx.tobytes()]
    views, offset = [], 0
    for blob, target in zip(blobs, (34962, 34962, 34963)):  # ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(blob), "target": target})
        offset += len(blob)  # float32 and uint32 blobs keep 4-byte alignment
    lo = pos.min(axis=0).tolist() if len(pos) else [0.0] * 3
    hi = pos.max(axis=0).tolist() if len(pos) else [0.0] * 3
    gltf = {
        "asset": {"version": "2.0", "generator": "radiosity"},
        "extensionsUsed": ["KHR_materials_unlit"],
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "COLOR_0": 1}, "indices": 2,
                                    "material": 0, "mode": 4}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0.0,
                                                "roughnessFactor": 1.0},
                       "extensions": {"KHR_materials_unlit": {}}}],
        "buffers": [{"byteLength": offset}],
        "bufferViews": views,
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": len(pos), "type": "VEC3", "min": lo, "max": hi},
            {"bufferView": 1, "componentType": 5126, "count": len(pos), "type": "VEC4"},
            {"bufferView": 2, "componentType": 5125, "count": len(idx), "type": "SCALAR"},
        ],
    }
    js = json.dumps(gltf, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    binary = b"".join(blobs)
    binary += b"\0" * (-len(binary) % 4)
    total = 12 + 8 + len(js) + 8 + len(binary)
    return (struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<I4s", len(js), b"JSON") + js
            + struct.pack("<I4s", len(binary), b"BIN\0") + binary)


def export(sol: Solution, path) -> Path:
    """Write ``sol`` to ``path``; the suffix picks the format (see FORMATS)."""
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise InputError(path, None, f"unknown export format '{path.suffix}' (use one of {', '.join(FORMATS)})")
    return atomic_write(path, file_writer(sol, path.suffix))


def file_writer(sol: Solution, suffix: str, run_id: str | None = None):
    """A writer(tmp_path) of ``sol`` in the format of ``suffix`` (see FORMATS); a VTK file
    carries ``run_id`` in its field data (the run id of the solution set it belongs to)."""
    suffix = suffix.lower()
    if suffix in (".vtp", ".vtk", ".vtu"):
        def write_vtk(tmp):
            mesh = to_polydata(sol)
            if run_id is not None:
                mesh.field_data["run_id"] = np.array([run_id])
            if suffix == ".vtu":
                mesh = mesh.cast_to_unstructured_grid()
            mesh.save(tmp, binary=True)  # the temporary name ends in the suffix VTK picks by
        return write_vtk

    def write_mesh(tmp):
        corners = sol.elem_corners
        quad = corners[:, 3] >= 0
        faces = np.concatenate([corners[:, :3], corners[quad][:, [0, 2, 3]]])
        if suffix == ".glb":
            data = glb_bytes(sol.vertices, faces, display_linear(sol))
        else:
            import trimesh

            mesh = trimesh.Trimesh(vertices=sol.vertices, faces=faces, vertex_colors=display_colors(sol),
                                   process=False)
            data = mesh.export(file_type="ply")
        Path(tmp).write_bytes(data)
    return write_mesh
