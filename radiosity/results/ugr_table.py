"""UGR by the tabular method (CIE 117-1995 4.5, CIE 190:2010): the standard UGR table of a
luminaire type, and the tabular UGR of the scene's room for its layout, the value EN 12464-1's
UGR_L is checked against.

The standard table
------------------
Rooms X x Y (X across the line of sight, Y along it) from 2H to 12H, H the luminaires' height
above the eye; the observer at the middle of the wall of width X, eye on the room's centre
line, looking horizontally along Y; a regular array of the luminaire at spacing S = 0.25 H
(``spacing_to_height``; CIE 117's catalogue tables) filling the room: T = +-S/2, +-3S/2, ...
across (round(X / 2S) per side), R = S/2, 3S/2, ... along (round(Y / S) rows), N luminaires.
The 19 rooms (`STANDARD_ROOMS`), the five reflectance combinations ceiling / walls / floor
cavity (`REFLECTANCES`), each viewed crosswise and endwise:

* crosswise: the luminaires' C0 side faces the observer (the line of sight in their C0-C180
  plane); endwise: their C90 side (`ORIENTATIONS`). (With the usual C-plane convention of a
  linear luminaire, its lamp axis along C90-C270, these are CIE's crosswise and endwise; the
  columns are those of eulumdat-ugr.)
* UGR = 8 log10(0.25 / L_b sum L^2 omega / p^2) (`radiosity.results.glare.ugr_value`), over
  the luminaires seen at gamma <= 85 deg from their nadir (`GAMMA_MAX`) with a position index:
  p from CIE 117's Table 4.1 (`radiosity.results.glare.position_index`), L = I / A_p and
  omega = A_p / r^2 with I the photometry's intensity toward the eye and A_p the luminous
  opening's projected area (`radiosity.scene.photometry.luminous.LuminousShape`).
* L_b = E_WID / pi, the walls' indirect illuminance by CIE 190's formula:
  E_WID = N / A_w (Phi_DF FT_FW + Phi_DW (FT_WW - 1) + Phi_DC FT_CW), A_w = 2 H (X + Y);
  Phi_DF = sum_j F_GL,j(k) Phi_zLj, the direct flux on the floor cavity from the cumulative
  zonal fluxes Phi_zL1..4 (gamma <= 41.41, 60, 75.52, 90 deg: cos gamma = 0.75, 0.5, 0.25, 0)
  and CIE 190's coefficients F_GL for the room index k = XY / (H (X + Y)) (`F_GL`); Phi_DW =
  Phi_down - Phi_DF, Phi_DC = Phi_up. The zonal fluxes are integrated from the photometry
  (`zonal_fluxes`, exact zone solid angles; eulumdat-ugr takes 10 deg zones' midpoints scaled
  to the file's LOR). The transfer factors FT (`transfer_factors`) are those of the three
  surface enclosure (floor cavity, walls, ceiling cavity: form factors of the box, Howell
  C-11), which reproduce CIE 190's Table 5 to its three digits.

The luminaire's flux: the table is computed at the photometry's own intensities (F_table, its
flux); a luminaire giving F gets 8 log10(F / F_table) added (L and L_b both scale with F).
UGR is rated as new (EN 12464-1), so F is the flux at maintenance factor 1 with the scene's
dimming and colour.

The scene's room
----------------
`room_ugr`: per luminaire type (photometry file, or bare intensity, with its luminous opening,
and the orientation of its C0 axis), the room's X and Y (the floor outline's extent across and
along the line of sight, for each of the four sight lines along the C0 and C90 axes), H (the
type's mean height above the floor less the 1.2 m eye, `EYE_HEIGHT`) and the room's ceiling,
wall and floor reflectances (area-weighted luminous reflectances of the solution's elements).
The table's value at the room: the **nearest** reflectance combination (in ceiling, wall,
floor; a tie takes the higher UGR), X/H and Y/H **interpolated** linearly between the table's
rooms (along Y within each X row of the table, then across the rows; clamped to the table's
range: the 8H and 12H rows start at 4H, 12H ends at 8H). Crosswise is the worse of the two
sight lines along C0 (the C0 or the C180 side facing the observer), endwise along C90; the
room's tabular UGR is the worse of crosswise and endwise, over the types.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

#: the standard rooms (X / H, Y / H): X across the line of sight, Y along it (CIE 117 / 190)
STANDARD_ROOMS = ((2, 2), (2, 3), (2, 4), (2, 6), (2, 8), (2, 12), (4, 2), (4, 3), (4, 4), (4, 6), (4, 8),
                  (4, 12), (8, 4), (8, 6), (8, 8), (8, 12), (12, 4), (12, 6), (12, 8))
#: the standard reflectance combinations (ceiling cavity, walls, floor cavity)
REFLECTANCES = ((0.7, 0.5, 0.2), (0.7, 0.3, 0.2), (0.5, 0.5, 0.2), (0.5, 0.3, 0.2), (0.3, 0.3, 0.2))
#: the C plane whose side faces the observer, deg
ORIENTATIONS = {"crosswise": 0.0, "endwise": 90.0}
#: CIE 117's catalogue tables: luminaire spacing over H
SPACING_TO_HEIGHT = 0.25
#: luminaires seen further than this from their nadir (deg) are not in the sum
GAMMA_MAX = 85.0
#: the seated eye over the floor, m (H is the luminaires' height above it)
EYE_HEIGHT = 1.2
#: the zones' edges, deg from the nadir: cos gamma = 0.75, 0.5, 0.25, 0
ZONE_EDGES = tuple(math.degrees(math.acos(c)) for c in (0.75, 0.5, 0.25, 0.0))

#: CIE 190:2010's coefficients of the direct flux on the floor cavity, F_GL1..4 by room index k
#: (as tabulated: eulumdat-ugr 1.0.2 carries the same; tests/test_ugr_table.py holds them
#: against the exact direct flux of a luminaire array at S = H, the array they were fitted to)
F_GL = {
    1.00: (0.690, 0.109, 0.085, -0.016), 1.20: (0.578, 0.200, 0.127, -0.018),
    1.33: (0.528, 0.218, 0.170, -0.017), 1.50: (0.485, 0.215, 0.222, -0.012),
    1.60: (0.466, 0.207, 0.249, -0.006), 1.71: (0.448, 0.198, 0.272, 0.005),
    2.00: (0.338, 0.257, 0.351, -0.018), 2.40: (0.296, 0.203, 0.449, -0.006),
    2.67: (0.280, 0.165, 0.499, 0.006), 3.00: (0.264, 0.125, 0.541, 0.027),
    3.43: (0.248, 0.058, 0.628, 0.032), 4.00: (0.239, -0.012, 0.690, 0.058),
    4.80: (0.232, -0.084, 0.740, 0.098),
}

METHOD = "CIE 190 tabular"


def room_index(x_h: float, y_h: float) -> float:
    """k = X Y / (H (X + Y)) of a room X x Y given in units of H."""
    return x_h * y_h / (x_h + y_h)


def direct_coefficients(k: float) -> np.ndarray:
    """(4,) F_GL1..4 at room index k: CIE 190's row (linear between its rows, clamped)."""
    ks = np.array(sorted(F_GL))
    rows = np.array([F_GL[x] for x in ks])
    return np.array([np.interp(k, ks, rows[:, j]) for j in range(4)])


