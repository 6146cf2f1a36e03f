"""``[[surfaces]]`` entries that import a model from another tool: ``radiance = "room.rad"``
(`radiosity.scene.exchange.radiance`) and ``ifc = "building.ifc"``
(`radiosity.scene.exchange.ifc`).

An imported file brings its own materials (`radiosity.scene.model.Material`s as the file states
them, unchecked until here). A name the scene's ``[materials]`` defines (after the
entry's ``materials = { FILE_NAME = "scene name" }`` renaming) takes the scene's definition; any
other becomes a scene material of the file's values, checked by the same rules as a
``[materials]`` entry, so a bad value is an error naming the file and where in it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from radiosity.scene import tolerances
from radiosity.scene.errors import InputError
from radiosity.scene.geometry import is_simple_polygon, polygon_normal_area, seamed_polygon_triangles
from radiosity.scene.model import LENGTH_UNITS, Material


def imported_surface(t, kind: str, materials: list, scale: float, folder: Path, spaces: list | None = None,
                     warnings: list | None = None):
    """(polygons, material ids) of the entry ``t`` (a `radiosity.scene.table.Table`), appending
    the file's new materials to ``materials``, an IFC file's IfcSpaces to ``spaces`` and what it
    warns of (a room open to the sky through a gap) to ``warnings``, each line naming the file."""
    rel = t.string(kind)
    file = (folder / rel).resolve()
    unit = t.string("length_unit", None, choices=list(LENGTH_UNITS))
    if unit is not None:
        scale = LENGTH_UNITS[unit]
    from radiosity.scene.table import Table

    mapping_raw = t.raw("materials", {})
    mapping = Table(t.file, t.sub("materials"), mapping_raw)
    rename = {k: mapping.string(k) for k in mapping.names()}
    mapping.finish()
    if not file.is_file():
        raise t.error(kind, f"{kind} file '{rel}' not found")
    if kind == "radiance":
        skip = t.raw("skip", [])
        if not isinstance(skip, list) or not all(isinstance(s, str) for s in skip):
            raise t.error("skip", "expected a list of Radiance type names, e.g. [\"brightfunc\"]")
        from radiosity.scene.exchange.radiance import RadianceError, read_radiance

        try:
            imported = read_radiance(file, scale, skip=skip, label=rel)
        except RadianceError as exc:
            raise InputError(file, exc.where, str(exc)) from None
    else:
        from radiosity.scene.exchange.ifc import IfcError, read_ifc

        if unit is None:
            scale = 1.0  # ifcopenshell gives metres whatever the file's own unit; the scene's unit is not the file's

        storey = t.string("storey", None)
        space = t.string("space", None)
        try:
            imported = read_ifc(file, scale, storey=storey, space=space, materials=rename)
        except IfcError as exc:
            raise InputError(file, exc.where, str(exc)) from None
        rename = {}  # the IFC reader applied the table (element name, material, class)
        if spaces is not None:
            spaces.extend(imported.spaces)
        if warnings is not None:
            warnings.extend(f"{rel}: {w}" for w in imported.warnings)
    polygons, names = _checked_polygons(file, imported.polygons, imported.material_names)
    defined = imported.materials
    ids = [material_index(file, rename.get(n, n), defined, materials) for n in names]
    if not polygons:
        raise InputError(file, None, "the file has no surfaces this tool reads")
    return polygons, ids


def _checked_polygons(file: Path, polygons: list, names: list):
    """Drop zero-area polygons (CAD exports carry them), split self-touching (seamed) outlines
    into triangles; a polygon that is not planar is an error."""
    out, out_names = [], []
    for poly, name in zip(polygons, names):
        poly = np.asarray(poly, dtype=np.float64)
        diameter = float(np.max(np.ptp(poly, axis=0)))
        normal, area = polygon_normal_area(poly)
        if diameter == 0 or area <= tolerances.DEGENERATE_AREA * diameter**2:
            continue
        if np.max(np.abs((poly - poly.mean(axis=0)) @ normal)) > tolerances.PLANARITY * diameter:
            raise InputError(file, None, f"a polygon of material '{name}' is not planar")
        if len(poly) > 3 and not is_simple_polygon(poly, normal):
            tris = seamed_polygon_triangles(poly, normal)
            out.extend(tris)
            out_names.extend([name] * len(tris))
        else:
            out.append(poly)
            out_names.append(name)
    return out, out_names


def material_index(file: Path, name: str, defined: dict, materials: list) -> int:
    names = [m.name for m in materials]
    if name in names:
        return names.index(name)
    src = defined.get(name)
    if src is None:
        raise InputError(file, None, f"material '{name}' is neither in the file nor in [materials]")
    rho, spec, trans = (np.asarray(a, dtype=np.float64) for a in (src.reflectance, src.specular, src.transmittance))
    emit = np.asarray(src.emittance, dtype=np.float64)
    where = f"material '{name}'"
    if np.any(rho >= tolerances.MAX_REFLECTANCE) or np.any(rho < 0):
        raise InputError(file, where, f"reflectance {rho.max():g} is out of range (must be >= 0 and < 1)")
    total = rho + spec + trans
    if np.any(total > 1.0 + 1e-9):
        raise InputError(file, where, f"reflectance + specular + transmittance = {total.max():g} exceeds 1")
    if np.any(emit < 0) or not np.all(np.isfinite(emit)):
        raise InputError(file, where, "emittance must be finite and >= 0")
    if not 1.0 <= src.ior <= 5.0:
        raise InputError(file, where, f"ior {src.ior:g} is out of range [1, 5]")
    materials.append(Material(name=name, reflectance=rho, emittance=emit, specular=spec,
                              transmittance=trans, ior=float(src.ior), roughness=float(src.roughness)))
    return len(materials) - 1
