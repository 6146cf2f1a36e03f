"""EN 12464-1:2021 verification of the scene's task areas, in the maintained state.

For each ``[[task_areas]]`` entry (`radiosity.scene.tasks.TaskArea`):

- the task area, its immediate surrounding (a band ``surrounding.width`` = 0.5 m wide round it)
  and the background (a band ``background.width`` = 3 m round that, within the room: points off
  the floor or inside a solid are left out), each on EN 12464-1's grid (p = 0.2 x 5^log10(d),
  `radiosity.results.plan.standard_spacing`, points p'/2 in from the edges; the task may give its
  ``spacing``) at the task's height, horizontal illuminance by the grids' own evaluation
  (`radiosity.transport.points.PointLight`): E_m (the mean) and U_o = E_min / E_m;
- the standard's relations unless the scene gives its own: the surrounding's E_m 500 lx for a
  task of 750 lx or more, 300 for 500, 200 for 300 (and above 200), the task's own at or below
  200; its U_o >= 0.40; the background's E_m >= a third of the surrounding's, U_o >= 0.10;
- the cylindrical illuminance E_z (its mean and U_o, >= 0.10 by default) at 1.2 m (seated) or 1.6 m
  (standing) over the task area, and the modelling ratio mean E_z / mean E_h there;
- the walls and the ceiling from the solution: its element illuminance read on EN 12464-1's grid
  over each wall's and the ceiling's planes (`surface_grid`; points behind furniture standing
  within 0.1 m of them left out), E_m and U_o = min / mean: 75 lx
  and 50 lx in offices, classrooms and hospitals, 50 and 30 elsewhere (``[compliance]
  room_type``), U_o >= 0.10 both;
- UGR_L: the room's tabular UGR for its luminaire layout by CIE 190's method
  (`radiosity.results.ugr_table.room_ugr`: each luminaire type's standard UGR table at the
  room's X/H, Y/H and nearest reflectances, the worse of crosswise and endwise), the row's
  ``method`` "CIE 190 tabular", the scene's ``[[views]]`` CIE 117 values kept beside it
  (``views``, and a note); where no luminaire can be rated by the table (no luminous area, none
  above the eye), the worst of the views (CIE 117), else of four observers at the task's edges
  (the midpoints of its bounding box's sides, at the posture's eye height, each looking
  horizontally across the task), ``method`` saying which;
- R_a: CIE 13.3 general colour rendering index of the luminaires' spectra (the lowest;
  colour-science computes it), unknown where a luminaire gives no spectrum.

report.json ``compliance``: {task name: [{"quantity", "area" ("task" | "surrounding" |
"background"), "required", "value", "pass"}, ...]}; ``required`` is a minimum except for UGR_L
(a maximum) and modelling ([minimum, maximum] where both are given). Rows about the room (walls,
ceiling) and about the task's light (E_z, UGR, R_a) have area "task".
"""

from __future__ import annotations

import numpy as np

#: EN 12464-1:2021 Table 1 (immediate surrounding) and 4.3.2
SURROUNDING_U_O = 0.40
BACKGROUND_SHARE = 1.0 / 3.0
BACKGROUND_U_O = 0.10
ROOM_U_O = 0.10
E_Z_U_O = 0.10
#: a vertical element's normal is within this of the horizontal (|n . up| below it)
VERTICAL = 0.02


def surrounding_requirement(task_E_m: float) -> float:
    """The immediate surrounding's E_m for a task's E_m (EN 12464-1:2021 Table 1)."""
    if task_E_m >= 750:
        return 500.0
    if task_E_m >= 500:
        return 300.0
    if task_E_m > 200:
        return 200.0
    return float(task_E_m)


def _row(quantity, area, required, value, passed, **extra) -> dict:
    return {"quantity": quantity, "area": area, "required": required,
            "value": None if value is None else float(value), "pass": bool(passed), **extra}


def _stats(e: np.ndarray):
    if len(e) == 0:
        return None, None
    mean = float(e.mean())
    return mean, (float(e.min()) / mean if mean > 0 else 0.0)


