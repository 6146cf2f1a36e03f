"""A glazed two-storey house from IFC, whole, at the default preset under an overcast sky: time,
peak memory and each room's daylight factor (issue 21, part 2).

The public model the issue names (ArchiCAD's AC20-FZK-Haus, IFC4) cannot be fetched on this
machine (no network), so the script writes a house after it with ifcopenshell's API: a 12 x 10 m
plan of two storeys (about 105 m2 of rooms on each floor, 210 m2 of floor with the walls' area),
a gable roof at 40 degrees, nine rooms as IfcSpaces (five on the ground floor, three under the
roof), thirteen glazed windows (IfcWindow in an IfcOpeningElement: wall windows, gable windows
and roof lights), a glazed front door, interior doors as unfilled openings and the stair's void
cut through the slab between the storeys. The model is imported whole (no `storey`): every room
gets the work-plane grid of its IfcSpace, and `analyze` reports its daylight factor.

Beside each room's DF the script prints the BRE average daylight factor (Littlefair's formula,
DF = T A_w theta / (A (1 - R^2)), CIBSE LG10): an empirical estimate from the window's area, its
sky angle and the room's mean reflectance, independent of the solver, for a plausibility check
(it is known to be good to about 20-30 % for side-lit rooms and does not model roof lights or
light from the next room through a door).

    python benchmarks/ifc_house.py [--preset balanced] [--transport auto] [--keep DIR]

Prints one table: elements, transport, stage times, wall time, peak memory of the process, and
per room its points, DF mean / min / median and the BRE estimate.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))  # the IFC writers' helpers (tests/ifc_files.py)
from ifc_files import _frame, _placement, new_model  # noqa: E402

#: the inside of the outer walls, metres (the walls 0.2 m thick outside it)
X, Y = 11.6, 9.6
#: the ground floor's height to the slab's underside, and the slab between the storeys
Z0, SLAB = 2.6, 0.3
ZF = Z0 + SLAB                       # the attic's floor
KNEE = ZF + 1.0                      # the top of the knee walls
PITCH = np.radians(40.0)
RIDGE = KNEE + (Y / 2 + 0.2) * np.tan(PITCH)  # the roof's inner face meets at y = Y / 2
GLASS_T = 0.8                        # the windows' style transparency: a pane of that transmittance
COLOURS = {"wall": (0.75, 0.75, 0.72), "slab": (0.45, 0.40, 0.35), "roof": (0.60, 0.55, 0.50),
           "glass": (0.8, 0.9, 0.9)}

#: ground-floor rooms: name, (x0, x1, y0, y1)
GROUND = {"Wohnen": (0.0, 6.5, 0.0, 5.5), "Kochen": (6.6, X, 0.0, 5.5), "Schlafen": (0.0, 4.0, 5.6, Y),
          "Flur": (4.1, 7.0, 5.6, Y), "Bad": (7.1, 9.5, 5.6, Y), "Arbeiten": (9.6, X, 5.6, Y)}
#: attic rooms: name, (x0, x1)
ATTIC = {"Kind": (0.0, 4.0), "Galerie": (4.1, 7.5), "Eltern": (7.6, X)}
#: wall windows: wall, position along it (m from its start), width, sill, head
WINDOWS = [("south", 1.0, 2.0, 0.9, 2.3), ("south", 3.8, 2.0, 0.9, 2.3), ("south", 8.0, 1.6, 0.9, 2.3),
           ("east", 1.5, 1.4, 0.9, 2.3), ("east", 7.0, 1.2, 0.9, 2.3),
           ("north", 1.2, 1.4, 0.9, 2.3), ("north", 7.8, 0.8, 1.5, 2.3), ("north", 10.0, 1.0, 0.9, 2.3),
           ("west", 1.8, 1.4, 0.9, 2.3), ("west", 6.8, 1.4, 0.9, 2.3)]
#: gable windows (west and east, y0, y1, z0, z1) and roof lights in the south pitch (x0, x1 along
#: the eave; s0, s1 up the slope from the eave line)
GABLE_WINDOWS = [("west", 3.8, 5.8, ZF + 0.9, ZF + 2.2), ("east", 3.8, 5.8, ZF + 0.9, ZF + 2.2)]
ROOF_LIGHTS = [(1.4, 2.5, 1.4, 2.6), (5.2, 6.3, 1.4, 2.6), (9.0, 10.1, 1.4, 2.6)]
#: the stair's void through the slab between the storeys (x0, x1, y0, y1), in the hall
STAIR_VOID = (4.3, 6.8, 7.0, 9.4)


def write_house(path: Path) -> Path:
    """Write the house (module doc) as IFC4; returns the path."""
    from ifcopenshell.api import run

    f, body, bldg = new_model("House after AC20-FZK-Haus", "House")
    storeys = {}
    for name, z in (("Erdgeschoss", 0.0), ("Dachgeschoss", ZF)):
        st = run("root.create_entity", f, ifc_class="IfcBuildingStorey", name=name)
        st.Elevation = z
        run("geometry.edit_object_placement", f, product=st, matrix=_placement(0, 0, z))
        run("aggregate.assign_object", f, relating_object=bldg, products=[st])
        storeys[name] = st
    styles = {}

    def styled(rep, kind):
        if kind not in styles:
            style = run("style.add_style", f, name=f"style-{kind}")
            run("style.add_surface_style", f, style=style, ifc_class="IfcSurfaceStyleShading", attributes={
                "SurfaceColour": {"Name": None, "Red": COLOURS[kind][0], "Green": COLOURS[kind][1],
                                  "Blue": COLOURS[kind][2]},
                "Transparency": GLASS_T if kind == "glass" else 0.0})
            styles[kind] = style
        run("style.assign_representation_styles", f, shape_representation=rep, styles=[styles[kind]])

    def product(cls, name, rep, matrix, storey=None, **attrs):
        p = run("root.create_entity", f, ifc_class=cls, name=name, **attrs)
        run("geometry.assign_representation", f, product=p, representation=rep)
        run("geometry.edit_object_placement", f, product=p, matrix=matrix)
        if storey is not None:
            run("spatial.assign_container", f, relating_structure=storeys[storey], products=[p])
        return p

    def box_wall(name, x, y, z, rot, length, height, thickness, storey):
        rep = run("geometry.add_wall_representation", f, context=body, length=length, height=height,
                  thickness=thickness)
        styled(rep, "wall")
        return product("IfcWall", name, rep, _placement(x, y, z, rot), storey)

    def prism(polyline, depth, kind):
        rep = run("geometry.add_slab_representation", f, context=body, depth=depth, polyline=polyline)
        if kind:
            styled(rep, kind)
        return rep

    def opening_in(host, name, rep, matrix, filling=None):
        op = run("root.create_entity", f, ifc_class="IfcOpeningElement", name=name)
        run("geometry.assign_representation", f, product=op, representation=rep)
        run("geometry.edit_object_placement", f, product=op, matrix=matrix)
        run("feature.add_feature", f, feature=op, element=host)
        if filling is not None:
            run("feature.add_filling", f, opening=op, element=filling)

    def window_in(host, name, width, height, cut, pane, storey, cls="IfcWindow"):
        """An opening through the host (rep 0.4 m thick at ``cut``) filled by a 1 cm pane at ``pane``."""
        glass = run("geometry.add_wall_representation", f, context=body, length=width, height=height,
                    thickness=0.01)
        styled(glass, "glass")
        filling = product(cls, name, glass, pane, storey)
        hole = run("geometry.add_wall_representation", f, context=body, length=width, height=height,
                   thickness=0.4)
        opening_in(host, name + " Oeffnung", hole, cut, filling)

    def door_in(host, name, width, cut):
        hole = run("geometry.add_wall_representation", f, context=body, length=width, height=2.0, thickness=0.3)
        opening_in(host, name, hole, cut)

    # ground floor: outer walls to the slab's underside
    outer = {"south": box_wall("EG Sued", -0.2, -0.2, 0, 0, X + 0.4, Z0, 0.2, "Erdgeschoss"),
             "north": box_wall("EG Nord", -0.2, Y, 0, 0, X + 0.4, Z0, 0.2, "Erdgeschoss"),
             "west": box_wall("EG West", 0.0, 0.0, 0, 90, Y, Z0, 0.2, "Erdgeschoss"),
             "east": box_wall("EG Ost", X + 0.2, 0.0, 0, 90, Y, Z0, 0.2, "Erdgeschoss")}
    for i, (side, at, w, z0, z1) in enumerate(WINDOWS):
        h = z1 - z0
        if side == "south":
            cut, pane = _placement(at - 0.2, -0.3, z0), _placement(at - 0.2, -0.105, z0)
        elif side == "north":
            cut, pane = _placement(at - 0.2, Y - 0.1, z0), _placement(at - 0.2, Y + 0.095, z0)
        elif side == "west":
            cut, pane = _placement(0.1, at, z0, 90), _placement(-0.095, at, z0, 90)
        else:
            cut, pane = _placement(X + 0.3, at, z0, 90), _placement(X + 0.105, at, z0, 90)
        window_in(outer[side], f"EG Fenster {i + 1}", w, h, cut, pane, "Erdgeschoss")
    # the glazed front door in the hall's north wall
    window_in(outer["north"], "Haustuer", 1.0, 2.1, _placement(5.0, Y - 0.1, 0.0), _placement(5.0, Y + 0.095, 0.0),
              "Erdgeschoss", cls="IfcDoor")
    # interior walls (0.1 m) and their doors (openings, no leaf)
    hall_wall = box_wall("EG Innenwand Flur", 0.0, 5.5, 0, 0, X, Z0, 0.1, "Erdgeschoss")
    for name, x0 in (("Tuer Wohnen", 5.0), ("Tuer Schlafen", 2.0), ("Tuer Bad", 7.8), ("Tuer Arbeiten", 10.2)):
        door_in(hall_wall, name, 0.9, _placement(x0, 5.4, 0.0))
    kitchen_wall = box_wall("EG Innenwand Kochen", 6.6, 0.0, 0, 90, 5.5, Z0, 0.1, "Erdgeschoss")
    door_in(kitchen_wall, "Tuer Kochen", 1.0, _placement(6.75, 3.0, 0.0, 90))
    for x in (4.0, 7.0, 9.5):
        box_wall(f"EG Innenwand x{x:g}", x + 0.1, 5.6, 0, 90, Y - 5.6, Z0, 0.1, "Erdgeschoss")
    outline = [(-0.2, -0.2), (X + 0.2, -0.2), (X + 0.2, Y + 0.2), (-0.2, Y + 0.2)]
    product("IfcSlab", "EG Bodenplatte", prism(outline, SLAB, "slab"), _placement(0, 0, -SLAB), "Erdgeschoss",
            predefined_type="FLOOR")
    # the slab between the storeys, filed under the upper one as AC20-FZK-Haus does, and the stair's void
    ceiling = product("IfcSlab", "DG Decke", prism(outline, SLAB, "slab"), _placement(0, 0, Z0), "Dachgeschoss",
                      predefined_type="FLOOR")
    x0, x1, y0, y1 = STAIR_VOID
    opening_in(ceiling, "Treppenauge", prism([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], SLAB + 0.4, None),
               _placement(0, 0, Z0 - 0.2))
    for name, (x0, x1, y0, y1) in GROUND.items():
        space = product("IfcSpace", name, prism([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], Z0, None),
                        _placement(0, 0, 0))
        run("aggregate.assign_object", f, relating_object=storeys["Erdgeschoss"], products=[space])

    # attic: knee walls, gables (pentagons in the y-z plane, 0.2 m along x), partitions, the roof
    for name, y in (("DG Kniestock Sued", -0.2), ("DG Kniestock Nord", Y)):
        box_wall(name, -0.2, y, ZF, 0, X + 0.4, KNEE - ZF, 0.2, "Dachgeschoss")
    gable = [(-0.2, ZF), (Y + 0.2, ZF), (Y + 0.2, KNEE), (Y / 2, RIDGE), (-0.2, KNEE)]
    gables = {side: product("IfcWall", f"DG Giebel {side}", prism(gable, 0.2, "wall"),
                            _frame((x, 0, 0), (0, 1, 0), (0, 0, 1)), "Dachgeschoss")
              for side, x in (("west", -0.2), ("east", X))}
    for i, (side, ya, yb, za, zb) in enumerate(GABLE_WINDOWS):
        rect = [(ya, za), (yb, za), (yb, zb), (ya, zb)]
        glass = prism(rect, 0.01, "glass")
        px, cx = (-0.105, -0.3) if side == "west" else (X + 0.095, X - 0.1)
        pane = product("IfcWindow", f"DG Giebelfenster {i + 1}", glass, _frame((px, 0, 0), (0, 1, 0), (0, 0, 1)),
                       "Dachgeschoss")
        opening_in(gables[side], f"DG Giebeloeffnung {i + 1}", prism(rect, 0.4, None),
                   _frame((cx, 0, 0), (0, 1, 0), (0, 0, 1)), pane)
    inner_knee = KNEE + 0.2 * np.tan(PITCH)  # the roof's inner face over the knee walls' inner face
    partition = [(0, ZF), (Y, ZF), (Y, inner_knee), (Y / 2, RIDGE), (0, inner_knee)]
    for x in (ATTIC["Kind"][1], ATTIC["Galerie"][1]):
        wall = product("IfcWall", f"DG Innenwand x{x:g}", prism(partition, 0.1, "wall"),
                       _frame((x, 0, 0), (0, 1, 0), (0, 0, 1)), "Dachgeschoss")
        opening_in(wall, f"DG Tuer x{x:g}", prism([(4.4, ZF), (5.3, ZF), (5.3, ZF + 2.0), (4.4, ZF + 2.0)], 0.3, None),
                   _frame((x - 0.1, 0, 0), (0, 1, 0), (0, 0, 1)))
    roof = run("root.create_entity", f, ifc_class="IfcRoof", name="Dach", predefined_type="GABLE_ROOF")
    run("spatial.assign_container", f, relating_structure=storeys["Dachgeschoss"], products=[roof])
    c, s = np.cos(PITCH), np.sin(PITCH)
    slope = (Y / 2 + 0.2) / c          # eave line to ridge along the inner face
    south = _frame((0, -0.2, KNEE), (1, 0, 0), (0, c, s))
    north = _frame((0, Y + 0.2, KNEE), (-1, 0, 0), (0, -c, s))
    parts = [product("IfcSlab", "Dach Sued", prism([(-0.4, -0.3), (X + 0.4, -0.3), (X + 0.4, slope), (-0.4, slope)],
                                                   0.2, "roof"), south, predefined_type="ROOF"),
             product("IfcSlab", "Dach Nord", prism([(-X - 0.4, -0.3), (0.4, -0.3), (0.4, slope), (-X - 0.4, slope)],
                                                   0.2, "roof"), north, predefined_type="ROOF")]
    run("aggregate.assign_object", f, relating_object=roof, products=parts)
    for i, (xa, xb, sa, sb) in enumerate(ROOF_LIGHTS):
        rect = [(xa, sa), (xb, sa), (xb, sb), (xa, sb)]
        lifted, mid = south.copy(), south.copy()
        lifted[:3, 3] -= 0.2 * south[:3, 2]
        mid[:3, 3] += 0.095 * south[:3, 2]
        pane = product("IfcWindow", f"Dachflaechenfenster {i + 1}", prism(rect, 0.01, "glass"), mid, "Dachgeschoss")
        opening_in(parts[0], f"Dachoeffnung {i + 1}", prism(rect, 0.6, None), lifted, pane)
    attic = [(0, ZF), (Y, ZF), (Y, inner_knee), (Y / 2, RIDGE), (0, inner_knee)]
    for name, (x0, x1) in ATTIC.items():
        space = product("IfcSpace", name, prism(attic, x1 - x0, None), _frame((x0, 0, 0), (0, 1, 0), (0, 0, 1)))
        run("aggregate.assign_object", f, relating_object=storeys["Dachgeschoss"], products=[space])
    f.write(str(path))
    return path


def bre_daylight_factor(room: str, rho_mean: float = 0.55) -> float | None:
    """The BRE average daylight factor (%) of a side-lit ground-floor room from its wall windows:
    DF = T A_w theta / (A (1 - R^2)), T the pane's diffuse transmittance (the normal one x 0.91),
    theta 90 degrees (no obstruction: the vertical sky angle, degrees), A all the room's
    surfaces, R their area-weighted mean reflectance. None where it has no wall window."""
    if room not in GROUND:
        return None
    x0, x1, y0, y1 = GROUND[room]
    glass = 0.0
    for side, at, w, z0, z1 in WINDOWS:
        lo, hi = (x0, x1) if side in ("south", "north") else (y0, y1)
        on = {"south": y0 == 0.0, "north": y1 == Y, "west": x0 == 0.0, "east": x1 == X}[side]
        if on and lo <= at - 0.2 and at - 0.2 + w <= hi + 1e-9:
            glass += w * (z1 - z0)
    if glass == 0.0:
        return None
    area = 2 * (x1 - x0) * (y1 - y0) + 2 * ((x1 - x0) + (y1 - y0)) * Z0
    t = 0.83 * 0.91
    return t * glass * 90.0 / (area * (1 - rho_mean ** 2))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--preset", default=None, help="the scene's preset (default: the tool's default)")
    ap.add_argument("--transport", default=None, help="auto | matrix | hierarchical (default: the scene's)")
    ap.add_argument("--keep", type=Path, default=None, help="write the model and outputs here")
    args = ap.parse_args(argv)
    work = args.keep or Path(tempfile.mkdtemp(prefix="ifc-house-"))
    work.mkdir(parents=True, exist_ok=True)
    write_house(work / "house.ifc")
    preset = f'[solve]\npreset = "{args.preset}"\n' if args.preset else ""
    (work / "house.toml").write_text('[[surfaces]]\nifc = "house.ifc"\n\n'
                                     '[sky]\nmodel = "overcast"\nhorizontal_illuminance = 10000\n\n' + preset)
    cmd = [sys.executable, "-c", "from cli.main import main; raise SystemExit(main())", "analyze", str(work / "house.toml"), "-o", str(work / "out"),
           "--no-cache", "--no-stills"]
    if args.transport:
        cmd += ["--transport", args.transport]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 2**20
    if done.returncode != 0:
        print(done.stderr.strip().splitlines()[-1] if done.stderr.strip() else "failed", file=sys.stderr)
        return done.returncode
    summary = json.loads((work / "out" / "summary.json").read_text())
    report = json.loads((work / "out" / "report.json").read_text())
    stages = summary.get("timings", {})
    transport = summary.get("transport", {})
    print(f"house: {sum(1 for _ in open(work / 'house.ifc'))} IFC lines; preset {summary['settings'].get('preset')};"
          f" elements {summary['counts']['elements']}; transport {transport.get('method', 'matrix')}"
          f" ({transport.get('links_per_element', '-')} links per element)")
    print(f"wall {wall:.1f} s, peak memory {peak:.2f} GB; stages: " +
          ", ".join(f"{k} {v:.1f} s" for k, v in stages.items() if isinstance(v, (int, float))))
    if summary.get("warnings"):
        print("warnings:", "; ".join(summary["warnings"]))
    print()
    print("| room | points | DF mean % | DF min % | DF median % | BRE average DF % |")
    print("|---|---|---|---|---|---|")
    for name, g in report["grids"].items():
        bre = bre_daylight_factor(name)
        print(f"| {name} | {g['points']} | {g.get('DF_avg', float('nan')):.2f} | {g.get('DF_min', float('nan')):.2f} |"
              f" {g.get('DF_median', float('nan')):.2f} | {'-' if bre is None else f'{bre:.2f}'} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