def transfer_factors(x_h: float, y_h: float, reflectances) -> tuple[float, float, float]:
    """(FT_FW, FT_WW - 1, FT_CW): the walls' indirect flux per lumen landing directly on the
    floor cavity, on the walls and on the ceiling cavity of a room X x Y x H (units of H),
    reflectances (ceiling, walls, floor): the interreflection of the three surface enclosure,
    M = rho (E_0 + F M), with the box's form factors."""
    from radiosity.formfactors.analytic import parallel_rectangles

    rc, rw, rf = (float(r) for r in reflectances)
    a_f = x_h * y_h
    a_w = 2.0 * (x_h + y_h)
    f_fc = float(parallel_rectangles(x_h, y_h, 1.0))
    f_fw = 1.0 - f_fc
    f_wf = a_f * f_fw / a_w
    F = np.array([[0.0, f_fw, f_fc], [f_wf, 1.0 - 2.0 * f_wf, f_wf], [f_fc, f_fw, 0.0]])  # floor, walls, ceiling
    rho = np.array([rf, rw, rc])
    area = np.array([a_f, a_w, a_f])
    out = []
    for k in range(3):
        e0 = np.zeros(3)
        e0[k] = 1.0 / area[k]
        m = np.linalg.solve(np.eye(3) - rho[:, None] * F, rho * e0)
        out.append(float((F @ m)[1] * a_w))  # the walls' incident flux less the direct
    return out[0], out[1], out[2]