def room_surfaces(scene, sol) -> tuple[np.ndarray, np.ndarray]:
    """(walls (ne,) bool, ceilings (ne,) bool): the named ``[compliance]`` surfaces' elements, else
    the vertical (walls) and downward-facing (ceiling) elements whose plane has the whole scene
    on its lit side (the room's outer planes: furniture has the room behind it); panes and
    hidden elements are left out."""
    up = np.asarray(scene.up, dtype=np.float64)
    n_up = sol.normal @ up
    mats = scene.materials
    plain = np.array([not np.any(m.transmittance > 0) for m in mats])[sol.material_id] & ~sol.hidden
    vertical = np.abs(n_up) < VERTICAL
    downward = n_up < -1 + VERTICAL
    comp = scene.compliance
    labels = [s.label for s in scene.surfaces]

    def named(names):
        ids = [labels.index(n) for n in names]
        return np.isin(sol.surface_id, ids)

    diag = float(np.linalg.norm(np.ptp(sol.vertices, axis=0)))
    tol = 1e-3 * diag
    # one test per distinct plane of the candidates
    cand = np.nonzero(plain & (vertical | downward))[0]
    d = np.einsum("ij,ij->i", sol.normal[cand], sol.centroid[cand])
    key = np.round(np.concatenate([sol.normal[cand], d[:, None] / max(tol, 1e-12)], axis=1), 3)
    outer = np.zeros(len(sol.area), dtype=bool)
    if len(cand):
        _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
        ok = np.array([float(np.min(sol.vertices @ sol.normal[cand[i]] - d[i])) >= -tol for i in first])
        outer[cand] = ok[inverse.ravel()]
    walls = named(comp.walls) & plain if comp is not None and comp.walls else outer & vertical
    ceilings = named(comp.ceilings) & plain if comp is not None and comp.ceilings else outer & downward
    return walls, ceilings


#: a wall or ceiling point with a surface this close in front of it (m) is behind furniture
#: standing against it, and left out of the wall's or ceiling's grid
BEHIND_FURNITURE = 0.1


def surface_grid(sol, mask: np.ndarray, rays=None) -> tuple[np.ndarray, int]:
    """((m,) lux, points left out): the solution's illuminance on EN 12464-1 grids over the
    elements of ``mask``, one grid per plane (p = `standard_spacing` of the plane's longer side,
    points p'/2 in from its edges); each point takes the element it lies on (the nearest
    centroid, within the element's size), points in openings none; with ``rays`` (a
    `SceneRays`), points with a surface within `BEHIND_FURNITURE` in front are left out."""
    from scipy.spatial import cKDTree

    from radiosity.results.plan import lattice
    from raytrace.optics.frame import frame_from_normal

    idx = np.nonzero(mask)[0]
    if len(idx) == 0:
        return np.zeros(0), 0
    n = sol.normal[idx]
    d = np.einsum("ij,ij->i", n, sol.centroid[idx])
    diag = float(np.linalg.norm(np.ptp(sol.vertices, axis=0)))
    key = np.round(np.concatenate([n, d[:, None] / (1e-3 * diag)], axis=1), 2)
    _, group = np.unique(key, axis=0, return_inverse=True)
    out, behind = [], 0
    E = sol.illuminance
    for g in np.unique(group):
        elems = idx[group.ravel() == g]
        t, b = (np.asarray(a, dtype=np.float64).reshape(-1, 3)[0] for a in frame_from_normal(sol.normal[elems[:1]]))
        corners = sol.elem_corners[elems]
        verts = sol.vertices[corners[corners >= 0]]
        plane = np.stack([verts @ t, verts @ b], axis=1)
        lo, hi = plane.min(axis=0), plane.max(axis=0)
        if np.any(hi - lo <= 0):
            continue
        box = np.array([lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]])
        pts, _ = lattice(box)
        c2 = np.stack([sol.centroid[elems] @ t, sol.centroid[elems] @ b], axis=1)
        dist, near = cKDTree(c2).query(pts)
        size = np.sqrt(2.0 * sol.area[elems[near]])  # the element's diagonal, about
        ok = dist <= 0.75 * size
        if rays is not None and ok.any():
            nrm = sol.normal[elems[:1]][0]
            origin = (pts[ok, :1] * t + pts[ok, 1:2] * b) + (sol.centroid[elems[0]] @ nrm) * nrm
            hits = rays.engine.intersect(origin + rays.offset * nrm, np.tile(nrm, (len(origin), 1)))
            near_hit = hits.hit & (hits.t < BEHIND_FURNITURE)
            behind += int(near_hit.sum())
            sel = np.nonzero(ok)[0]
            ok[sel[near_hit]] = False
        out.append(E[elems[near[ok]]])
    return (np.concatenate(out) if out else np.zeros(0)), behind


