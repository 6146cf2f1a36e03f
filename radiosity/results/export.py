"""Write a solution's lit mesh for other tools: VTK .vtp by a direct XML writer
(`radiosity.results.vtp`), .vtk and .vtu through pyvista, glTF
(.glb) and PLY with tone-mapped vertex colours.

VTK files carry the cell arrays of docs/outputs.md (radiosity, irradiance, illuminance, luminance,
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

Where the solution has illumination maps (light by way of glass solids and faceted mirrors,
`radiosity.transport.illumination_maps`), the glTF draws each mapped polygon textured at the
maps' texel resolution (`map_textures`), and `radiosity solve` writes the maps as a fine point
cloud, ``OUT/illumination_maps.vtp`` (point arrays ``irradiance``, ``illuminance``, lux).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from radiosity.results.polydata import solution_arrays, to_polydata
from radiosity.scene.errors import InputError
from radiosity.results.solution import Solution
from raytrace.atomic import atomic_write
from raytrace.optics import tonemap

FORMATS = (".vtp", ".vtk", ".vtu", ".glb", ".ply")  # and .html through radiosity.results.viewer


def write_vtp(sol: Solution, path, run_id: str | None = None) -> None:
    """``sol`` as a .vtp file at ``path`` by the direct writer (`radiosity.results.vtp`): the
    arrays of `to_polydata`, their dtypes kept, ``run_id`` as a field-data string; no pyvista."""
    from radiosity.results.vtp import polydata_bytes, polygon_cells

    conn, offsets = polygon_cells(sol.elem_corners)
    cells, points = solution_arrays(sol)
    data = polydata_bytes(np.asarray(sol.vertices, np.float64), conn, offsets, cell_data=cells,
                          point_data=points, field_data={"run_id": [run_id]} if run_id is not None else None)
    Path(path).write_bytes(data)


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


def glb_bytes(vertices: np.ndarray, faces: np.ndarray, colors: np.ndarray, textured=()) -> bytes:
    """A binary glTF 2.0 file of one triangle mesh, and optionally textured primitives.

    vertices : (nv, 3) float, metres; faces : (nf, 3) int, counter-clockwise seen from the lit
    side; colors : (nv, 3) float, display-linear in [0, 1] (COLOR_0, float32 VEC4, alpha 1).
    textured : [(vertices (k, 3), faces (f, 3), uv (k, 2) float, PNG bytes (sRGB))], each one
    more primitive with its own texture (the illumination maps: `map_textures`).
    The materials are unlit and one-sided.
    """
    import json
    import struct

    pos = np.ascontiguousarray(vertices, dtype=np.float32)
    idx = np.ascontiguousarray(faces, dtype=np.uint32).ravel()
    col = np.ascontiguousarray(np.concatenate([np.asarray(colors, dtype=np.float32),
                                               np.ones((len(pos), 1), np.float32)], axis=1))
    blobs, views, accessors, offset = [], [], [], 0

    def add(blob, target=None):
        nonlocal offset
        view = {"buffer": 0, "byteOffset": offset, "byteLength": len(blob)}
        if target is not None:
            view["target"] = target
        blobs.append(blob + b"\0" * (-len(blob) % 4))  # every view starts 4-byte aligned
        views.append(view)
        offset += len(blobs[-1])
        return len(views) - 1

    def accessor(arr, kind, ctype, target, bounds=False):
        a = {"bufferView": add(arr.tobytes(), target), "componentType": ctype,
             "count": len(arr) if kind != "SCALAR" else arr.size, "type": kind}
        if bounds:
            a["min"] = arr.min(axis=0).tolist() if len(arr) else [0.0] * 3
            a["max"] = arr.max(axis=0).tolist() if len(arr) else [0.0] * 3
        accessors.append(a)
        return len(accessors) - 1

    unlit = {"KHR_materials_unlit": {}}
    prims = [{"attributes": {"POSITION": accessor(pos, "VEC3", 5126, 34962, True),
                             "COLOR_0": accessor(col, "VEC4", 5126, 34962)},
              "indices": accessor(idx, "SCALAR", 5125, 34963), "material": 0, "mode": 4}]
    materials = [{"pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0.0,
                                           "roughnessFactor": 1.0}, "extensions": unlit}]
    images, textures = [], []
    for tv, tf, uv, png in textured:
        p = np.ascontiguousarray(tv, dtype=np.float32)
        images.append({"bufferView": add(bytes(png)), "mimeType": "image/png"})
        textures.append({"source": len(images) - 1, "sampler": 0})
        materials.append({"pbrMetallicRoughness": {"baseColorTexture": {"index": len(textures) - 1},
                                                   "metallicFactor": 0.0, "roughnessFactor": 1.0},
                          "extensions": unlit})
        prims.append({"attributes": {"POSITION": accessor(p, "VEC3", 5126, 34962, True),
                                     "TEXCOORD_0": accessor(np.ascontiguousarray(uv, dtype=np.float32),
                                                            "VEC2", 5126, 34962)},
                      "indices": accessor(np.ascontiguousarray(tf, dtype=np.uint32).ravel(), "SCALAR",
                                          5125, 34963),
                      "material": len(materials) - 1, "mode": 4})
    gltf = {
        "asset": {"version": "2.0", "generator": "radiosity"},
        "extensionsUsed": ["KHR_materials_unlit"],
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": prims}],
        "materials": materials,
        "buffers": [{"byteLength": offset}],
        "bufferViews": views,
        "accessors": accessors,
    }
    if textures:  # linear filtering, clamped at the polygon's edges
        gltf.update(images=images, textures=textures,
                    samplers=[{"magFilter": 9729, "minFilter": 9729, "wrapS": 33071, "wrapT": 33071}])
    js = json.dumps(gltf, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    binary = b"".join(blobs)
    total = 12 + 8 + len(js) + 8 + len(binary)
    return (struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<I4s", len(js), b"JSON") + js
            + struct.pack("<I4s", len(binary), b"BIN\0") + binary)


def map_textures(sol: Solution, exposure: float | None = None):
    """The illumination maps (``sol.maps``) as textures: for each map, the elements of its
    polygon (found by plane and extent) as one textured primitive, the texture one pixel per
    node showing ``(B - rho c + rho E_map) / pi`` (B, c the radiosity and caustic interpolated to
    the node from the vertex values, E_map the map's irradiance at texel resolution), through
    the same exposure and tone curve as the vertex colours.

    Returns ([(vertices (k, 3), faces (f, 3), uv (k, 2), PNG bytes)], (ne,) bool: the elements
    drawn textured)."""
    import io

    from PIL import Image
    from scipy.interpolate import LinearNDInterpolator, NearestNDInterpolator

    from radiosity.results.map_display import elements_on_map

    taken = np.zeros(len(sol.area), dtype=bool)
    if sol.maps is None or not sol.maps.maps:
        return [], taken
    k = solution_exposure(sol) if exposure is None else float(exposure)
    vb = sol.vertex_values(sol.radiosity)
    vc = sol.vertex_values(sol.caustic)
    out = []
    for m in sol.maps.maps.values():
        nu, nv = m.shape
        sel = elements_on_map(sol, m, taken)
        if not sel.any():
            continue
        taken |= sel
        corners = sol.elem_corners[sel]
        quad = corners[:, 3] >= 0
        tris = np.concatenate([corners[:, :3], corners[quad][:, [0, 2, 3]]])
        used, local = np.unique(tris, return_inverse=True)
        pts = sol.vertices[used]
        uv2 = np.stack([(pts - m.origin) @ m.u, (pts - m.origin) @ m.v], axis=1)
        nodes = m.node_points()
        nq = np.stack([(nodes - m.origin) @ m.u, (nodes - m.origin) @ m.v], axis=1)
        vals = np.concatenate([vb[used], vc[used, None]], axis=1)
        f = LinearNDInterpolator(uv2, vals)(nq)
        miss = np.isnan(f[:, 0])
        if miss.any():
            f[miss] = NearestNDInterpolator(uv2, vals)(nq[miss])
        rho = sol.reflectance[sel].mean(axis=0)
        e_map = m.irradiance.reshape(-1, 3)
        has = (m.area.reshape(-1) > 0)[:, None]
        B = np.where(has, np.maximum(f[:, :3] - rho * f[:, 3:4] + rho * e_map, 0.0), f[:, :3])
        rgb = tonemap.to_srgb8(tonemap.tone_map(B / np.pi, k, curve="clip"))
        img = rgb.reshape(nu, nv, 3).transpose(1, 0, 2)  # row j = v, column i = u
        buf = io.BytesIO()
        Image.fromarray(np.ascontiguousarray(img, dtype=np.uint8)).save(buf, format="PNG")
        uv = np.stack([(uv2[:, 0] / m.step[0] + 0.5) / nu, (uv2[:, 1] / m.step[1] + 0.5) / nv], axis=1)
        out.append((pts, local.reshape(-1, 3), uv, buf.getvalue()))
    return out, taken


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
    if suffix == ".vtp":
        return lambda tmp: write_vtp(sol, tmp, run_id)
    if suffix in (".vtk", ".vtu"):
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
        if suffix == ".glb":  # the illumination maps' polygons textured at texel resolution
            textured, taken = map_textures(sol)
            keep = np.concatenate([~taken, ~taken[quad]])
            data = glb_bytes(sol.vertices, faces[keep], display_linear(sol), textured)
        else:
            import trimesh

            mesh = trimesh.Trimesh(vertices=sol.vertices, faces=faces, vertex_colors=display_colors(sol),
                                   process=False)
            data = mesh.export(file_type="ply")
        Path(tmp).write_bytes(data)
    return write_mesh