def _sphere(n_gamma: int = 720, n_c: int = 144):
    """Directions (n, 3) on cells of the sphere (gamma from the nadir -z, cells split at the
    zones' edges) with their solid angles (n,) sr and gamma (n,) deg at the cells' middles."""
    edges = np.unique(np.concatenate([np.linspace(0.0, 180.0, n_gamma + 1), ZONE_EDGES]))
    g0, g1 = np.radians(edges[:-1]), np.radians(edges[1:])
    gm = 0.5 * (g0 + g1)
    dc = 2.0 * math.pi / n_c
    c = (np.arange(n_c) + 0.5) * dc
    G, C = np.meshgrid(gm, c, indexing="ij")
    d = np.stack([np.sin(G) * np.cos(C), np.sin(G) * np.sin(C), -np.cos(G)], axis=-1).reshape(-1, 3)
    w = np.repeat((np.cos(g0) - np.cos(g1)) * dc, n_c)
    return d, w, np.degrees(G).ravel()


def zonal_fluxes(intensity) -> tuple[np.ndarray, float]:
    """((4,) Phi_zL1..4 lm, the flux within gamma <= 41.41, 60, 75.52, 90 deg of the nadir;
    Phi_up lm, the flux above the horizontal) of ``intensity`` (a callable of directions (n, 3)
    in the room's frame, up +z, giving cd)."""
    d, w, g = _sphere()
    flux = np.asarray(intensity(d), dtype=np.float64) * w
    cum = np.array([float(flux[g < edge].sum()) for edge in ZONE_EDGES])
    return cum, float(flux[g > 90.0].sum())


def background_luminance(zonal, up_flux: float, n: int, x_h: float, y_h: float, H: float, reflectances) -> float:
    """L_b cd/m2 by CIE 190's formula (module doc) for N luminaires of zonal fluxes ``zonal``
    (4,) lm and ``up_flux`` lm in a room X x Y (units of H) at H m."""
    zonal = np.asarray(zonal, dtype=np.float64)
    phi_df = float(direct_coefficients(room_index(x_h, y_h)) @ zonal)
    phi_dw = float(zonal[3]) - phi_df
    ft_fw, ft_ww, ft_cw = transfer_factors(x_h, y_h, reflectances)
    a_w = 2.0 * H * H * (x_h + y_h)
    return n / a_w * (phi_df * ft_fw + phi_dw * ft_ww + up_flux * ft_cw) / math.pi


def layout(x_h: float, y_h: float, spacing_to_height: float = SPACING_TO_HEIGHT, H: float = 2.0) -> np.ndarray:
    """(N, 3) m: the standard array in the room's frame, eye at the origin looking along +y,
    up +z; luminaires at height H."""
    s = spacing_to_height * H
    half = (np.arange(round(x_h * H / s / 2.0)) + 0.5) * s
    t = np.concatenate([-half[::-1], half])
    r = (np.arange(round(y_h * H / s)) + 0.5) * s
    T, R = np.meshgrid(t, r)
    return np.stack([T.ravel(), R.ravel(), np.full(T.size, H)], axis=1)


def glare_terms(intensity, area, x_h: float, y_h: float, spacing_to_height: float = SPACING_TO_HEIGHT,
                H: float = 2.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """(L cd/m2, omega sr, p) of the standard array's luminaires in the UGR sum, and N (all of
    the array's), in the room's frame; ``intensity`` and ``area`` callables of directions
    (n, 3) from the luminaire toward the eye (cd, m2)."""
    from radiosity.results.glare import position_index

    pos = layout(x_h, y_h, spacing_to_height, H)
    r = np.linalg.norm(pos, axis=1)
    to_lum = pos / r[:, None]
    p = position_index(to_lum, np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0]), "cie117")
    gamma = np.degrees(np.arccos(np.clip(H / r, -1.0, 1.0)))
    I = np.asarray(intensity(-to_lum), dtype=np.float64)
    A = np.asarray(area(-to_lum), dtype=np.float64)
    ok = np.isfinite(p) & (gamma <= GAMMA_MAX + 1e-9) & (A > 0) & (I > 0)
    return I[ok] / A[ok], A[ok] / r[ok] ** 2, p[ok], len(pos)


