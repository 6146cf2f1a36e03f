"""Mesh files (OBJ, glTF, PLY, STL, ... whatever trimesh reads) as triangles in metres.

OBJ files are read by `objfile.read_obj`, which gives the parts trimesh gives without trimesh's
imports (about a second of scipy and networkx); an OBJ using what that reader does not handle is
read by trimesh, like every other format.

`radiosity.scene.load` maps each part's material name onto the scene's ``[materials]`` and turns
a `MeshFileError` into an `InputError` naming the scene file and the key.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from radiosity.scene import tolerances
from radiosity.scene.geometry import polygon_normal_area


class MeshFileError(ValueError):
    """A mesh file that cannot be used; the message says why (one line)."""


@dataclass(frozen=True)
class MeshPart:
    """The faces of one geometry node of a mesh file.

    name : the geometry's name in the file
    material : the name of its material in the file, or None
    triangles : (n, 3, 3) float64, metres, in the file's winding; zero-area faces left out
    """

    name: str
    material: str | None
    triangles: np.ndarray


def read_mesh_file(file: Path, scale: float, label: str | None = None) -> list[MeshPart]:
    """The parts of mesh ``file``, every vertex placed by its node's transform and multiplied by
    ``scale`` (metres per file unit). ``label`` names the file in messages (default: its name).
    Raises `MeshFileError` for an unreadable file, non-finite coordinates or no faces at all."""
    label = label or file.name
    if file.suffix.lower() == ".obj":
        from radiosity.scene.objfile import ObjError, ObjUnsupported, read_obj

        try:
            obj_parts = read_obj(file)
        except ObjError as exc:
            raise MeshFileError(f"cannot read mesh file '{label}': {exc}") from None
        except ObjUnsupported:
            obj_parts = None  # trimesh reads it
        if obj_parts is not None:
            parts = []
            for name, material, verts, faces in obj_parts:
                verts = verts * scale
                part = _part(name, material, verts[np.unique(faces)], verts, faces, label)
                if part is not None:
                    parts.append(part)
            if not parts:
                raise MeshFileError(f"mesh file '{label}' has no faces")
            return parts
    return read_with_trimesh(file, scale, label)


def read_with_trimesh(file: Path, scale: float, label: str) -> list[MeshPart]:
    """`read_mesh_file` through `trimesh.load` (any format it reads)."""
    import trimesh  # heavy import, only when a scene has mesh files other than plain OBJ

    try:
        loaded = trimesh.load(file, force="scene", process=False)
    except Exception as exc:  # trimesh raises many types for unreadable files
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise MeshFileError(f"cannot read mesh file '{label}': {why}") from None
    parts = []
    for node in loaded.graph.nodes_geometry:
        transform, geom_name = loaded.graph[node]
        geom = loaded.geometry[geom_name]
        if not hasattr(geom, "faces") or len(geom.faces) == 0:
            continue
        verts = trimesh.transformations.transform_points(np.asarray(geom.vertices, float), transform) * scale
        mat = getattr(getattr(geom, "visual", None), "material", None)
        part = _part(geom_name, getattr(mat, "name", None), verts, verts, np.asarray(geom.faces), label)
        if part is not None:
            parts.append(part)
    if not parts:
        raise MeshFileError(f"mesh file '{label}' has no faces")
    return parts


def _part(name: str, material: str | None, used: np.ndarray, verts: np.ndarray, faces: np.ndarray,
          label: str) -> MeshPart | None:
    """The part of triangles ``verts[faces]`` ((n, 3) float64 metres, (m, 3) indices) without its
    zero-area ones (None if none is left); ``used``: the vertices the faces use, which must be
    finite."""
    if not np.all(np.isfinite(used)):
        raise MeshFileError(f"mesh file '{label}' has NaN or infinite coordinates")
    keep = []
    for face in faces:
        tri = verts[face]
        _, area = polygon_normal_area(tri)
        if area <= tolerances.DEGENERATE_AREA * max(np.ptp(tri, axis=0).max(), 1e-30) ** 2:
            continue  # CAD exports carry zero-area triangles; they emit and receive nothing
        keep.append(tri)
    if not keep:
        return None
    return MeshPart(name=name, material=material or None, triangles=np.array(keep, dtype=np.float64))
