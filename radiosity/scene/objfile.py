"""Wavefront OBJ files (and their MTL) read without trimesh, as trimesh's loader reads them.

`meshfiles.read_mesh_file` used to read every mesh file through `trimesh.load`, whose import
(scipy.spatial, scipy.optimize, networkx) costs more than the rest of a small room's load. This
reader gives the same parts for an OBJ: trimesh's (5.x) reading is the contract, because scene
files name those parts' materials, so it is reproduced here, quirks included:

- faces are grouped by their ``usemtl`` name only (faces before any ``usemtl``: material None);
  ``o`` and ``g`` do not split parts. The groups come out in the reverse order of their first
  face.
- a part's name: its ``usemtl`` name when the MTL holds more than one material; otherwise the
  object name, which is the first ``o`` line only if it comes before any ``usemtl``/``f``/``g``/
  ``s`` line; otherwise the file's name; repeats made unique as trimesh does (``name_1``...).
- a part's material: the ``usemtl`` name if the MTL defines it; else ``"material_0"`` (trimesh's
  empty material) when every face corner has a valid texture index; else None.
- polygons: in a group whose face lines all have the same count of indices, quads are split into
  all the (0, 1, 2) triangles, then all the (2, 3, 0) ones, and larger polygons are fanned; in a
  group with mixed lines each line is split in place ((0, 1, 2), (2, 3, 0); fans).
- positive indices count from 1 over the whole file's vertices; negative ones from its end.
- the MTL file: the first ``mtllib`` line's rest, looked up beside the OBJ (as given, without a
  leading slash, its base name), never outside the OBJ's folder; unreadable -> no materials;
  an MTL colour trimesh cannot use (``Kd 0.5``, two values) -> no materials at all.

Whatever this reader does not handle raises `ObjUnsupported` and the caller falls back to
trimesh: anything but ``v vt vn f o g s usemtl mtllib`` and comments (line and point elements,
free-form curves and surfaces), tabs and other whitespace than spaces and newlines, indented
keywords, ``usemtl``/``mtllib`` anywhere but at a line's start, empty ``o``/``usemtl`` names,
numbers not plain decimals, vertex lines of different lengths, index 0, faces of fewer than 3
corners, a relative (negative) index before the last vertex line (the OBJ meaning, counted from
the vertices so far, and trimesh's, from the file's last vertex, differ there), mixed index forms
in a group of same-length lines, non-UTF-8 text, MTL keys that trimesh would take as its own
arguments.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

_FLOAT = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\Z")
# a face corner: v, v/vt, v/vt/vn or v//vn
_CORNER = re.compile(r"(-?\d+)(?:/(-?\d+)(?:/(-?\d+))?|//(-?\d+))?\Z")
_OTHER_SPACE = re.compile(r"[^\S \n]")
# MTL keys trimesh would pass to SimpleMaterial as its named arguments
_MTL_CLASHES = {"image", "diffuse", "ambient", "specular", "glossiness", "name"}
_MTL_COLOURS = {"kd": "diffuse", "ka": "ambient", "ks": "specular", "ns": "glossiness"}


class ObjUnsupported(Exception):
    """The file uses something this reader does not reproduce; read it with trimesh."""


class ObjError(ValueError):
    """The file is unusable (an index out of range); the message says why (one line)."""


def read_obj(file: Path) -> list[tuple[str, str | None, np.ndarray, np.ndarray]]:
    """The parts of OBJ ``file`` in trimesh's order: (name, material or None, vertices (n, 3)
    float64 in file units (the whole file's), triangles (m, 3) int64 indices into them).
    Raises `ObjUnsupported` (use trimesh instead) or `ObjError`."""
    try:
        text = file.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        raise ObjUnsupported("not UTF-8") from None
    text = "\n{}\n".format(text.strip().replace("\r\n", "\n")).replace("\\\n", "")
    if _OTHER_SPACE.search(text):
        raise ObjUnsupported("whitespace other than spaces and newlines")
    lines = text.split("\n")[1:-1]
    nv = sum(1 for ln in lines if ln.startswith("v "))

    verts: list[list[float]] = []
    widths = {"v": None, "vt": None, "vn": None}
    n_vt = 0
    mtllib = None
    obj_name = None
    seen_start = False  # a usemtl, o, f, g or s line met (trimesh's start of the face text)
    material = None
    groups: dict[str | None, list[list[tuple]]] = {}  # material -> face lines (corners)
    n_usemtl = n_mtllib = 0
    bad = None
    for line in lines:
        if not line.strip() or line.startswith("#"):
            continue
        key, _, rest = line.partition(" ")
        if key in ("v", "vt", "vn"):
            toks = rest.split()
            if not toks or not all(_FLOAT.match(t) for t in toks):
                raise ObjUnsupported(f"'{key}' values that are not plain numbers")
            if widths[key] is None:
                widths[key] = len(toks)
            elif widths[key] != len(toks):
                raise ObjUnsupported(f"'{key}' lines of different lengths")
            if key == "v":
                if len(toks) < 3:
                    raise ObjUnsupported("a vertex with fewer than 3 coordinates")
                verts.append([float(t) for t in toks[:3]])
            elif key == "vt":
                n_vt += 1
            continue
        if key == "f":
            seen_start = True
            toks = rest.split()
            corners = [_CORNER.match(t) for t in toks]
            if len(toks) < 3 or not all(corners):
                raise ObjUnsupported("a face line of another form")
            face = []
            for m in corners:
                v, vt, vn, vn2 = (None if g is None else int(g) for g in m.groups())
                if 0 in (v, vt, vn, vn2):
                    raise ObjUnsupported("index 0")
                if v < 0 and len(verts) != nv:
                    raise ObjUnsupported("a relative index before the last vertex")
                if not -nv <= v <= nv:
                    bad = v if bad is None else bad  # raised once nothing unsupported is left
                    v = 1
                form = "v/vt/vn" if vn is not None else "v/vt" if vt is not None \
                    else "v//vn" if vn2 is not None else "v"
                face.append((v, vt, form))
            groups.setdefault(material, []).append(face)
            continue
        if key in ("o", "g", "s", "usemtl") and rest == "" and line == key:
            continue  # a bare keyword: not a starter in trimesh's reading, and names nothing
        if key == "usemtl":
            n_usemtl += 1
            name = line[6:].strip()
            if not name:
                raise ObjUnsupported("an empty usemtl name")
            seen_start = True
            material = name
        elif key == "o":
            name = line[2:].strip()
            if not name:
                raise ObjUnsupported("an empty object name")
            if not seen_start:
                obj_name = name
            seen_start = True
        elif key in ("g", "s"):
            seen_start = True
        elif key == "mtllib":
            n_mtllib += 1
            if mtllib is None:
                mtllib = line[6:].strip()
        else:
            raise ObjUnsupported(f"'{key}' lines")
    if text.count("usemtl") != n_usemtl or text.count("mtllib") != n_mtllib:
        raise ObjUnsupported("'usemtl' or 'mtllib' inside a line")

    materials = {} if mtllib is None else _read_mtl(file, mtllib)
    triangulated = [(mat, *_triangulate(faces, nv, n_vt)) for mat, faces in groups.items()]
    if bad is not None:
        raise ObjError(f"a face refers to vertex {bad}, but the file has {nv} vertices")
    V = np.array(verts, dtype=np.float64).reshape(-1, 3)
    parts = []
    taken: set[str] = set()
    for mat, tris, uv_ok in reversed(triangulated):
        if len(materials) > 1 and mat is not None:
            name = mat
        elif obj_name is not None:
            name = obj_name
        else:
            name = os.path.basename(os.fspath(file))
        name = _unique_name(name, taken)
        taken.add(name)
        if mat in materials:
            mname = mat
        elif uv_ok:
            mname = "material_0"  # trimesh's empty material, given to a part with UVs
        else:
            mname = None
        parts.append((name, mname, V, tris))
    return parts


def _triangulate(faces: list[list[tuple]], nv: int, n_vt: int) -> tuple[np.ndarray, bool]:
    """(m, 3) vertex indices of one material group's face lines, in trimesh's order, and
    whether trimesh would give it UV coordinates (every corner a valid texture index)."""
    cols = [sum(len(form.replace("//", "/").split("/")) for _, _, form in f) for f in faces]
    if all(c == cols[0] for c in cols):  # trimesh's vectorized path
        forms = {form for f in faces for _, _, form in f}
        if len(forms) != 1 or len({len(f) for f in faces}) != 1:
            raise ObjUnsupported("mixed index forms in one group")
        k = len(faces[0])
        poly = np.array([[v for v, _, _ in f] for f in faces], dtype=np.int64)
        if k == 3:
            idx = poly
        elif k == 4:
            idx = np.vstack((poly[:, [0, 1, 2]], poly[:, [2, 3, 0]]))
        else:
            idx = np.concatenate([np.stack([np.full(k - 2, p[0]), p[1:-1], p[2:]], axis=1)
                                  for p in poly])
    else:  # trimesh's per-line path
        rows = []
        for f in faces:
            v = [c[0] for c in f]
            if len(v) == 4:
                rows += [[v[0], v[1], v[2]], [v[2], v[3], v[0]]]
            else:
                rows.extend([v[0], v[i + 1], v[i + 2]] for i in range(len(v) - 2))
        idx = np.array(rows, dtype=np.int64)
    tris = np.where(idx > 0, idx - 1, nv + idx)
    vts = [vt for f in faces for _, vt, _ in f]
    uv_ok = (n_vt > 0 and all(vt is not None for vt in vts)
             and all(-n_vt <= vt <= n_vt for vt in vts))
    return tris, uv_ok


def _unique_name(start: str, taken: set[str]) -> str:
    """``start``, or ``start_N`` with the first free N (counting on from a trailing ``_N``), as
    trimesh names repeated geometry."""
    if start not in taken:
        return start
    fmt, inc = start + "_{}", 0
    head, sep, tail = start.rpartition("_")
    if sep:
        try:
            inc, fmt = int(tail), head + "_{}"
        except ValueError:
            pass
    for i in range(inc + 1, 2 + inc + len(taken)):
        if fmt.format(i) not in taken:
            return fmt.format(i)
    raise AssertionError("unreachable: fewer names taken than tried")


def _read_mtl(obj_file: Path, name: str) -> set[str]:
    """The material names of MTL ``name`` beside ``obj_file`` as trimesh reads them (empty
    when it finds no file or would reject a colour)."""
    parent = Path(os.path.dirname(os.path.abspath(os.fspath(obj_file)))).resolve()
    data = None
    for cand in (name.strip(), name.strip().lstrip("/"), os.path.split(name)[-1]):
        path = (parent / cand.strip()).resolve()
        if not path.is_relative_to(parent):
            continue
        if path.exists():
            if not path.is_file():
                return set()
            data = path.read_bytes()
            break
    if data is None:
        return set()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise ObjUnsupported("an MTL file that is not UTF-8") from None
    materials: dict[str, dict] = {}
    current = None
    for line in str.splitlines(text.strip()):
        split = line.strip().split()
        if len(split) <= 1:
            continue
        key = split[0].lower()
        if key == "newmtl":
            if current is not None:
                materials[current["name"]] = current
            current = {"name": " ".join(split[1:])}
        elif current is None:
            continue
        elif key in _MTL_COLOURS:
            try:
                value = [float(x) for x in split[1:]]
            except ValueError:
                continue
            current[_MTL_COLOURS[key]] = value[0] if len(value) == 1 else value
        elif key in _MTL_CLASHES:
            raise ObjUnsupported(f"MTL key '{split[0]}'")
    if current:
        materials[current["name"]] = current
    for m in materials.values():
        for key in ("ambient", "diffuse", "specular"):
            c = m.get(key)
            if isinstance(c, float) and c != 0 or isinstance(c, list) and len(c) not in (3, 4):
                return set()  # trimesh's SimpleMaterial rejects it, and with it every material
    return set(materials)