@dataclass
class LuminaireType:
    """A luminaire as the table sees it: its intensity and projected luminous area toward
    directions (n, 3) of the world, and its frame: ``frame`` (3, 3) rows x (C0), y (C90), z
    (-aim) in the world; ``table`` has ``intensity_dir`` (directions in the luminaire's frame
    -> cd); ``shape`` a `LuminousShape`; ``flux`` lm (the table's)."""

    name: str
    table: object
    shape: object
    frame: np.ndarray
    flux: float

    def in_room(self, sight, up):
        """(intensity, area) callables on directions of the room's frame (x across the line of
        sight ``sight`` (3,) unit, horizontal; y along it; z = ``up``)."""
        up = np.asarray(up, dtype=np.float64)
        sight = np.asarray(sight, dtype=np.float64)
        across = np.cross(sight, up)
        to_world = np.stack([across, sight, up], axis=1)  # room -> world, columns
        to_local = self.frame @ to_world

        def intensity(d):
            return self.table.intensity_dir(np.asarray(d) @ to_local.T)

        def area(d):
            return self.shape.projected_area(np.asarray(d) @ to_local.T)

        return intensity, area


def standard_luminaire(table, shape, flux: float | None = None, name: str = "luminaire") -> LuminaireType:
    """A `LuminaireType` aimed down (C0 along +x, C90 along +y, up +z)."""
    if flux is None:
        flux = table.flux()
    return LuminaireType(name=name, table=table, shape=shape, frame=np.eye(3), flux=float(flux))


def sight_lines(lum: LuminaireType, up) -> dict:
    """{facing C plane (deg): the horizontal line of sight (3,) along which an observer sees that
    side of the luminaire}: the luminaire's C-plane axis pointing back at the observer."""
    up = np.asarray(up, dtype=np.float64)
    out = {}
    for facing in (0.0, 90.0, 180.0, 270.0):
        a = math.radians(facing)
        axis = math.cos(a) * lum.frame[0] + math.sin(a) * lum.frame[1]  # the C plane's axis, world
        h = axis - (axis @ up) * up
        if np.linalg.norm(h) < 1e-6:  # aimed sideways along that axis: use the aim
            h = -lum.frame[2] - (-lum.frame[2] @ up) * up
        out[facing] = -h / np.linalg.norm(h)
    return out


def orientation_table(lum: LuminaireType, sight, up, reflectances=REFLECTANCES, rooms=STANDARD_ROOMS,
                      spacing_to_height: float = SPACING_TO_HEIGHT) -> np.ndarray:
    """(len(rooms), len(reflectances)) UGR of the luminaire seen along ``sight`` (NaN where no
    luminaire counts), at the table's flux."""
    from radiosity.results.glare import ugr_value

    intensity, area = lum.in_room(sight, up)
    zonal, up_flux = zonal_fluxes(intensity)
    out = np.full((len(rooms), len(reflectances)), np.nan)
    H = 2.0  # the table does not depend on H (every term scales as 1 / H^2)
    for i, (x_h, y_h) in enumerate(rooms):
        L, omega, p, n = glare_terms(intensity, area, x_h, y_h, spacing_to_height, H)
        for j, refl in enumerate(reflectances):
            v = ugr_value(L, omega, p, background_luminance(zonal, up_flux, n, x_h, y_h, H, refl))
            out[i, j] = np.nan if v is None else v
    return out


def standard_table(lum: LuminaireType, *, spacing_to_height: float = SPACING_TO_HEIGHT) -> dict:
    """The standard UGR table of a luminaire aimed down (its own frame, up +z): {"crosswise":
    (19, 5), "endwise": (19, 5)} UGR, rows `STANDARD_ROOMS`, columns `REFLECTANCES`, at the
    table's flux."""
    up = np.array([0.0, 0.0, 1.0])
    down = replace(lum, frame=np.eye(3))
    lines = sight_lines(down, up)
    return {name: orientation_table(down, lines[facing], up, spacing_to_height=spacing_to_height)
            for name, facing in ORIENTATIONS.items()}


def interpolate_room(values, x_h: float, y_h: float, rooms=STANDARD_ROOMS) -> float:
    """A table column (len(rooms),) at a room X/H x Y/H: linear along Y within each X row of
    the table, then across the rows (clamped to the table's range)."""
    values = np.asarray(values, dtype=np.float64)
    rows = {}
    for (x, y), v in zip(rooms, values):
        rows.setdefault(x, []).append((y, v))
    xs = np.array(sorted(rows), dtype=np.float64)
    per_row = []
    for x in xs:
        ys, vs = zip(*sorted(rows[x]))
        per_row.append(float(np.interp(y_h, ys, vs)))
    return float(np.interp(x_h, xs, per_row))


