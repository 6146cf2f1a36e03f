"""EN 12464-1:2021 task areas and the room's compliance settings, as the scene gives them.

``[[task_areas]]``::

    [[task_areas]]
    name = "desk"
    origin = [1.5, 1.0, 0.8]        # a horizontal rectangle origin + u + v, or
    u = [1.6, 0, 0]
    v = [0, 0.8, 0]
    # polygon = [[x, y], ...]       # a floor-plan polygon at `height` over the floor
    # height = 0.8                  #   (points [x, y, z] give their own height)
    spacing = 0.2                   # optional: by default EN 12464-1's p = 0.2 x 5^log10(d)
    posture = "seated"              # E_z at 1.2 m ("seated") or 1.6 m ("standing")
    requirements = { E_m = 500, U_o = 0.6, UGR_L = 19, R_a = 80, E_z = 150, modelling = [0.3, 0.6] }
    surrounding = { E_m = 300, U_o = 0.4, width = 0.5 }   # optional: the standard's relations
    background = { E_m = 100, U_o = 0.1, width = 3 }

``requirements`` may also name ``E_m_wall``, ``U_o_wall``, ``E_m_ceiling``, ``U_o_ceiling``
(defaults from ``[compliance] room_type``) and ``U_o_z`` (default 0.10 where E_z is asked).
``modelling`` is a minimum or [minimum, maximum] of E_z / E_h.

``[compliance]``: ``room_type`` ("office", "classroom", "education", "hospital", "healthcare":
walls 75 lx and ceilings 50 lx; "other", the default: 50 and 30; U_o >= 0.10 for both), and
optional ``walls`` / ``ceilings``, lists of ``[[surfaces]]`` names that are the room's walls and
ceiling (by default the vertical and downward-facing elements on the room's outer planes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from radiosity.scene.table import Table, _missing, _vector, named_entries

#: EN 12464-1:2021 5.2: the cylindrical illuminance's height over the floor, m
POSTURE_HEIGHT = {"seated": 1.2, "standing": 1.6}
#: the default height of a plan polygon's task area over the floor, m
DEFAULT_TASK_HEIGHT = 0.8
#: the bands round a task area (EN 12464-1:2021 4.3.2), m
SURROUNDING_WIDTH = 0.5
BACKGROUND_WIDTH = 3.0
#: walls and ceiling by room type (EN 12464-1:2021 4.3.3): (E_m wall, E_m ceiling) lux
ROOM_TYPES = {"office": (75.0, 50.0), "classroom": (75.0, 50.0), "education": (75.0, 50.0),
              "hospital": (75.0, 50.0), "healthcare": (75.0, 50.0), "other": (50.0, 30.0)}
REQUIREMENT_KEYS = ("E_m", "U_o", "UGR_L", "R_a", "E_z", "U_o_z", "E_m_wall", "U_o_wall", "E_m_ceiling",
                    "U_o_ceiling", "modelling")


@dataclass(frozen=True)
class Band:
    """A band round the task: width m; E_m, U_o the scene's values (None: the standard's)."""

    width: float
    E_m: float | None = None
    U_o: float | None = None


@dataclass(frozen=True)
class TaskArea:
    """One ``[[task_areas]]`` entry.

    outline : (k, 2) float64 m, the area in the plan (coordinates along `plan_axes` of the up vector)
    height : m, over the floor (``over_floor``) or the absolute level along up
    spacing : m or None (EN 12464-1's rule); posture : "seated" | "standing"
    requirements : {key: value} of REQUIREMENT_KEYS the scene gives (modelling: (lo, hi))
    """

    name: str
    outline: np.ndarray
    height: float
    over_floor: bool
    spacing: float | None
    posture: str
    requirements: dict
    surrounding: Band
    background: Band


@dataclass(frozen=True)
class Compliance:
    room_type: str = "other"
    walls: tuple | None = None  # surface names, or None: found from the geometry
    ceilings: tuple | None = None


def plan_axes(up) -> tuple[np.ndarray, np.ndarray]:
    """(e1, e2): the plan's axes, unit (3,) each, perpendicular to ``up`` (e1 x e2 = up), as
    `radiosity.transport.sensors.lattice_for` lays work planes (world x projected, where it can)."""
    up = np.asarray(up, dtype=np.float64)
    up = up / np.linalg.norm(up)
    e1 = np.array([1.0, 0, 0]) if abs(up[0]) < 0.9 else np.array([0, 1.0, 0])
    e1 = e1 - (e1 @ up) * up
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(up, e1)


def read_plan_polygon(t, key: str, scale: float, up) -> tuple[np.ndarray, np.ndarray | None]:
    """A polygon of [x, y] (plan) or [x, y, z] points: ((k, 2) plan coordinates m, (k,) levels
    along up m or None for [x, y] points). The plan's x, y are the world's where up is z."""
    import shapely

    raw = t.raw(key)
    if not isinstance(raw, list) or len(raw) < 3:
        raise t.error(key, "expected a list of at least 3 points [x, y] or [x, y, z]")
    n = len(raw[0]) if isinstance(raw[0], list) else 0
    if n not in (2, 3) or any(not isinstance(p, list) or len(p) != n for p in raw):
        raise t.error(key, "expected points of 2 numbers [x, y] or of 3 [x, y, z], all alike")
    pts = np.array([_vector(t, key, p, n) for p in raw]) * scale
    e1, e2 = plan_axes(up)
    if n == 2:
        plan, level = pts, None
        if not np.allclose(np.asarray(up, float) / np.linalg.norm(up), [0, 0, 1.0]):
            raise t.error(key, "plan points [x, y] need up = [0, 0, 1]: give [x, y, z] points")
    else:
        plan, level = np.stack([pts @ e1, pts @ e2], axis=1), pts @ (np.asarray(up, float) / np.linalg.norm(up))
    area = 0.5 * abs(float(np.sum(plan[:, 0] * np.roll(plan[:, 1], -1) - np.roll(plan[:, 0], -1) * plan[:, 1])))
    if area <= 1e-12:
        raise t.error(key, "degenerate polygon (zero area)")
    if len(plan) > 3 and not shapely.LinearRing(plan).is_simple:
        raise t.error(key, "polygon edges cross each other")
    return plan, level


def _band(t, key, width):
    if not t.has(key):
        return Band(width=width)
    b = Table(t.file, t.sub(key), t.raw(key))
    out = Band(width=b.number("width", width, minimum=0.0), E_m=b.number("E_m", None, minimum=0.0),
               U_o=b.number("U_o", None, minimum=0.0, maximum=1.0))
    b.finish()
    return out


def _requirements(t) -> dict:
    if not t.has("requirements"):
        return {}
    r = Table(t.file, t.sub("requirements"), t.raw("requirements"))
    out = {}
    for k in REQUIREMENT_KEYS:
        if not r.has(k):
            continue
        if k == "modelling":
            raw = r.raw(k)
            if isinstance(raw, list):
                lo, hi = _vector(r, k, raw, 2)
                if not 0 <= lo <= hi:
                    raise r.error(k, "expected [minimum, maximum] with 0 <= minimum <= maximum")
                out[k] = (float(lo), float(hi))
            else:
                out[k] = (r.number(k, minimum=0.0), None)
        elif k.startswith("U_o"):
            out[k] = r.number(k, minimum=0.0, maximum=1.0)
        elif k == "UGR_L":
            out[k] = r.number(k, minimum=0.0, maximum=40.0)
        elif k == "R_a":
            out[k] = r.number(k, minimum=0.0, maximum=100.0)
        else:
            out[k] = r.number(k, minimum=0.0)
    r.finish()
    return out


def read_task_areas(top, scale: float, up) -> list:
    up = np.asarray(up, dtype=np.float64) / np.linalg.norm(up)
    out = []
    for i, t, name in named_entries(top, "task_areas", "task", "task area"):
        if t.has("polygon") == t.has("origin"):
            raise t.error(None, "needs exactly one of polygon, origin (with u and v)")
        e1, e2 = plan_axes(up)
        if t.has("origin"):
            o = t.vector("origin") * scale
            u = (t.vector("u") if t.has("u") else _missing(t, "u")) * scale
            v = (t.vector("v") if t.has("v") else _missing(t, "v")) * scale
            for key, vec in (("u", u), ("v", v)):
                if np.linalg.norm(vec) == 0 or abs(vec @ up) > 1e-6 * np.linalg.norm(vec):
                    raise t.error(key, "a task area is horizontal: u and v must be non-zero and perpendicular to up")
            if np.linalg.norm(np.cross(u, v)) < 1e-12:
                raise t.error("v", "u and v must not be parallel")
            corners = np.array([o, o + u, o + u + v, o + v])
            outline = np.stack([corners @ e1, corners @ e2], axis=1)
            height, over_floor = float(o @ up), False
            if t.has("height"):
                raise t.error("height", "a rectangle's height is its origin's: leave height out")
        else:
            outline, level = read_plan_polygon(t, "polygon", scale, up)
            if level is None:
                height, over_floor = t.number("height", DEFAULT_TASK_HEIGHT / scale) * scale, True
            else:
                if np.ptp(level) > 1e-6 * max(1.0, float(np.abs(level).max())):
                    raise t.error("polygon", "a task area is horizontal: its points need one height")
                if t.has("height"):
                    raise t.error("height", "the polygon's points [x, y, z] give its height: leave height out")
                height, over_floor = float(level[0]), False
        spacing = t.number("spacing", None)
        if spacing is not None:
            if spacing <= 0:
                raise t.error("spacing", "must be positive")
            spacing *= scale
        posture = t.string("posture", "seated", choices=list(POSTURE_HEIGHT))
        req = _requirements(t)
        surrounding = _band(t, "surrounding", SURROUNDING_WIDTH / scale)
        background = _band(t, "background", BACKGROUND_WIDTH / scale)
        surrounding = Band(width=surrounding.width * scale, E_m=surrounding.E_m, U_o=surrounding.U_o)
        background = Band(width=background.width * scale, E_m=background.E_m, U_o=background.U_o)
        t.finish()
        out.append(TaskArea(name=name, outline=outline, height=height, over_floor=over_floor,
                            spacing=spacing, posture=posture, requirements=req,
                            surrounding=surrounding, background=background))
    return out


def read_compliance(top, surface_names) -> Compliance | None:
    if not top.has("compliance"):
        return None
    t = Table(top.file, "compliance", top.raw("compliance"))
    room = t.string("room_type", "other", choices=list(ROOM_TYPES))
    lists = {}
    for key in ("walls", "ceilings"):
        raw = t.raw(key)
        if raw is None:
            lists[key] = None
            continue
        if not isinstance(raw, list) or not raw or not all(isinstance(x, str) for x in raw):
            raise t.error(key, "expected a list of [[surfaces]] names")
        unknown = [x for x in raw if x not in surface_names]
        if unknown:
            raise t.error(key, f"no surface named '{unknown[0]}'")
        lists[key] = tuple(raw)
    t.finish()
    return Compliance(room_type=room, walls=lists["walls"], ceilings=lists["ceilings"])
