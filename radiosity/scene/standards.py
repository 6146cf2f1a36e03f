"""The scene reader's part for the standards: what `radiosity.scene.load.load_scene` calls to read
``[maintenance]`` (`radiosity.scene.maintenance`), ``[[task_areas]]`` and ``[compliance]``
(`radiosity.scene.tasks`), ``[[escape_routes]]`` and ``[[open_areas]]``
(`radiosity.scene.emergency`), the grids' ``kind``, and the spectra (`radiosity.scene.spectra`),
each an `InputError` naming the file and the key where it is wrong.

Grids (``[[grids]]``): ``kind = "plane"`` (the default), ``"cylindrical"`` (the cylindrical
illuminance E_z at ``height``, default 1.2 m, EN 12464-1's seated eye) or ``"vertical"`` (the
illuminance on points facing ``facing = [x, y, z]``, at ``height`` default 1.2 m or on a
rectangle ``origin`` + ``u`` + ``v``); ``melanopic_edi`` (lux) is a threshold of the melanopic
EDI (WELL v2 L03 asks for it on vertical eye-level grids) and ``melanopic_share`` the share of
the points that must reach it (default 1).
"""

from __future__ import annotations

import numpy as np

from radiosity.scene.errors import InputError

GRID_KINDS = ("plane", "cylindrical", "vertical")
#: a cylindrical or vertical grid's height over the floor without ``height``, m (seated eye)
EYE_HEIGHT = 1.2


def read_daylight_cct(sky_table) -> float | None:
    """``[sky] cct`` (K, the daylight's CIE spectrum in spectral scenes), read before the sky
    model reads the rest of the table; None where not given."""
    if sky_table is None or not sky_table.has("cct"):
        return None
    from radiosity.scene.spectra import DAYLIGHT_CCT_RANGE

    return sky_table.number("cct", minimum=DAYLIGHT_CCT_RANGE[0], maximum=DAYLIGHT_CCT_RANGE[1])


def read_material_spectrum(m) -> np.ndarray | None:
    """A material's ``spectrum``: a CSV of nm and reflectance, (401,), or None."""
    from radiosity.scene.spectra import SpectrumError, read_csv

    name = m.string("spectrum", None)
    if name is None:
        return None
    try:
        return read_csv((m.file.parent / name).resolve(), reflectance=True)
    except SpectrumError as exc:
        raise m.error("spectrum", str(exc)) from None


#: a vertical grid's facing may lean this far (cosine to the up vector) off the horizontal
VERTICAL_FACING_COS = 1e-6


def read_grid_kind(t, scale: float, up) -> dict:
    """A ``[[grids]]`` table's kind, facing and melanopic keys as Grid fields, and "height" (in
    the scene's unit) where a cylindrical or vertical grid gives neither height nor origin."""
    kind = t.string("kind", "plane", choices=list(GRID_KINDS))
    out = {"kind": kind}
    facing = t.vector("facing")
    if kind == "vertical":
        if facing is None:
            raise t.error("facing", "a vertical grid needs facing = [x, y, z], the direction its points face")
        if np.linalg.norm(facing) == 0:
            raise t.error("facing", "must not be the zero vector")
        out["facing"] = facing / np.linalg.norm(facing)
        upn = np.asarray(up, float) / np.linalg.norm(up)
        if abs(float(out["facing"] @ upn)) > VERTICAL_FACING_COS:
            raise t.error("facing", "must be horizontal (perpendicular to the scene's up vector): a vertical "
                                    "grid's points face sideways; a plane grid's face up")
    elif facing is not None:
        raise t.error("facing", "is for kind = \"vertical\" grids")
    if kind != "plane" and not t.has("height") and not t.has("origin"):
        out["height"] = EYE_HEIGHT / scale
    if kind == "cylindrical" and t.has("origin"):
        u = t.data.get("u")
        v = t.data.get("v")
        upn = np.asarray(up, float) / np.linalg.norm(up)
        if isinstance(u, list) and isinstance(v, list) and len(u) == 3 and len(v) == 3:
            n = np.cross(np.asarray(u, float), np.asarray(v, float))
            if np.linalg.norm(n) > 0 and abs(n @ upn) < 0.999 * np.linalg.norm(n):
                raise t.error("u", "a cylindrical grid lies in a horizontal plane: u and v perpendicular to up")
    edi = t.number("melanopic_edi", None, minimum=0.0)
    share = t.number("melanopic_share", None, minimum=0.0, maximum=1.0)
    if share is not None and edi is None:
        raise t.error("melanopic_share", "needs melanopic_edi, the threshold it is a share of")
    if edi is not None:
        out["melanopic_edi"] = edi
        out["melanopic_share"] = 1.0 if share is None else share
    return out


def read_standards(top, scale: float, up, luminaires: list, materials: list, surfaces: list,
                   grids: list, solve: dict, sky_cct: float | None) -> dict:
    """The Scene's standards fields (maintenance, task_areas, compliance, escape_routes,
    open_areas, spectral) and the luminaires and materials in the maintained state."""
    from radiosity.scene.emergency import read_escape_routes, read_open_areas
    from radiosity.scene.maintenance import apply_maintenance, read_maintenance
    from radiosity.scene.tasks import read_compliance, read_task_areas

    up = np.asarray(up, dtype=np.float64) / np.linalg.norm(up)
    maintenance = read_maintenance(top)
    luminaires, materials = apply_maintenance(luminaires, materials, maintenance)
    tasks = read_task_areas(top, scale, up)
    compliance = read_compliance(top, {s.label for s in surfaces})
    routes = read_escape_routes(top, scale, up)
    open_areas = read_open_areas(top, scale, up)
    if (routes or open_areas) and not any(l.emergency for l in luminaires):
        key = "escape_routes" if routes else "open_areas"
        raise InputError(top.file, key, "no luminaire has emergency = true: nothing lights the routes on battery")
    taken = {}
    for kind, items in (("grids", grids), ("escape_routes", routes), ("open_areas", open_areas)):
        for item in items:
            if item.name in taken:
                raise InputError(top.file, kind, f"the name '{item.name}' is taken by {taken[item.name]} "
                                 "(grids/NAME.csv is written for each)")
            taken[item.name] = kind
    spectral = _spectral_setup(top, solve, luminaires, materials, sky_cct)
    return {"luminaires": luminaires, "materials": materials, "maintenance": maintenance,
            "task_areas": tasks, "compliance": compliance, "escape_routes": routes,
            "open_areas": open_areas, "spectral": spectral}


def _spectral_setup(top, solve: dict, luminaires, materials, sky_cct):
    from radiosity.scene.spectra import DEFAULT_BANDS, DEFAULT_DAYLIGHT_CCT, MAX_BANDS, SpectralSetup, cie_daylight

    bands = solve.get("spectral_bands")
    if bands is not None and bands > MAX_BANDS:
        raise InputError(top.file, "solve.spectral_bands", f"{bands} is above the maximum {MAX_BANDS} (1 nm bands)")
    wanted = (bands is not None or any(l.spectrum is not None for l in luminaires)
              or any(m.spectrum is not None for m in materials))
    if not wanted:
        return None
    cct = DEFAULT_DAYLIGHT_CCT if sky_cct is None else sky_cct
    return SpectralSetup(bands=int(bands or DEFAULT_BANDS), daylight=cie_daylight(cct), daylight_cct=cct)
