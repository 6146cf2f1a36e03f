"""Writes scene.toml: a two-storey house of four rooms, doors between the rooms of each storey
and a stair opening (with its flight) between the storeys. Run from anywhere:
``python sample_rooms/building/make_scene.py``; the scene file is committed beside it.

Every room's walls are its own polygons facing into it (a wall between two rooms is two polygons
back to back), so each [[surfaces]] entry belongs to one room and [[zones]] could name them; the
scene leaves the zones to ``[solve] zones = "auto"``."""

from __future__ import annotations

from pathlib import Path

H = 2.8  # room height, m
SLAB = 0.2  # floor slab between the storeys, m (the upper rooms stand on z = H + SLAB)
WALL = 0.1  # the wall between two rooms of a storey, m: from x = 4.95 to 5.05
DOOR = (1.5, 2.4, 2.1)  # door in the wall at x = 5: y from, y to, height
STAIR = (0.3, 1.3, 2.6, 3.8)  # stair opening in the slab: x from, x to, y from, y to

ROOMS = [  # name, x0, x1, y0, y1, storey
    ("living", 0.0, 4.95, 0.0, 4.0, 0), ("kitchen", 5.05, 8.0, 0.0, 4.0, 0),
    ("bedroom", 0.0, 4.95, 0.0, 4.0, 1), ("study", 5.05, 8.0, 0.0, 4.0, 1),
]
LIGHTS = {"living": [(2.0, 1.5, 2.5), (3.8, 3.0, 2.5)], "kitchen": [(6.5, 2.0, 2.5)],
          "bedroom": [(2.5, 2.0, 2.5)], "study": []}  # the study is lit through its door only


def rect(corners):
    return "[" + ", ".join("[" + ", ".join(f"{c:g}" for c in p) + "]" for p in corners) + "]"


def wall_pieces(a0, a1, z0, z1, hole=None):
    """Rectangles (a0, a1, b0, b1) covering [a0, a1] x [z0, z1] less a door hole (h0, h1, top),
    top measured from z0."""
    if hole is None:
        return [(a0, a1, z0, z1)]
    h0, h1, top = hole
    return [(a0, h0, z0, z1), (h1, a1, z0, z1), (h0, h1, z0 + top, z1)]


def facing(pts, centre):
    """The rectangle's corners in the order that makes it face ``centre`` (counter-clockwise
    seen from the room)."""
    e1 = [pts[1][i] - pts[0][i] for i in range(3)]
    e2 = [pts[2][i] - pts[1][i] for i in range(3)]
    n = (e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0])
    to_centre = sum(n[i] * (centre[i] - pts[0][i]) for i in range(3))
    return pts if to_centre > 0 else pts[::-1]