def _surface_rows(sol, walls, ceilings, req, room_type, rays=None):
    from radiosity.scene.tasks import ROOM_TYPES

    rows = []
    e_wall, e_ceil = ROOM_TYPES[room_type]
    for name, mask, default in (("wall", walls, e_wall), ("ceiling", ceilings, e_ceil)):
        req_e = req.get(f"E_m_{name}", default)
        req_u = req.get(f"U_o_{name}", ROOM_U_O)
        e, behind = surface_grid(sol, mask, rays)
        if len(e) == 0:
            rows.append(_row(f"E_m_{name}", "task", req_e, None, False, note=f"no {name} elements found"))
            continue
        mean, u = _stats(e)
        src = "requirements" if f"E_m_{name}" in req else f"EN 12464-1:2021, room type {room_type}"
        rows.append(_row(f"E_m_{name}", "task", req_e, mean, mean >= req_e, source=src, points=int(len(e)),
                         behind_furniture=behind, area_m2=float(sol.area[mask].sum())))
        rows.append(_row(f"U_o_{name}", "task", req_u, u, u >= req_u))
    return rows


def zone_points(task, sol, up, rays):
    """{"task" | "surrounding" | "background": (points (m, 3) m, spacing m)} at the task's level
    (the background within the room)."""
    import shapely

    from radiosity.results.plan import floor_level, in_room, lattice, to_world

    level = task.height + (floor_level(sol, up) if task.over_floor else 0.0)
    poly = shapely.Polygon(task.outline)
    w1, w2 = task.surrounding.width, task.background.width
    ring1 = poly.buffer(w1, join_style="mitre")
    ring2 = ring1.buffer(w2, join_style="mitre")
    zones = {}
    plan, p = lattice(task.outline, task.spacing)
    zones["task"] = (to_world(plan, np.full(len(plan), level), up), p)
    for name, outer, inner in (("surrounding", ring1, poly), ("background", ring2, ring1)):
        if outer.area - inner.area <= 1e-9:
            continue
        band = outer.difference(inner)
        box = np.asarray(shapely.envelope(outer).exterior.coords)[:-1]
        plan, p = lattice(box, None, region=band)
        plan = plan[~shapely.contains_xy(inner, plan[:, 0], plan[:, 1])]
        pts = to_world(plan, np.full(len(plan), level), up)
        zones[name] = (pts[in_room(pts, rays, up)], p)
    return zones, level


def _observers(task, level_floor, up, posture_height):
    """Four observer `View`s at the task's bounding box's side midpoints, looking across it."""
    from radiosity.results.plan import to_world
    from radiosity.scene.model import View

    lo, hi = task.outline.min(axis=0), task.outline.max(axis=0)
    c = 0.5 * (lo + hi)
    mids = np.array([[lo[0], c[1]], [hi[0], c[1]], [c[0], lo[1]], [c[0], hi[1]]])
    eyes = to_world(mids, np.full(4, level_floor + posture_height), up)
    target = to_world(c[None], [level_floor + posture_height], up)[0]
    out = []
    for k, eye in enumerate(eyes):
        out.append(View(name=f"{task.name} observer {k + 1}", eye=eye, look_at=target, up=up, fov=60.0,
                        resolution=(64, 36), aperture=0.0, focus_distance=1.0, samples=1))
    return out