def nearest_reflectances(room) -> int:
    """Index into `REFLECTANCES` of the combination nearest the room's (ceiling, walls, floor)."""
    room = np.asarray(room, dtype=np.float64)
    d = np.linalg.norm(np.asarray(REFLECTANCES) - room[None], axis=1)
    best = np.nonzero(d <= d.min() + 1e-9)[0]
    # a tie: the lower reflectances (later in the list), the higher UGR
    return int(best[-1])


# ---------------------------------------------------------------------------------------------
# the scene's room


def luminaire_types(scene, sources) -> tuple[dict, list]:
    """({type name: [(luminaire, source, shape), ...]}, [names of lit luminaires not rated]):
    the lit luminaires with a luminous opening, one type per photometry (file, or bare
    intensity), luminous opening and frame (C0 axis and aim); those without an opening are
    not rated."""
    from radiosity.results.glare import luminaire_shape
    from raytrace.optics.colour import LUMINOUS

    groups, names, unrated = {}, {}, []
    for lum, src in zip(scene.luminaires, sources):
        if not float(np.asarray(src.color) @ LUMINOUS) > 0:
            continue
        shape = luminaire_shape(src, lum)
        if shape is None:
            unrated.append(lum.name)
            continue
        what = lum.photometry.name if lum.photometry is not None else (
            f"{float(lum.intensity):g} cd" if lum.intensity is not None else lum.name)
        ident = (str(lum.photometry) if lum.photometry is not None else what, shape.kind, shape.length,
                 shape.width, shape.heights, tuple(np.round(np.asarray(src.frame).ravel(), 6)))
        if ident not in names:
            taken = set(names.values())
            names[ident] = what if what not in taken else f"{what} ({len(taken) + 1})"
        groups.setdefault(names[ident], []).append((lum, src, shape))
    return groups, unrated


def room_reflectances(scene, sol, walls, ceilings) -> dict:
    """{"ceiling", "walls", "floor": the area-weighted luminous reflectance}: the elements of
    the ceilings and walls masks (`radiosity.results.compliance.room_surfaces`) and the floor's
    (the upward-facing elements at the floor's level)."""
    from radiosity.results.plan import floor_level
    from raytrace.optics.colour import LUMINOUS

    up = np.asarray(scene.up, dtype=np.float64)
    rho = sol.reflectance @ LUMINOUS
    level = floor_level(sol, up)
    tol = 1e-3 * float(np.linalg.norm(np.ptp(sol.vertices, axis=0)))
    floor = (sol.normal @ up > 0.99) & (np.abs(sol.centroid @ up - level) <= tol) & ~sol.hidden
    out = {}
    for name, mask in (("ceiling", ceilings), ("walls", walls), ("floor", floor)):
        a = sol.area * mask
        out[name] = float((a * rho).sum() / a.sum()) if a.sum() > 0 else None
    return out


def floor_extent(sol, up, axis) -> float:
    """The floor outline's extent (m) along a horizontal unit ``axis``."""
    from radiosity.results.plan import floor_level

    up = np.asarray(up, dtype=np.float64)
    level = floor_level(sol, up)
    tol = 1e-3 * float(np.linalg.norm(np.ptp(sol.vertices, axis=0)))
    floor = (sol.normal @ up > 0.99) & (np.abs(sol.centroid @ up - level) <= tol)
    corners = sol.elem_corners[floor]
    pts = sol.vertices[corners[corners >= 0]] if floor.any() else sol.vertices
    s = pts @ np.asarray(axis, dtype=np.float64)
    return float(s.max() - s.min())


