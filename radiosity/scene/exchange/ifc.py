"""IFC building models as surfaces: ``[[surfaces]] ifc = "building.ifc"`` (ifcopenshell).

- Geometry: ifcopenshell's geometry iterator in world coordinates, openings cut (an
  IfcOpeningElement voids its wall; the window filling it is an element of its own). Solids keep
  their outward normals, so the walls and slabs of a room face into it from inside; faces in
  contact (a slab's top under a wall) are what the mesher hides as enclosed.
- Materials: the entry's ``materials = { KEY = "scene material" }`` with KEY an element's name,
  its IFC material's name or its IFC class (``IfcWall`` matches IfcWallStandardCase too): the
  first of these the table names wins. Otherwise the face's surface style: reflectance = the
  luminous Y of its diffuse colour (a grey), and a style with transparency t > 0 is a pane of
  internal transmittance t (ior 1.5) whose faces on one side only are kept (a glass solid of two
  faces is one pane, not two). An element with neither takes the scene format's default grey,
  0.5, under its class's name.
- ``storey = "NAME"`` keeps the elements contained in that storey; ``space = "NAME"`` those
  around that IfcSpace (their bounds within `SPACE_REACH` of the space's).
- IfcSpace: each space's name and bounds are returned, so that the scene gets a work-plane grid
  per space when it names none (`space_grids`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from radiosity.scene.model import Material
from raytrace.optics.colour import LUMINOUS

#: metres: an element belongs to a space when its bounds come this close to the space's
SPACE_REACH = 0.5
#: the scene format's default diffuse reflectance, for elements with no style and no table entry
DEFAULT_REFLECTANCE = 0.5
#: pane faces kept: those whose normal is within this cosine of the pane's thin axis
PANE_COS = 0.9
#: EN 12464-1 work plane and border
WORKPLANE_HEIGHT = 0.8
WORKPLANE_MARGIN = 0.5
#: element classes that are not surfaces
NOT_SURFACES = ("IfcSpace", "IfcOpeningElement", "IfcVirtualElement", "IfcAnnotation", "IfcGrid",
                "IfcSite", "IfcSpatialZone")


class IfcError(ValueError):
    """An IFC file that cannot be read or used; ``where`` names the element (or None)."""

    def __init__(self, where, message):
        self.where = where
        super().__init__(message)


@dataclass(frozen=True)
class IfcSpace:
    """name; lo, hi : (3,) float64 metres, the space's bounds."""

    name: str
    lo: np.ndarray
    hi: np.ndarray


@dataclass(frozen=True)
class IfcScene:
    """polygons : list of (3, 3) float64 triangles, metres; material_names : one per triangle;
    materials : {name: radiosity.scene.model.Material, unchecked} the styles define; spaces : list of IfcSpace."""

    polygons: list
    material_names: list
    materials: dict
    spaces: list


def read_ifc(file: Path, scale: float = 1.0, *, storey: str | None = None, space: str | None = None,
             materials: dict | None = None) -> IfcScene:
    """Triangles and materials of an IFC file (see the module doc). ``scale`` multiplies the
    file's coordinates after ifcopenshell has converted them to metres (1 for a scene in m)."""
    try:
        import ifcopenshell
        import ifcopenshell.geom
        import ifcopenshell.util.element as util
    except ImportError:
        raise IfcError(None, "reading IFC needs ifcopenshell (pip install ifcopenshell)") from None
    table = dict(materials or {})
    try:
        model = ifcopenshell.open(str(file))
    except Exception as exc:  # ifcopenshell raises its own and OSError types for broken files
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise IfcError(None, f"not a readable IFC file ({why})") from None
    try:
        products = [p for p in model.by_type("IfcProduct") if p.Representation is not None]
    except Exception as exc:
        raise IfcError(None, f"not a readable IFC file ({exc})") from None
    settings = ifcopenshell.geom.settings()
    settings.set("use-world-coords", True)
    shapes = {}
    for p in products:
        try:
            shapes[p.id()] = ifcopenshell.geom.create_shape(settings, p)
        except Exception:  # an element whose geometry ifcopenshell cannot build is left out
            continue
    if not shapes:
        raise IfcError(None, "no element has geometry ifcopenshell can build")

    spaces = []
    for p in products:
        if p.is_a("IfcSpace") and p.id() in shapes:
            v = _verts(shapes[p.id()]) * scale
            spaces.append(IfcSpace(name=p.Name or p.GlobalId, lo=v.min(axis=0), hi=v.max(axis=0)))
    keep = [p for p in products if p.id() in shapes and not any(p.is_a(c) for c in NOT_SURFACES)]
    if storey is not None:
        names = [s.Name for s in model.by_type("IfcBuildingStorey")]
        if storey not in names:
            raise IfcError("storey", f"no IfcBuildingStorey named '{storey}' (the file has: {', '.join(map(str, names))})")
        keep = [p for p in keep if _storey_of(p, util) == storey]
    if space is not None:
        found = [s for s in spaces if s.name == space]
        if not found:
            raise IfcError("space", f"no IfcSpace named '{space}' (the file has: {', '.join(s.name for s in spaces)})")
        sp = found[0]
        spaces = [sp]

        def near(p):
            v = _verts(shapes[p.id()]) * scale
            return bool(np.all(v.min(axis=0) <= sp.hi + SPACE_REACH) and np.all(v.max(axis=0) >= sp.lo - SPACE_REACH))

        keep = [p for p in keep if near(p)]

    polygons, names, defined = [], [], {}
    for p in keep:
        sh = shapes[p.id()]
        v = _verts(sh) * scale
        faces = np.asarray(sh.geometry.faces, dtype=np.int64).reshape(-1, 3)
        if len(faces) == 0:
            continue
        mat_ids = np.asarray(sh.geometry.material_ids, dtype=np.int64)
        if len(mat_ids) != len(faces):
            mat_ids = np.zeros(len(faces), dtype=np.int64)
        styles = list(sh.geometry.materials)
        mapped = _table_name(p, table, util)
        tris = v[faces]
        for k in np.unique(mat_ids):
            sel = mat_ids == k
            style = styles[k] if 0 <= k < len(styles) else None
            if mapped is not None:
                name = mapped
            else:
                name, material = _style_material(p, style)
                defined.setdefault(name, material)
                if np.any(material.transmittance > 0):
                    sel = sel & _one_side(tris, sel)
            for tri in tris[sel]:
                polygons.append(tri)
                names.append(name)
    return IfcScene(polygons=polygons, material_names=names, materials=defined, spaces=spaces)