def _ugr_row(task, scene, sol, limit, views, tabular, settings, dim, floor, up, eye, light=None) -> dict:
    """The UGR_L row: the room's tabular UGR (CIE 190, `radiosity.results.ugr_table`), the views'
    CIE 117 values kept beside it; where no luminaire can be rated by the table, the worst of
    the views, else of four observers at the task's edges (CIE 117 formula)."""
    from radiosity.results.glare import view_ugr
    from radiosity.results.ugr_table import METHOD

    rated = {k: float(v["UGR"]) for k, v in (views or {}).items() if v.get("UGR") is not None}
    extra = {}
    if rated:
        extra["views"] = rated
    value = tabular.get("value") if tabular else None
    if value is not None:
        extra["tabular"] = {t["type"]: {k: t[k] for k in ("UGR", "crosswise", "endwise", "H", "flux_correction",
                                                          "luminaires") if k in t}
                            for t in tabular["types"] if t.get("UGR") is not None}
        extra["reflectances"] = {"room": tabular["room_reflectances"], "table": tabular["table_reflectances"]}
        notes = []
        if rated:
            notes.append("the views' UGR (CIE 117 formula): " + ", ".join(f"{k} {v:.1f}" for k, v in rated.items()))
        if tabular.get("not_rated"):
            notes.append("not rated (no luminous area): " + ", ".join(tabular["not_rated"]))
        if notes:
            extra["note"] = "; ".join(notes)
        return _row("UGR_L", "task", limit, value, value <= limit, method=METHOD, **extra)
    if tabular and tabular.get("no_glare"):
        return _row("UGR_L", "task", limit, None, True, method=METHOD, note=tabular["note"], **extra)
    why = (tabular or {}).get("note", "no tabular UGR")
    if rated:
        worst = max(rated.values())
        return _row("UGR_L", "task", limit, worst, worst <= limit, method="CIE 117 at the scene's views",
                    note=f"{why}; the worst of the views", **extra)
    observed = {k: v["UGR"] for k, v in view_ugr(scene, sol, _observers(task, floor, up, eye), settings,
                                                 dim=dim, light=light).items() if v.get("UGR") is not None}
    worst = max(observed.values(), default=None)
    return _row("UGR_L", "task", limit, worst, worst is not None and worst <= limit,
                method="CIE 117 at four observers at the task's edges",
                note=why if worst is not None else f"{why}; no luminaire rated", **extra)


def colour_rendering(scene) -> tuple[float | None, str]:
    """(the lowest CIE 13.3 R_a of the lit luminaires' spectra or None, how it was found)."""
    lit = [l for l in scene.luminaires if l.dimming > 0]
    if not lit:
        return None, "no luminaire"
    missing = [l.name for l in lit if l.spectrum is None]
    if missing:
        return None, f"no spectrum for {missing[0]}: R_a unknown"
    try:
        import colour
    except ImportError:  # pragma: no cover - a dependency
        return None, "colour-science is not installed"
    from raytrace.optics.spectral import WAVELENGTHS

    values = {}
    for l in lit:
        key = l.spectrum_name or l.name
        if key not in values:
            sd = colour.SpectralDistribution(dict(zip(WAVELENGTHS, np.asarray(l.spectrum))), name=key)
            values[key] = float(colour.colour_rendering_index(sd))
    worst = min(values, key=values.get)
    return values[worst], f"CIE 13.3 (colour-science), lowest: {worst}"


