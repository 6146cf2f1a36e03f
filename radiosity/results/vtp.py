"""A direct writer of VTK XML PolyData (.vtp): polygons, cell, point and field arrays, appended raw
binary, zlib-compressed blocks. What `radiosity solve` writes as OUT/solution.vtp without building
a pyvista/VTK object first (importing pyvista and filling a vtkPolyData cost about as much as the
rest of the export; issue 21, part 4).

The file is the one vtkXMLPolyDataWriter writes with ``SetDataModeToAppended``,
``EncodeAppendedDataOff`` and its default `vtkZLibDataCompressor` (VTK file format 1.0,
``header_type="UInt64"``): each array is a header of UInt64s (number of blocks, uncompressed block
size, uncompressed size of the last block, then each block's compressed size) followed by the
compressed blocks, all after ``<AppendedData encoding="raw">_``; ``offset`` is each array's start
after the underscore. Polygons are ``connectivity`` (Int64 vertex indices, cell after cell) and
``offsets`` (Int64, the end of each cell in ``connectivity``: file format 1.0, no leading 0).
String arrays are their UTF-8 bytes, each string NUL-terminated (what VTK reads back).

Arrays keep their dtype (float64, int64, uint8, ...): a reader sees the arrays the solution holds.
"""

from __future__ import annotations

import zlib

import numpy as np

BLOCK = 1 << 15  # VTK's default compressor block size (32 KiB)
LEVEL = 1  # zlib level 1: half the time of VTK's default 5, files within 3 % of its size (office)

_VTK_TYPE = {np.dtype(t): n for t, n in [
    ("int8", "Int8"), ("uint8", "UInt8"), ("int16", "Int16"), ("uint16", "UInt16"),
    ("int32", "Int32"), ("uint32", "UInt32"), ("int64", "Int64"), ("uint64", "UInt64"),
    ("float32", "Float32"), ("float64", "Float64")]}


def quoteattr(text: str) -> str:
    """``text`` as a double-quoted XML attribute value (xml.sax.saxutils.quoteattr pulls in
    urllib.request: 25 ms of imports for a name)."""
    return '"' + (str(text).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
                  .replace('"', "&quot;").replace("\n", "&#10;").replace("\t", "&#9;")) + '"'


def _encoded(data: bytes) -> bytes:
    """``data`` as VTK's zlib-compressed block layout with its UInt64 header."""
    n = len(data)
    blocks = [data[i:i + BLOCK] for i in range(0, n, BLOCK)] or [b""]
    packed = [zlib.compress(b, LEVEL) for b in blocks]
    last = n - BLOCK * (len(blocks) - 1) if n else 0
    header = np.array([len(blocks), BLOCK, last, *map(len, packed)], dtype="<u8")
    return header.tobytes() + b"".join(packed)


class _Appended:
    """The appended section, built array by array; ``add`` returns an array's XML element."""

    def __init__(self):
        self.chunks, self.offset = [], 0

    def add(self, name: str, values, tag: str = "DataArray") -> str:
        if isinstance(values, (list, tuple)) or (isinstance(values, np.ndarray) and values.dtype.kind in "US"):
            strings = [str(s) for s in np.asarray(values).ravel()]
            raw = b"".join(s.encode("utf-8") + b"\0" for s in strings)
            attrs = f'type="String" Name={quoteattr(name)} NumberOfTuples="{len(strings)}"'
        else:
            a = np.asarray(values)
            if a.dtype == np.bool_:
                a = a.astype(np.uint8)
            vtk_type = _VTK_TYPE.get(a.dtype.newbyteorder("="))
            if vtk_type is None:
                raise TypeError(f"VTK XML writer: array '{name}' has unsupported dtype {a.dtype}")
            a = np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<"))
            comps = 1 if a.ndim == 1 else int(np.prod(a.shape[1:]))
            attrs = f'type="{vtk_type}" Name={quoteattr(name)}'
            if comps != 1:
                attrs += f' NumberOfComponents="{comps}"'
            if tag == "Array":
                attrs += f' NumberOfTuples="{len(a)}"'
            raw = a.tobytes()
        blob = _encoded(raw)
        element = f'<{tag} {attrs} format="appended" offset="{self.offset}"/>'
        self.chunks.append(blob)
        self.offset += len(blob)
        return element


def polydata_bytes(points: np.ndarray, connectivity: np.ndarray, offsets: np.ndarray, *,
                   cell_data: dict, point_data: dict, field_data: dict | None = None) -> bytes:
    """The .vtp file of one piece of polygons.

    points : (nv, 3) float64, metres
    connectivity : (sum of cell sizes,) int, vertex indices cell after cell
    offsets : (nc,) int, the end of each cell in ``connectivity``
    cell_data : {name: (nc,) or (nc, k)}; point_data : {name: (nv,) or (nv, k)}, in file order
    (the first point array is marked the active scalars, as VTK's writer does)
    field_data : {name: array or list of str}
    """
    app = _Appended()
    nv, nc = len(points), len(offsets)
    xml = ['<?xml version="1.0"?>',
           '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64" '
           'compressor="vtkZLibDataCompressor">', "<PolyData>"]
    if field_data:
        xml.append("<FieldData>")
        xml += [app.add(k, v, tag="Array") for k, v in field_data.items()]
        xml.append("</FieldData>")
    xml.append(f'<Piece NumberOfPoints="{nv}" NumberOfVerts="0" NumberOfLines="0" NumberOfStrips="0" '
               f'NumberOfPolys="{nc}">')
    first = next(iter(point_data), None)
    xml.append("<PointData" + (f" Scalars={quoteattr(first)}" if first else "") + ">")
    for k, v in point_data.items():
        _check_rows(k, v, nv)
        xml.append(app.add(k, v))
    xml += ["</PointData>", "<CellData>"]
    for k, v in cell_data.items():
        _check_rows(k, v, nc)
        xml.append(app.add(k, v))
    xml += ["</CellData>", "<Points>", app.add("Points", np.asarray(points, np.float64)), "</Points>",
            "<Polys>", app.add("connectivity", np.asarray(connectivity, np.int64)),
            app.add("offsets", np.asarray(offsets, np.int64)), "</Polys>",
            "</Piece>", "</PolyData>", '<AppendedData encoding="raw">']
    head = ("\n".join(xml) + "\n_").encode("utf-8")
    return head + b"".join(app.chunks) + b"\n</AppendedData>\n</VTKFile>\n"


def _check_rows(name, values, n):
    if len(values) != n:
        raise ValueError(f"VTK XML writer: array '{name}' has {len(values)} rows, expected {n}")


def polygon_cells(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(connectivity, offsets) of elements given as ``corners`` (ne, 4) int, the fourth -1 for a
    triangle."""
    corners = np.asarray(corners)
    keep = corners >= 0
    keep[:, :3] = True
    return corners[keep].astype(np.int64), np.cumsum(keep.sum(axis=1), dtype=np.int64)