def room_ugr(scene, sol, walls, ceilings, *, dim=None, spacing_to_height: float = SPACING_TO_HEIGHT) -> dict:
    """The tabular UGR of the scene's room (module doc): {"method", "value" (None where no
    luminaire is rated), "room_reflectances", "table_reflectances", "types": [{"type",
    "luminaires", "H", "flux", "flux_table", "flux_correction", "crosswise", "endwise", "UGR",
    "sight_lines": {"C0" | "C90" | "C180" | "C270": {X, Y, X_H, Y_H, UGR}}}], "tables": {type:
    the standard table at the photometry's flux}, "not_rated", "note"}.

    walls, ceilings : (ne,) bool, `radiosity.results.compliance.room_surfaces`."""
    from radiosity.results.plan import floor_level
    from radiosity.scene.maintenance import as_new
    from radiosity.transport.luminaires import make_sources
    from raytrace.optics.colour import LUMINOUS

    up = np.asarray(scene.up, dtype=np.float64)
    up = up / np.linalg.norm(up)
    sources = make_sources(as_new(scene), dim=dim)  # UGR is rated as new (EN 12464-1)
    groups, unrated = luminaire_types(scene, sources)
    refl = room_reflectances(scene, sol, walls, ceilings)
    out = {"method": METHOD, "value": None, "eye_height": EYE_HEIGHT, "spacing_to_height": spacing_to_height,
           "reflectance_rule": "nearest table combination", "room_rule": "X/H, Y/H interpolated linearly",
           "room_reflectances": refl, "types": [], "tables": {}}
    if unrated:
        out["not_rated"] = unrated
    if not groups:
        out["note"] = "no lit luminaire with a luminous area (its photometry's or luminous_size) to rate"
        return out
    missing = [k for k, v in refl.items() if v is None]
    if missing:
        out["note"] = f"no {missing[0]} elements found: the room's reflectances are unknown"
        return out
    k = nearest_reflectances([refl["ceiling"], refl["walls"], refl["floor"]])
    out["table_reflectances"] = dict(zip(("ceiling", "walls", "floor"), REFLECTANCES[k]))
    level = floor_level(sol, up)
    worst, no_glare = None, []
    for name, members in groups.items():
        _, src, shape = members[0]
        flux_table = float(src.table.flux())
        ltype = LuminaireType(name=name, table=src.table, shape=shape, frame=np.asarray(src.frame, dtype=np.float64),
                              flux=flux_table)
        H = float(np.mean([float(np.asarray(m[1].position) @ up) - level - EYE_HEIGHT for m in members]))
        scales = [float(np.asarray(m[1].color) @ LUMINOUS) for m in members]
        scale = max(scales)
        entry = {"type": name, "luminaires": [m[0].name for m in members], "H": H, "flux_table": flux_table,
                 "flux": scale * flux_table}
        std = standard_table(ltype, spacing_to_height=spacing_to_height)
        out["tables"][name] = {"rooms": [list(r) for r in STANDARD_ROOMS],
                               "reflectances": [list(r) for r in REFLECTANCES], "flux": flux_table,
                               **{o: _cells(std[o]) for o in ORIENTATIONS}}
        if not H > 0:
            entry["note"] = f"the luminaires are not above the {EYE_HEIGHT:g} m eye: no tabular UGR"
            out["types"].append(entry)
            continue
        correction = 8.0 * math.log10(scale)
        lines = {}
        for facing, sight in sight_lines(ltype, up).items():
            X, Y = floor_extent(sol, up, np.cross(sight, up)), floor_extent(sol, up, sight)
            column = orientation_table(ltype, sight, up, [REFLECTANCES[k]],
                                       spacing_to_height=spacing_to_height)[:, 0]
            value = interpolate_room(column, X / H, Y / H) + correction
            lines[f"C{int(facing)}"] = {"X": X, "Y": Y, "X_H": X / H, "Y_H": Y / H,
                                        "UGR": float(value) if np.isfinite(value) else None}
        cross = _worst(lines["C0"]["UGR"], lines["C180"]["UGR"])
        end = _worst(lines["C90"]["UGR"], lines["C270"]["UGR"])
        entry.update({"flux_correction": correction, "crosswise": cross, "endwise": end, "UGR": _worst(cross, end),
                      "sight_lines": lines})
        if max(scales) - min(scales) > 1e-9 * max(scales):
            entry["note"] = "the type's luminaires differ in flux: rated at the brightest"
        if entry["UGR"] is None:
            entry["note"] = "no luminaire of the type in the observer's field (no light toward the eye): no glare"
            no_glare.append(name)
        out["types"].append(entry)
        worst = _worst(worst, entry["UGR"])
    out["value"] = worst
    if worst is None and no_glare and len(no_glare) == len(out["types"]):
        out["no_glare"] = True
        out["note"] = "no luminaire sends light toward the observers' eyes in the table's field: no discomfort glare"
    elif worst is None:
        out["note"] = f"no luminaire above the {EYE_HEIGHT:g} m eye to rate"
    return out


def _worst(a, b):
    """The larger of two UGR values, either of which may be None (no glare source)."""
    return b if a is None else a if b is None else max(a, b)


def _cells(table: np.ndarray) -> list:
    """A table for report.json: 3 decimals, None where no luminaire counts (NaN)."""
    return [[round(float(v), 3) if np.isfinite(v) else None for v in row] for row in np.asarray(table)]