def evaluate_task(task, scene, sol, light, rays, views: dict, settings, dim, walls, ceilings, tabular=None):
    """(rows, {zone name: (points, lux)} for the CSVs) of one task area; ``tabular`` the room's
    `radiosity.results.ugr_table.room_ugr` (computed here where None and the task asks UGR_L)."""
    from radiosity.results.plan import floor_level

    if tabular is None and "UGR_L" in task.requirements:
        from radiosity.results.ugr_table import room_ugr

        tabular = room_ugr(scene, sol, walls, ceilings, dim=dim)
    from radiosity.scene.tasks import POSTURE_HEIGHT
    from raytrace.optics.colour import LUMINOUS

    up = np.asarray(scene.up, dtype=np.float64)
    req = task.requirements
    zones, level = zone_points(task, sol, up, rays)
    rows, values = [], {}
    for name, (pts, p) in zones.items():
        normals = np.tile(up, (len(pts), 1))
        if len(pts):
            d, c, i = light.rgb(light.plane(pts, normals))
            e = (d + c + i) @ LUMINOUS
        else:
            e = np.zeros(0)
        values[name] = (pts, e, p)
    e_task = values["task"][1]
    mean, u = _stats(e_task)
    from radiosity.results.plan import in_room

    off = int((~in_room(values["task"][0], rays, up)).sum()) if len(e_task) else 0
    where = {} if not off else {"off_floor": off, "note": f"{off} of the task's {len(e_task)} points are not "
                                                          "over a floor in the room (outside it or inside a solid)"}
    if off == len(e_task):
        mean, u = None, None
    if "E_m" in req:
        rows.append(_row("E_m", "task", req["E_m"], mean, mean is not None and mean >= req["E_m"],
                         points=int(len(e_task)), spacing=values["task"][2], **where))
    if "U_o" in req:
        rows.append(_row("U_o", "task", req["U_o"], u, u is not None and u >= req["U_o"]))
    sur_req = task.surrounding.E_m
    if sur_req is None and "E_m" in req:
        sur_req = surrounding_requirement(req["E_m"])
    for name, band, e_req, u_req in (
            ("surrounding", task.surrounding, sur_req, task.surrounding.U_o if task.surrounding.U_o is not None
             else SURROUNDING_U_O),
            ("background", task.background,
             task.background.E_m if task.background.E_m is not None else (
                 None if sur_req is None else BACKGROUND_SHARE * sur_req),
             task.background.U_o if task.background.U_o is not None else BACKGROUND_U_O)):
        if name not in values or len(values[name][1]) == 0:
            continue
        m, uu = _stats(values[name][1])
        if e_req is not None:
            rows.append(_row("E_m", name, e_req, m, m >= e_req, points=int(len(values[name][1])),
                             spacing=values[name][2], width=band.width))
        rows.append(_row("U_o", name, u_req, uu, uu >= u_req))
    floor = floor_level(sol, up)
    eye = POSTURE_HEIGHT[task.posture]
    if "E_z" in req or "modelling" in req:
        from radiosity.results.plan import lattice, to_world

        plan, _ = lattice(task.outline, task.spacing)
        pts = to_world(plan, np.full(len(plan), floor + eye), up)
        d, c, i = light.rgb(light.cylindrical(pts))
        ez = (d + c + i) @ LUMINOUS
        values["cylindrical"] = (pts, ez, None)
        mz, uz = _stats(ez)
        if "E_z" in req:
            rows.append(_row("E_z", "task", req["E_z"], mz, mz is not None and mz >= req["E_z"], height=eye,
                             posture=task.posture))
            uz_req = req.get("U_o_z", E_Z_U_O)
            rows.append(_row("U_o_z", "task", uz_req, uz, uz is not None and uz >= uz_req))
        if "modelling" in req:
            d, c, i = light.rgb(light.plane(pts, np.tile(up, (len(pts), 1))))
            eh = (d + c + i) @ LUMINOUS
            ratio = float(ez.mean() / eh.mean()) if len(eh) and eh.mean() > 0 else None
            lo, hi = req["modelling"]
            ok = ratio is not None and ratio >= lo and (hi is None or ratio <= hi)
            rows.append(_row("modelling", "task", lo if hi is None else [lo, hi], ratio, ok, height=eye))
    if "UGR_L" in req:
        rows.append(_ugr_row(task, scene, sol, req["UGR_L"], views, tabular, settings, dim, floor, up, eye, light))
    if "R_a" in req:
        ra, how = colour_rendering(scene)
        rows.append(_row("R_a", "task", req["R_a"], ra, ra is not None and ra >= req["R_a"], note=how))
    room_type = scene.compliance.room_type if scene.compliance is not None else "other"
    rows += _surface_rows(sol, walls, ceilings, req, room_type, rays)
    return rows, values


def compliance_report(scene, sol, light, views: dict, settings=None, dim=None, out_dir=None, *,
                      tabular=None) -> dict | None:
    """report.json ``compliance`` (None without task areas); writes grids/TASK_ZONE.csv (the
    task, surrounding, background and cylindrical points) into ``out_dir`` where given.
    ``tabular``: the room's `radiosity.results.ugr_table.room_ugr` (computed here where a task
    asks UGR_L and it is None)."""
    if not scene.task_areas:
        return None
    from pathlib import Path

    walls, ceilings = room_surfaces(scene, sol)
    if tabular is None and any("UGR_L" in t.requirements for t in scene.task_areas):
        from radiosity.results.ugr_table import room_ugr

        tabular = room_ugr(scene, sol, walls, ceilings, dim=dim)
    out = {}
    for task in scene.task_areas:
        rows, values = evaluate_task(task, scene, sol, light, light.rays, views, settings, dim, walls, ceilings,
                                     tabular)
        out[task.name] = rows
        if out_dir is not None:
            folder = Path(out_dir) / "grids"
            folder.mkdir(parents=True, exist_ok=True)
            for zone, (pts, e, _) in values.items():
                _write_zone(folder / f"{task.name}_{zone}.csv", pts, e)
    return out


def _write_zone(path, points, lux):
    from pathlib import Path

    from raytrace.atomic import atomic_write

    rows = ["x,y,z,illuminance"] + [f"{p[0]:.6f},{p[1]:.6f},{p[2]:.6f},{e:.6g}" for p, e in zip(points, lux)]
    atomic_write(Path(path), lambda tmp: Path(tmp).write_text("\n".join(rows) + "\n"))