def room_polygons(x0, x1, y0, y1, z0, z1, *, door_x=None, floor_hole=None, ceiling_hole=None):
    """(key, polygon) of a room's walls, floor and ceiling, each facing into the room."""
    out = []
    centre = ((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2)
    # walls: corners counter-clockwise seen from inside (`facing`)
    walls = {
        "wall-south": (lambda a, b: (a, y0, b), x0, x1, +1),   # faces +y: runs along +x
        "wall-north": (lambda a, b: (a, y1, b), x1, x0, -1),   # faces -y: runs along -x
        "wall-west": (lambda a, b: (x0, a, b), y1, y0, -1),    # faces +x: runs along -y
        "wall-east": (lambda a, b: (x1, a, b), y0, y1, +1),    # faces -x: runs along +y
    }
    for name, (at, a_start, a_end, sign) in walls.items():
        hole = None
        if door_x is not None and name in door_x:
            hole = DOOR
        lo, hi = min(a_start, a_end), max(a_start, a_end)
        for (a0, a1, b0, b1) in wall_pieces(lo, hi, z0, z1, hole):
            out.append((name, facing([at(a0, b0), at(a1, b0), at(a1, b1), at(a0, b1)], centre)))
    for key, z, up, hole in (("floor", z0, True, floor_hole), ("ceiling", z1, False, ceiling_hole)):
        pieces = [(x0, x1, y0, y1)]
        if hole is not None:
            hx0, hx1, hy0, hy1 = hole
            pieces = [(x0, hx0, y0, y1), (hx1, x1, y0, y1), (hx0, hx1, y0, hy0), (hx0, hx1, hy1, y1)]
        for (a0, a1, b0, b1) in pieces:
            if a1 - a0 <= 0 or b1 - b0 <= 0:
                continue
            out.append((key, facing([(a0, b0, z), (a1, b0, z), (a1, b1, z), (a0, b1, z)], centre)))
    return out


def reveals():
    """(name, corners, a point the reveal faces) of the doors' jambs and heads through the wall
    and of the stair opening's sides through the slab (the wall's and the slab's thickness)."""
    out = []
    xa, xb = 4.95, 5.05
    h0, h1, top = DOOR
    for storey, room in ((0, "living"), (1, "bedroom")):
        z0 = storey * (H + SLAB)
        mid = (5.0, (h0 + h1) / 2, z0 + top / 2)
        out += [(f"{room}-door-jamb-1", [(xa, h0, z0), (xb, h0, z0), (xb, h0, z0 + top), (xa, h0, z0 + top)], mid),
                (f"{room}-door-jamb-2", [(xa, h1, z0), (xb, h1, z0), (xb, h1, z0 + top), (xa, h1, z0 + top)], mid),
                (f"{room}-door-head", [(xa, h0, z0 + top), (xb, h0, z0 + top), (xb, h1, z0 + top),
                                       (xa, h1, z0 + top)], mid)]
    sx0, sx1, sy0, sy1 = STAIR
    za, zb = H, H + SLAB
    mid = ((sx0 + sx1) / 2, (sy0 + sy1) / 2, (za + zb) / 2)
    out += [("living-stair-reveal-1", [(sx0, sy0, za), (sx0, sy1, za), (sx0, sy1, zb), (sx0, sy0, zb)], mid),
            ("living-stair-reveal-2", [(sx1, sy0, za), (sx1, sy1, za), (sx1, sy1, zb), (sx1, sy0, zb)], mid),
            ("living-stair-reveal-3", [(sx0, sy0, za), (sx1, sy0, za), (sx1, sy0, zb), (sx0, sy0, zb)], mid),
            ("living-stair-reveal-4", [(sx0, sy1, za), (sx1, sy1, za), (sx1, sy1, zb), (sx0, sy1, zb)], mid)]
    return out


def main():
    lines = ['# written by make_scene.py: a two-storey house, four rooms, two doors and a stair opening',
             '[scene]', 'name = "Two-storey house"', "",
             "[materials.wall]", "reflectance = 0.7", "[materials.floor]", "reflectance = 0.3",
             "[materials.ceiling]", "reflectance = 0.8", "[materials.stair]", "reflectance = 0.5", ""]
    material = {"wall-south": "wall", "wall-north": "wall", "wall-west": "wall", "wall-east": "wall",
                "floor": "floor", "ceiling": "ceiling"}
    for name, x0, x1, y0, y1, storey in ROOMS:
        z0 = storey * (H + SLAB)
        z1 = z0 + H
        door = {"living": ("wall-east",), "kitchen": ("wall-west",), "bedroom": ("wall-east",),
                "study": ("wall-west",)}[name]
        polys = room_polygons(x0, x1, y0, y1, z0, z1, door_x=door,
                              floor_hole=STAIR if name == "bedroom" else None,
                              ceiling_hole=STAIR if name == "living" else None)
        counts = {}
        for key, pts in polys:
            counts[key] = counts.get(key, 0) + 1
            lines += ["[[surfaces]]", f'name = "{name}-{key}-{counts[key]}"', f"polygon = {rect(pts)}",
                      f'material = "{material[key]}"']
        lines.append("")
    for key, corners, centre in reveals():
        lines += ["[[surfaces]]", f'name = "{key}"', f"polygon = {rect(facing(corners, centre))}",
                  'material = "wall"']
    lines.append("")
    sx0, sx1, sy0, sy1 = STAIR
    lines += ["[[surfaces]]  # the flight up to the stair opening", 'name = "living-stair"',
              f"polygon = {rect([(sx0, 0.6, 0.0), (sx1, 0.6, 0.0), (sx1, sy0, H), (sx0, sy0, H)])}",
              'material = "stair"', ""]
    for room, spots in LIGHTS.items():
        for i, p in enumerate(spots):
            lines += ["[[luminaires]]", f'name = "{room}-{i + 1}"', f"position = [{p[0]:g}, {p[1]:g}, "
                      f"{p[2] + (H + SLAB if room in ('bedroom', 'study') else 0.0):g}]", "intensity = 150", ""]
    for name, x0, x1, y0, y1, storey in ROOMS:
        gx0 = max(x0, 1.8) if name == "living" else x0 + 0.5  # clear of the flight
        lines += ["[[grids]]", f'name = "{name}"', f"origin = [{gx0:g}, {y0 + 0.5:g}, {storey * (H + SLAB) + 0.8:g}]",
                  f"u = [{x1 - 0.5 - gx0:g}, 0, 0]", f"v = [0, {y1 - y0 - 1.0:g}, 0]", "spacing = 0.25", ""]
    lines += ["[solve]", 'preset = "draft"', "tolerance = 1e-5  # both the whole solve and the zones converged: compared to 0.5 %",
              'zones = "auto"', ""]
    (Path(__file__).parent / "scene.toml").write_text("\n".join(lines))


if __name__ == "__main__":
    main()
