"""Writes scene.toml beside this file: the open-plan office floor (python generate.py).

The layout is regular, so the scene file is generated rather than typed: a 30 x 20 x 3 m floor
plate (z up, metres), six columns, three desk-height partitions, 48 desk blocks and a grid of
8 x 6 ceiling luminaires, IES downlights and emitting panels in a checkerboard; columns and
partitions are closed boxes (their faces against the floor and the ceiling are hidden).
"""

from pathlib import Path

LX, LY, LZ = 30.0, 20.0, 3.0
DESK = (1.6, 0.8, 0.74)                     # x, y, height of a desk block
DESK_X = [1.5 + 3.5 * i for i in range(8)]  # desk corners: aisles between them
DESK_Y = [1.5 + 3.0 * j for j in range(6)]
COLUMNS = [(x, y) for x in (7.55, 14.55, 21.55) for y in (6.4, 12.4)]  # centres, 0.5 m square
COLUMN = 0.5
PARTITIONS = [((11.0, 1.0), (11.1, 9.5)), ((18.0, 10.5), (18.1, 19.0)), ((3.0, 9.7), (10.0, 9.8))]
PARTITION_HEIGHT = 1.8
PANEL = 0.6


def poly(points):
    return "[" + ", ".join(f"[{x:.4g}, {y:.4g}, {z:.4g}]" for x, y, z in points) + "]"


def block(name, material, x0, y0, x1, y1, z1, out, *, closed=False):
    """The four sides and the top of an axis-aligned block standing on the floor, normals out;
    ``closed``: its bottom too (a closed solid, so sensor points inside it are left out)."""
    faces = {
        "top": [(x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)],
        "bottom": [(x0, y0, 0), (x0, y1, 0), (x1, y1, 0), (x1, y0, 0)],
        "y-": [(x0, y0, 0), (x1, y0, 0), (x1, y0, z1), (x0, y0, z1)],
        "y+": [(x1, y1, 0), (x0, y1, 0), (x0, y1, z1), (x1, y1, z1)],
        "x-": [(x0, y1, 0), (x0, y0, 0), (x0, y0, z1), (x0, y1, z1)],
        "x+": [(x1, y0, 0), (x1, y1, 0), (x1, y1, z1), (x1, y0, z1)],
    }
    for side, pts in faces.items():
        if side == "bottom" and not closed:
            continue
        out.append(f'[[surfaces]]\nname = "{name} {side}"\nmaterial = "{material}"\npolygon = {poly(pts)}\n')


def main():
    out = [HEADER]
    room = {
        "floor": ("floor", [(0, 0, 0), (LX, 0, 0), (LX, LY, 0), (0, LY, 0)]),
        "ceiling": ("ceiling", [(0, 0, LZ), (0, LY, LZ), (LX, LY, LZ), (LX, 0, LZ)]),
        "wall y=0": ("wall", [(0, 0, 0), (0, 0, LZ), (LX, 0, LZ), (LX, 0, 0)]),
        "wall y=20": ("wall", [(0, LY, 0), (LX, LY, 0), (LX, LY, LZ), (0, LY, LZ)]),
        "wall x=0": ("wall", [(0, 0, 0), (0, LY, 0), (0, LY, LZ), (0, 0, LZ)]),
        "wall x=30": ("wall", [(LX, 0, 0), (LX, 0, LZ), (LX, LY, LZ), (LX, LY, 0)]),
    }
    out.append("# --- the room: floor, ceiling, four walls (normals into the room) ---\n")
    for name, (material, pts) in room.items():
        out.append(f'[[surfaces]]\nname = "{name}"\nmaterial = "{material}"\npolygon = {poly(pts)}\n')
    out.append("# --- columns, floor to ceiling ---\n")
    for k, (x, y) in enumerate(COLUMNS):
        h = COLUMN / 2
        block(f"column {k + 1}", "column", x - h, y - h, x + h, y + h, LZ, out, closed=True)
    out.append("# --- partitions, 1.8 m high ---\n")
    for k, ((x0, y0), (x1, y1)) in enumerate(PARTITIONS):
        block(f"partition {k + 1}", "partition", x0, y0, x1, y1, PARTITION_HEIGHT, out, closed=True)
    out.append("# --- desks ---\n")
    for j, y in enumerate(DESK_Y):
        for i, x in enumerate(DESK_X):
            block(f"desk {j + 1}-{i + 1}", "desk", x, y, x + DESK[0], y + DESK[1], DESK[2], out)
    out.append("# --- ceiling luminaires: a checkerboard of emitting panels and IES downlights ---\n")
    lums = []
    for j in range(6):
        for i in range(8):
            x, y = 1.875 + 3.75 * i, 5.0 / 3.0 + 10.0 / 3.0 * j
            if (i + j) % 2:
                h = PANEL / 2
                pts = [(x - h, y - h, LZ - 0.01), (x - h, y + h, LZ - 0.01), (x + h, y + h, LZ - 0.01),
                       (x + h, y - h, LZ - 0.01)]
                out.append(f'[[surfaces]]\nname = "panel {j + 1}-{i + 1}"\nmaterial = "panel"\n'
                           f"polygon = {poly(pts)}\n")
            else:
                lums.append(f'[[luminaires]]\nname = "downlight {j + 1}-{i + 1}"\nphotometry = "downlight.ies"\n'
                            f"position = [{x:.4g}, {y:.4g}, {LZ - 0.05:.4g}]\naim = [0, 0, -1]\n")
    out.append("# --- 24 recessed downlights, 2700 lm each (IES LM-63) ---\n")
    out.extend(lums)
    out.append(FOOTER)
    Path(__file__).with_name("scene.toml").write_text("\n".join(out))


HEADER = '''# An open-plan office floor of 30 x 20 x 3 m (metres, z up), written by generate.py: six
# 0.5 m columns, three partitions (1.8 m high), 48 desk blocks (1.6 x 0.8 x 0.74 m) and a
# grid of 8 x 6 ceiling luminaires, 24 IES downlights (downlight.ies, 2700 lm) and 24 emitting
# panels (0.6 x 0.6 m, 7500 lm/m2 = 2700 lm) in a checkerboard. Every polygon is counter-clockwise
# seen from the side it faces; columns and partitions are closed boxes (the work plane leaves
# out the points inside them). At the balanced preset it meshes into about 40k elements; the
# scale benchmark (benchmarks/scale.py) meshes it at up to 1M.

[scene]
name = "Open-plan office floor 30 x 20 m"
length_unit = "m"
up = [0, 0, 1]

[materials.floor]
reflectance = [0.32, 0.30, 0.27]
[materials.wall]
reflectance = 0.6
[materials.ceiling]
reflectance = 0.8
[materials.column]
reflectance = 0.6
[materials.partition]
reflectance = [0.45, 0.5, 0.55]
[materials.desk]
reflectance = [0.55, 0.45, 0.35]
[materials.panel]
reflectance = 0.8
emittance = 7500
'''

FOOTER = '''
[[grids]]
name = "workplane"
height = 0.8
spacing = 0.25
margin = 0.5

[[views]]
name = "floor"
eye = [1.0, 1.0, 1.6]
look_at = [20, 14, 0.8]
fov = 70
resolution = [960, 540]

[solve]
preset = "balanced"
'''

if __name__ == "__main__":
    main()
