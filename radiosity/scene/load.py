"""The scene file (TOML) read into a validated `radiosity.scene.model.Scene`.

Everything is converted to metres on the way in. Every key nobody reads, every missing file, every
out-of-range value is an `InputError` naming the file and the key (`Table` keeps count of the
keys read). The format is in docs/scene-file.md and in `radiosity.scene.model`.
"""

from __future__ import annotations

import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np

from radiosity.scene import tolerances
from radiosity.scene.errors import InputError
from radiosity.scene.geometry import box_polygons, is_simple_polygon, polygon_normal_area
from radiosity.scene.meshfiles import MeshFileError, read_mesh_file
from radiosity.scene.daylight_tables import read_site, read_sky, read_sun
from radiosity.scene.medium import read_medium
from radiosity.scene.model import LENGTH_UNITS, Grid, Luminaire, Material, Scene, Surface, View, Zone
from radiosity.scene.photons import read_photons
from radiosity.scene.table import Table, _missing, _points, named_entries


# ---------------------------------------------------------------------------------------------


def load_scene(path, *, require_light: bool = True) -> Scene:
    """Read and validate a scene file. Raises `InputError` for every problem with the input.
    require_light False: a scene lit only by daylight (`radiosity annual`) needs no luminaire."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, None, "scene file not found")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(path, None, f"not valid TOML ({exc})") from None
    except UnicodeDecodeError:
        raise InputError(path, None, "not a UTF-8 text file") from None

    top = Table(path, "", data)
    head = Table(path, "scene", top.raw("scene", {}))
    name = head.string("name", path.parent.name or path.stem)
    unit = head.string("length_unit", "m", choices=list(LENGTH_UNITS))
    up = head.vector("up", default=[0, 0, 1])
    if np.linalg.norm(up) == 0:
        raise head.error("up", "must not be the zero vector")
    head.finish()
    scale = LENGTH_UNITS[unit]

    materials = _read_materials(top)
    imported = {"lights": [], "spaces": [], "warnings": []}
    surfaces = _read_surfaces(top, materials, scale, path.parent, imported)
    if not surfaces:
        raise InputError(path, "surfaces", "the scene has no surfaces")
    luminaires = _read_luminaires(top, scale, path.parent)
    luminaires += _imported_luminaires(path, imported["lights"], {l.name for l in luminaires})
    grids = _read_grids(top, scale, up)
    if not grids and imported["spaces"]:
        from radiosity.scene.exchange.ifc import space_grids

        grids = space_grids(imported["spaces"])  # a work plane per IfcSpace, as designers expect
    views = _read_views(top, scale, up)
    solve = _read_solve(top)
    zones = _read_zones(top, surfaces, solve)
    photons = read_photons(top, scale)
    site = read_site(Table(path, "site", top.raw("site")), up / np.linalg.norm(up)) if top.has("site") else None
    sun = read_sun(Table(path, "sun", top.raw("sun")), site) if top.has("sun") else None
    sky_table = Table(path, "sky", top.raw("sky")) if top.has("sky") else None
    from radiosity.scene.standards import read_daylight_cct, read_standards

    sky_cct = read_daylight_cct(sky_table)  # [sky] cct: the daylight's spectrum (spectral scenes)
    sky = read_sky(sky_table, site) if sky_table is not None else None
    medium = read_medium(top, scale)
    # [maintenance], [[task_areas]], [compliance], [[escape_routes]], [[open_areas]], spectra
    standards = read_standards(top, scale, up, luminaires, materials, surfaces, grids, solve, sky_cct)
    luminaires, materials = standards.pop("luminaires"), standards.pop("materials")
    top.finish()

    emitting = any(np.any(materials[i].emittance > 0) for s in surfaces for i in set(s.material_ids.tolist()))
    if require_light and not emitting and not luminaires and sky is None and sun is None:
        raise InputError(path, "surfaces", "nothing emits light: no luminaires, no surface with an "
                         "emitting material, no [sky] or [sun]")
    files = tuple(sorted({s.source for s in surfaces if s.source is not None}))
    return Scene(path=path, name=name, up=up / np.linalg.norm(up), materials=materials,
                 surfaces=surfaces, luminaires=luminaires, grids=grids, views=views, solve=solve,
                 length_unit=unit, referenced_files=files, photons=photons, site=site, sky=sky, sun=sun,
                 medium=medium, warnings=tuple(imported["warnings"]), zones=zones, **standards)


def _read_materials(top: Table) -> list:
    raw = top.raw("materials", {})
    table = Table(top.file, "materials", raw)
    materials = []
    for name in table.names():
        m = Table(top.file, f"materials.{name}", table.raw(name))
        spec = m.color("specular", 0.0, maximum=1.0)
        trans = m.color("transmittance", 0.0, maximum=1.0)
        # a plain surface defaults to a mid grey; a mirror or a pane to no diffuse part
        default_rho = 0.0 if np.any(spec > 0) or np.any(trans > 0) else 0.5
        from radiosity.scene.standards import read_material_spectrum

        spectrum = read_material_spectrum(m)  # (401,) or None; its RGB where reflectance is not given
        if spectrum is not None:
            from raytrace.optics.spectral import reflectance_rgb

            default_rho = [float(x) for x in np.clip(reflectance_rgb(spectrum), 0.0, tolerances.MAX_REFLECTANCE - 1e-9)]
        rho = m.color("reflectance", default_rho, below=tolerances.MAX_REFLECTANCE)
        emit = m.color("emittance", 0.0)
        ior = m.number("ior", 1.5, minimum=1.0, maximum=5.0)
        rough = m.number("roughness", 0.0, minimum=0.0, maximum=1.0)
        total = rho + spec + trans
        if np.any(total > 1.0 + 1e-12):
            raise m.error(None, f"reflectance + specular + transmittance = {total.max():g} exceeds 1")
        if np.any(trans > 0) and (np.any(rho > 0) or np.any(spec > 0)):
            # a pane reflects by Fresnel's law from its ior; a diffuse or extra mirror part on
            # top of that is not modelled
            raise m.error("transmittance", "a transmitting material (glass) takes no reflectance "
                          "or specular: its reflection follows from ior")
        m.finish()
        materials.append(Material(name=name, reflectance=rho, emittance=emit, specular=spec,
                                  transmittance=trans, ior=ior, roughness=rough, spectrum=spectrum))
    table.finish()
    return materials


def _material_id(t: Table, name: str, materials: list, key="material") -> int:
    names = [m.name for m in materials]
    if name not in names:
        raise t.error(key, f"material '{name}' is not defined in [materials]")
    return names.index(name)


def _read_surfaces(top: Table, materials: list, scale: float, folder: Path, imported: dict | None = None) -> list:
    """The scene's surfaces; ``imported`` ({"lights": [], "spaces": []}) collects the lights and
    the IfcSpaces of imported files (glTF, IFC)."""
    imported = {"lights": [], "spaces": [], "warnings": []} if imported is None else imported
    raw = top.raw("surfaces", [])
    if not isinstance(raw, list):
        raise top.error("surfaces", "expected an array of tables [[surfaces]]")
    surfaces = []
    for i, entry in enumerate(raw):
        t = Table(top.file, f"surfaces[{i}]", entry)
        kinds = [k for k in ("mesh", "box", "polygon", "radiance", "ifc") if t.has(k)]
        if len(kinds) != 1:
            raise t.error(None, "needs exactly one of mesh, box, polygon, radiance, ifc")
        kind = kinds[0]
        label = t.string("name", f"{kind}-{i}")
        motion = t.vector("motion", default=[0.0, 0.0, 0.0]) * scale
        if kind == "box":
            polygons, ids = _box_surface(t, materials, scale)
        elif kind == "polygon":
            mid = _material_id(t, t.string("material") or _missing(t, "material"), materials)
            poly = _points(t, "polygon", t.raw("polygon")) * scale
            _check_polygon(t, "polygon", poly)
            polygons, ids = [poly], [mid]
        elif kind == "mesh":
            polygons, ids = _mesh_surface(t, materials, scale, folder, imported["lights"])
        else:
            from radiosity.scene.exchange.surfaces import imported_surface

            polygons, ids = imported_surface(t, kind, materials, scale, folder, imported["spaces"],
                                             imported.setdefault("warnings", []))
        t.finish()
        source = (folder / t.data[kind]).resolve() if kind in ("mesh", "radiance", "ifc") else None
        surfaces.append(Surface(index=i, kind=kind, label=label, polygons=polygons,
                                material_ids=np.asarray(ids, dtype=np.int64), source=source,
                                motion=motion))
    return surfaces


def _box_surface(t: Table, materials, scale):
    box = Table(t.file, t.sub("box"), t.raw("box"))
    lo = box.vector("min") if box.has("min") else _missing(box, "min")
    hi = box.vector("max") if box.has("max") else _missing(box, "max")
    box.finish()
    if np.any(hi <= lo):
        raise t.error("box", f"max {hi.tolist()} must exceed min {lo.tolist()} on every axis")
    facing = t.string("facing", "inward", choices=["inward", "outward"])
    mid = _material_id(t, t.string("material") or _missing(t, "material"), materials)
    polygons = box_polygons(lo * scale, hi * scale, inward=(facing == "inward"))
    return polygons, [mid] * len(polygons)


def _check_polygon(t: Table, key: str, poly: np.ndarray):
    diameter = float(np.max(np.linalg.norm(poly[:, None] - poly[None], axis=-1)))
    normal, area = polygon_normal_area(poly)
    if diameter == 0 or area <= tolerances.DEGENERATE_AREA * diameter**2:
        raise t.error(key, "degenerate polygon (zero area: repeated or collinear points)")
    offsets = (poly - poly.mean(axis=0)) @ normal
    if np.max(np.abs(offsets)) > tolerances.PLANARITY * diameter:
        raise t.error(key, "polygon is not planar")
    if len(poly) > 3 and not is_simple_polygon(poly, normal):
        raise t.error(key, "polygon edges cross each other")


def _mesh_surface(t: Table, materials, scale, folder: Path, lights: list | None = None):
    rel = t.string("mesh")
    file = (folder / rel).resolve()
    unit = t.string("length_unit", None, choices=list(LENGTH_UNITS))
    if unit is not None:
        scale = LENGTH_UNITS[unit]
    override = t.string("material")
    mapping_raw = t.raw("materials", {})
    mapping = Table(t.file, t.sub("materials"), mapping_raw)
    rename = {k: mapping.string(k) for k in mapping.names()}
    mapping.finish()
    if not file.is_file():
        raise t.error("mesh", f"mesh file '{rel}' not found")
    try:
        parts = read_mesh_file(file, scale, rel)
    except MeshFileError as exc:
        raise t.error("mesh", str(exc)) from None
    polygons, ids = [], []
    gltf = file.suffix.lower() in (".gltf", ".glb")
    file_materials = None
    use_lights = t.raw("lights", True)
    if not isinstance(use_lights, bool):
        raise t.error("lights", "expected true or false")
    if gltf and lights is not None and use_lights:
        from radiosity.scene.exchange.gltf import GltfError, gltf_lights

        try:
            lights.extend(gltf_lights(file, scale))
        except GltfError as exc:
            raise InputError(file, None, str(exc)) from None
    for part in parts:
        names = [m.name for m in materials]
        if override is not None:
            mid = _material_id(t, override, materials)
        else:
            mname = rename.get(part.material or part.name, part.material or part.name)
            if mname not in names and gltf:
                from radiosity.scene.exchange.gltf import GltfError, gltf_materials
                from radiosity.scene.exchange.surfaces import material_index

                try:
                    file_materials = gltf_materials(file) if file_materials is None else file_materials
                except GltfError as exc:
                    raise InputError(file, None, str(exc)) from None
                if mname in file_materials:
                    names.append(mname)
                    material_index(file, mname, file_materials, materials)
            if mname not in names:
                raise t.error("mesh", f"mesh material '{mname}' in '{rel}' is not defined in [materials] (set material = or materials = {{ {mname} = \"...\" }})")
            mid = names.index(mname)
        polygons.extend(part.triangles)
        ids.extend([mid] * len(part.triangles))
    if t.raw("flip", False) is True:
        polygons = [p[::-1].copy() for p in polygons]
    return polygons, ids


def _read_luminaires(top: Table, scale: float, folder: Path) -> list:
    out = []
    for _, t, name in named_entries(top, "luminaires", "luminaire", "luminaire"):
        position = (t.vector("position") if t.has("position") else _missing(t, "position")) * scale
        aim = t.vector("aim", default=[0, 0, -1])
        if np.linalg.norm(aim) == 0:
            raise t.error("aim", "must not be the zero vector")
        rotation = t.number("rotation", 0.0)
        dimming = t.number("dimming", 1.0, minimum=0.0)
        color = t.color("color", 1.0)
        intensity = t.number("intensity", None, minimum=0.0)
        photometry = t.string("photometry", None)
        if (intensity is None) == (photometry is None):
            raise t.error(None, "needs exactly one of photometry, intensity")
        size = t.vector("luminous_size", n=2)  # [width, length] of the luminous opening
        if size is not None and np.any(size <= 0):
            raise t.error("luminous_size", "width and length must be positive")
        path = None
        if photometry is not None:
            path = (folder / photometry).resolve()
            if not path.is_file():
                raise t.error("photometry", f"photometry file '{photometry}' not found")
        from radiosity.scene.maintenance import read_luminaire_keys

        standards = read_luminaire_keys(t, folder)  # maintenance_factor, emergency, spectrum
        t.finish()
        out.append(Luminaire(name=name, position=position, aim=aim / np.linalg.norm(aim),
                             rotation=rotation, dimming=dimming, color=color,
                             intensity=intensity, photometry=path,
                             luminous_size=None if size is None else tuple(float(x) * scale for x in size),
                             **standards))
    return out


def _imported_luminaires(path: Path, lights: list, taken: set) -> list:
    """Luminaires of the lights imported files bring (radiosity.scene.exchange.gltf.GltfLight);
    a name already taken gets a numeric suffix."""
    from radiosity.scene.exchange.gltf import spot_photometry

    out = []
    for light in lights:
        name, k = light.name, 2
        while name in taken:
            name, k = f"{light.name}-{k}", k + 1
        taken.add(name)
        dist = spot_photometry(light, str(path)) if light.cone is not None else None
        out.append(Luminaire(name=name, position=light.position, aim=light.aim, rotation=0.0,
                             dimming=1.0, color=light.color, intensity=None if dist else light.intensity,
                             photometry=None, distribution=dist))
    return out


def _read_grids(top: Table, scale: float, up=(0.0, 0.0, 1.0)) -> list:
    from radiosity.scene.standards import read_grid_kind

    raw = top.raw("grids", [])
    if not isinstance(raw, list):
        raise top.error("grids", "expected an array of tables [[grids]]")
    out = []
    for i, entry in enumerate(raw):
        t = Table(top.file, f"grids[{i}]", entry)
        name = t.string("name", f"grid-{i}")
        spacing = t.number("spacing") if t.has("spacing") else _missing(t, "spacing")
        if spacing <= 0:
            raise t.error("spacing", "must be positive")
        kind = read_grid_kind(t, scale, up)  # kind, facing, melanopic thresholds; the default height
        if t.has("height") or "height" in kind:
            height = t.number("height", kind.pop("height", None)) * scale
            margin = t.number("margin", 0.0, minimum=0.0) * scale
            grid = Grid(name=name, spacing=spacing * scale, height=height, margin=margin)
        else:
            origin = (t.vector("origin") if t.has("origin") else _missing(t, "origin")) * scale
            u = (t.vector("u") if t.has("u") else _missing(t, "u")) * scale
            v = (t.vector("v") if t.has("v") else _missing(t, "v")) * scale
            if np.linalg.norm(np.cross(u, v)) == 0:
                raise t.error("v", "u and v must not be parallel")
            grid = Grid(name=name, spacing=spacing * scale, origin=origin, u=u, v=v)
        grid = _grid_requirements(t, replace(grid, **kind))
        t.finish()
        out.append(grid)
    return out


def _grid_requirements(t: Table, grid: Grid) -> Grid:
    """A grid's task requirements for the report: ``required = { E_m = lux, U_o = ratio }``
    (EN 12464-1 maintained illuminance and uniformity) and ``UGR_L``."""
    required = None
    if t.has("required"):
        r = Table(t.file, t.sub("required"), t.raw("required"))
        required = {"E_m": r.number("E_m", None, minimum=0.0), "U_o": r.number("U_o", None, minimum=0.0, maximum=1.0)}
        r.finish()
        required = {k: v for k, v in required.items() if v is not None}
        if not required:
            raise t.error("required", "names neither E_m nor U_o")
    ugr = t.number("UGR_L", None, minimum=0.0, maximum=40.0)
    return replace(grid, required=required, ugr_limit=ugr)


def _read_views(top: Table, scale: float, up: np.ndarray) -> list:
    raw = top.raw("views", [])
    if not isinstance(raw, list):
        raise top.error("views", "expected an array of tables [[views]]")
    out = []
    for i, entry in enumerate(raw):
        t = Table(top.file, f"views[{i}]", entry)
        name = t.string("name", f"view-{i}")
        eye = (t.vector("eye") if t.has("eye") else _missing(t, "eye")) * scale
        look = (t.vector("look_at") if t.has("look_at") else _missing(t, "look_at")) * scale
        if np.allclose(eye, look):
            raise t.error("look_at", "must differ from eye")
        vup = t.vector("up", default=list(up))
        fov = t.number("fov", 60.0, minimum=1.0, maximum=179.0)
        res = t.raw("resolution", [960, 540])
        if (not isinstance(res, list) or len(res) != 2
                or not all(isinstance(r, int) and not isinstance(r, bool) and 0 < r <= 16384 for r in res)):
            raise t.error("resolution", "expected [width, height] in pixels")
        aperture = t.number("aperture", 0.0, minimum=0.0) * scale
        focus = t.number("focus_distance", float(np.linalg.norm(look - eye) / scale), minimum=0.0) * scale
        samples = t.number("samples", 16, minimum=1, integer=True)
        shutter = Table(t.file, t.sub("shutter"), t.raw("shutter", {}))
        s_open = shutter.number("open", 0.0)
        s_close = shutter.number("close", 1.0)
        if s_close < s_open:
            raise shutter.error("close", f"{s_close:g} is before open = {s_open:g}")
        s_function = shutter.string("function", "box", choices=["box", "gaussian"])
        shutter.finish()
        t.finish()
        out.append(View(name=name, eye=eye, look_at=look, up=vup, fov=fov, resolution=tuple(res),
                        aperture=aperture, focus_distance=focus, samples=samples,
                        shutter_open=s_open, shutter_close=s_close, shutter_function=s_function))
    return out


SOLVE_KEYS = {
    "preset": str, "max_patch_area": float, "max_element_area": float, "hemicube": int,
    "tolerance": float, "backend": str, "rays": int, "method": str, "max_sweeps": int,
    "specular_depth": int, "specular_threshold": float, "subdivision_threshold": float,
    "min_element_area": float, "max_elements": int, "max_subdivision_depth": int,
    "map_texel": float,  # illumination maps' texel size (length unit)
    "spectral_bands": int,  # the spectral solve's bands (radiosity.scene.spectra)
    "transport": str, "link_tolerance": float, "receiver_share": float,  # the light transport (radiosity.scene.settings)
    "zones": str,  # "none" | "auto": the scene whole, or zone by zone (radiosity.mesh.zones)
}

#: the values of ``[solve] zones``
ZONE_MODES = ("none", "auto")


#: [solve] keys whose 0 is documented as "off"
ZERO_MEANS_OFF = ("subdivision_threshold", "receiver_share")


def _read_solve(top: Table) -> dict:
    """The ``[solve]`` table, type-checked; `presets.resolve_settings` applies presets and ranges."""
    t = Table(top.file, "solve", top.raw("solve", {}))
    out = {}
    for key, kind in SOLVE_KEYS.items():
        if not t.has(key):
            continue
        if kind is str:
            out[key] = t.string(key, choices=ZONE_MODES if key == "zones" else None)
        elif kind is int:
            out[key] = t.number(key, integer=True, minimum=1)
        else:
            value = t.number(key)
            if key in ZERO_MEANS_OFF and value == 0:
                pass
            elif value <= 0:
                raise t.error(key, "must be positive" + (" (or 0 for off)" if key in ZERO_MEANS_OFF else ""))
            out[key] = value
    t.finish()
    out["_file"] = top.file
    return out


def _read_zones(top: Table, surfaces: list, solve: dict) -> tuple:
    """``[[zones]]`` (``name``, ``surfaces``: the names of the ``[[surfaces]]`` entries in it): a
    tuple of `Zone`. A surface named in no zone is left to `radiosity.mesh.zones` (zone "rest");
    an unknown name, a surface in two zones, two zones of one name, or ``[[zones]]`` beside
    ``[solve] zones = "auto"`` is an error naming the key."""
    raw = top.raw("zones", [])
    if not isinstance(raw, list):
        raise top.error("zones", "expected an array of tables [[zones]]")
    if raw and solve.get("zones") == "auto":
        raise InputError(top.file, "solve.zones", "\"auto\" finds the zones from the geometry, but the "
                         "file names them by hand in [[zones]]: drop one of the two")
    labels = {s.label: s.index for s in surfaces}
    owner, names, zones = {}, set(), []
    for i, entry in enumerate(raw):
        t = Table(top.file, f"zones[{i}]", entry)
        name = t.string("name") or _missing(t, "name")
        if name in names:
            raise t.error("name", f"a second zone named '{name}'")
        names.add(name)
        members = t.raw("surfaces")
        if members is None:
            _missing(t, "surfaces")
        if not isinstance(members, list) or not members or not all(isinstance(m, str) for m in members):
            raise t.error("surfaces", "expected a non-empty array of surface names")
        ids = []
        for m in members:
            if m not in labels:
                raise t.error("surfaces", f"no [[surfaces]] entry is named '{m}' "
                              f"(give the surface a name = \"{m}\")")
            if m in owner:
                raise t.error("surfaces", f"surface '{m}' is already in zone '{owner[m]}'")
            owner[m] = name
            ids.append(labels[m])
        t.finish()
        zones.append(Zone(name=name, surfaces=tuple(ids)))
    return tuple(zones)