def _verts(shape) -> np.ndarray:
    return np.asarray(shape.geometry.verts, dtype=np.float64).reshape(-1, 3)


def _storey_of(p, util):
    c = util.get_container(p)
    while c is not None and not c.is_a("IfcBuildingStorey"):
        c = util.get_aggregate(c) if hasattr(util, "get_aggregate") else None
    return c.Name if c is not None else None


def _table_name(p, table: dict, util):
    """The scene material the entry's table gives element ``p``: by name, then IFC material
    name, then class (or a superclass); None when it names none of them."""
    if not table:
        return None
    if p.Name in table:
        return table[p.Name]
    mat = util.get_material(p, should_skip_usage=True)
    mnames = []
    if mat is not None:
        mnames = [getattr(mat, "Name", None)] + [getattr(getattr(x, "Material", x), "Name", None)
                                                 for x in getattr(mat, "MaterialLayers", []) or []]
    for n in mnames:
        if n in table:
            return table[n]
    for key, value in table.items():
        if key.startswith("Ifc"):
            try:
                if p.is_a(key):
                    return value
            except Exception:  # not an IFC class name of this schema
                continue
    return None


def _style_material(p, style):
    """(name, Material) from a face's surface style; the default grey under the class's
    name where the element has no style of its own (ifcopenshell then names the style after the
    class, or 'DefaultMaterial', with no transparency)."""
    cls = p.is_a()
    if style is None or style.name in (cls, "DefaultMaterial") or not math.isfinite(style.transparency):
        zero = np.zeros(3)
        return cls, Material(name=cls, reflectance=np.full(3, DEFAULT_REFLECTANCE), specular=zero,
                             transmittance=zero, emittance=zero)
    rgb = np.array(style.diffuse.components, dtype=np.float64)
    y = float(np.clip(rgb @ LUMINOUS, 0.0, 0.95))
    t = float(style.transparency)
    zero = np.zeros(3)
    if t > 0:
        name = f"{cls}:glass {t:g}"
        return name, Material(name=name, reflectance=zero, specular=zero, transmittance=np.full(3, min(t, 1.0)),
                              emittance=zero, ior=1.5)
    name = f"{cls}:grey {y:.3f}"
    return name, Material(name=name, reflectance=np.full(3, y), specular=zero, transmittance=zero, emittance=zero)


def _one_side(tris: np.ndarray, sel: np.ndarray) -> np.ndarray:
    """(n,) bool: the faces of a thin transparent solid that face along its thin axis (one side
    of the pane)."""
    v = tris[sel].reshape(-1, 3)
    centred = v - v.mean(axis=0)
    axis = np.linalg.svd(centred, full_matrices=False)[2][-1]  # least extent
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
    return n @ axis > PANE_COS


def space_grids(spaces: list) -> list:
    """A work-plane grid per IfcSpace (radiosity.scene.model.Grid): 0.8 m over the space's
    floor, the EN 12464-1 border of 0.5 m, and its grid spacing p = 0.2 x 5^log10(d) m (d the
    longer side of the area, p <= 10 m), as a rectangle over the space's bounds."""
    from radiosity.scene.model import Grid

    out = []
    for sp in spaces:
        lo, hi = sp.lo + [WORKPLANE_MARGIN, WORKPLANE_MARGIN, 0], sp.hi - [WORKPLANE_MARGIN, WORKPLANE_MARGIN, 0]
        size = hi[:2] - lo[:2]
        if np.any(size <= 0):
            continue
        spacing = min(0.2 * 5 ** math.log10(max(float(size.max()), 1e-9)), 10.0)
        origin = np.array([lo[0], lo[1], sp.lo[2] + WORKPLANE_HEIGHT])
        out.append(Grid(name=sp.name, spacing=spacing, origin=origin, u=np.array([size[0], 0, 0]),
                        v=np.array([0, size[1], 0])))
    return out
