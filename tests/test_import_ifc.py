"""IFC models as surfaces (`radiosity.scene.exchange.ifc`): a room of four walls, two slabs and a
window made with ifcopenshell's API here, its interior area and materials against the model's
own dimensions, the flux identity of its solution, and bad input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip("ifcopenshell")

from ifc_files import INSIDE, WINDOW, write_room_ifc  # noqa: E402

from radiosity.scene.errors import InputError  # noqa: E402
from radiosity.scene.load import load_scene  # noqa: E402
from raytrace.optics.colour import LUMINOUS  # noqa: E402

LUM = '[[luminaires]]\nposition = [2.5, 2.0, 2.5]\nintensity = 300\n'


def _scene(tmp_path, entry="", extra="", **ifc_kw):
    write_room_ifc(tmp_path / "room.ifc", **ifc_kw)
    (tmp_path / "scene.toml").write_text('[materials.screed]\nreflectance = 0.3\n[materials.paint]\nreflectance = 0.8\n'
                                         f'[[surfaces]]\nifc = "room.ifc"\n{entry}\n{LUM}{extra}')
    return load_scene(tmp_path / "scene.toml")


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    from radiosity.pipeline import solve_scene

    tmp = tmp_path_factory.mktemp("ifc")
    scene = _scene(tmp, 'materials = { Screed = "screed" }',
                   '[solve]\npreset = "draft"\nmax_patch_area = 0.16\nmax_element_area = 0.16\n')
    return scene, solve_scene(scene, use_cache=False)


def test_interior_area_is_the_rooms(solved):
    """The visible faces on the room's inner boundary, facing in, add up to the inside of a
    5 x 4 x 3 m box less the window opening (within 1 %); the pane fills the opening once."""
    scene, sol = solved
    X, Y, Z = INSIDE
    c, n, a = sol.centroid, sol.normal, sol.area
    vis = ~sol.hidden
    eps = 1e-6
    inside = np.all((c > -eps) & (c < np.array(INSIDE) + eps), axis=1)
    centre = np.array(INSIDE) / 2
    facing_in = np.einsum("ij,ij->i", n, centre - c) > 0
    boundary = (np.isclose(c[:, 2], 0) | np.isclose(c[:, 2], Z) | np.isclose(c[:, 0], 0) | np.isclose(c[:, 0], X)
                | np.isclose(c[:, 1], 0) | np.isclose(c[:, 1], Y))
    interior = float(a[vis & inside & facing_in & boundary].sum())
    x0, x1, z0, z1 = WINDOW
    expected = 2 * X * Y + 2 * X * Z + 2 * Y * Z - (x1 - x0) * (z1 - z0)
    assert interior == pytest.approx(expected, rel=0.01)
    pane = np.array([scene.materials[int(i)].transmittance[0] > 0 for i in sol.material_id])
    assert float(a[pane].sum()) == pytest.approx((x1 - x0) * (z1 - z0), rel=1e-6)


def test_materials_from_styles_and_the_table(solved):
    scene, _ = solved
    m = {x.name: x for x in scene.materials}
    wall = [x for x in scene.materials if x.name.startswith("IfcWall")]
    assert len(wall) == 1
    assert wall[0].reflectance[0] == pytest.approx(np.array([0.6, 0.5, 0.4]) @ LUMINOUS)
    glass = [x for x in scene.materials if x.name.startswith("IfcWindow")]
    assert glass[0].transmittance[0] == pytest.approx(0.8) and glass[0].ior == pytest.approx(1.5)
    assert "screed" in m and not any(x.name.startswith("IfcSlab") for x in scene.materials)


def test_the_table_takes_name_then_material_then_class(tmp_path):
    scene = _scene(tmp_path, 'materials = { IfcWall = "paint", South = "screed", Concrete = "screed" }')
    s = scene.surfaces[0]
    names = {scene.materials[int(i)].name for i in s.material_ids}
    # all walls are Concrete: the material name beats the class; the name beats both
    assert "paint" not in names and "screed" in names
    scene = _scene(tmp_path, 'materials = { IfcWall = "paint" }')
    names = {scene.materials[int(i)].name for i in scene.surfaces[0].material_ids}
    assert "paint" in names and not any(n.startswith("IfcWall") for n in names)


def test_flux_identity(solved):
    """Absorbed + escaped through the window = emitted, within 1 %."""
    _, sol = solved
    e = sol.summary["energy"]
    assert abs(e["absorbed_lm"] + e.get("escaped_lm", 0.0) - e["emitted_lm"]) < 0.01 * e["emitted_lm"]
    assert e["escaped_lm"] > 0  # the pane lets light out


def test_a_space_gives_a_workplane_grid(tmp_path):
    scene = _scene(tmp_path)
    assert [g.name for g in scene.grids] == ["Office 1"]
    g = scene.grids[0]
    X, Y, _ = INSIDE
    assert g.origin[2] == pytest.approx(0.8)
    np.testing.assert_allclose([np.linalg.norm(g.u), np.linalg.norm(g.v)], [X - 1, Y - 1])
    assert g.spacing == pytest.approx(0.2 * 5 ** math.log10(X - 1))  # EN 12464-1
    scene = _scene(tmp_path, extra='[[grids]]\nname = "mine"\nheight = 0.8\nspacing = 0.5\n')
    assert [g.name for g in scene.grids] == ["mine"]


def test_storey_and_space_filters(tmp_path):
    full = _scene(tmp_path)
    n = len(full.surfaces[0].polygons)
    assert len(_scene(tmp_path, 'storey = "Ground floor"').surfaces[0].polygons) == n
    assert len(_scene(tmp_path, 'space = "Office 1"').surfaces[0].polygons) == n
    with pytest.raises(InputError, match="no IfcBuildingStorey named 'Attic'.*Ground floor"):
        _scene(tmp_path, 'storey = "Attic"')
    with pytest.raises(InputError, match="no IfcSpace named 'Lab'"):
        _scene(tmp_path, 'space = "Lab"')


def test_a_corrupt_ifc_is_a_one_line_error(tmp_path):
    from conftest import run_cli

    (tmp_path / "room.ifc").write_text("ISO-10303-21;\nHEADER;\nthis is not IFC\n")
    (tmp_path / "scene.toml").write_text(f'[[surfaces]]\nifc = "room.ifc"\n{LUM}')
    done = run_cli("solve", tmp_path / "scene.toml", "-o", tmp_path / "out")
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "room.ifc" in lines[0]


# ---------------------------------------------------------------------------------------------
# A storey comes with what bounds it (the two-storey house of ifc_files.write_house_ifc)

from ifc_files import HOUSE_INSIDE, HOUSE_SLAB, HOUSE_WINDOW, write_house_ifc  # noqa: E402

OVERCAST = '[sky]\nmodel = "overcast"\nhorizontal_illuminance = 10000\n'


def _house(tmp_path, entry, extra="", name="house.ifc", **house_kw):
    write_house_ifc(tmp_path / name, **house_kw)
    path = tmp_path / f"{name}.toml"
    path.write_text(f'[materials.black]\nreflectance = 0\n[[surfaces]]\nifc = "{name}"\n{entry}\n{OVERCAST}{extra}'
                    '[solve]\npreset = "draft"\n')
    return path


def _ceiling_cover(scene, z, lo, hi, n=9):
    """Share of an n x n lattice over the footprint lo..hi (x, y) that a downward-facing polygon
    in the plane z covers (the ceiling seen from the room)."""
    from radiosity.scene.geometry import inside_polygon, polygon_normal_area

    xs = np.linspace(lo[0], hi[0], n + 2)[1:-1]
    ys = np.linspace(lo[1], hi[1], n + 2)[1:-1]
    pts = np.array([[x, y] for x in xs for y in ys])
    covered = np.zeros(len(pts), bool)
    for s in scene.surfaces:
        for poly in s.polygons:
            poly = np.asarray(poly)
            normal, _ = polygon_normal_area(poly)
            if normal[2] < -0.99 and np.allclose(poly[:, 2], z, atol=1e-6):
                covered |= inside_polygon(pts, poly[:, :2])
    return covered.mean()


def test_a_storey_brings_the_slab_filed_under_the_storey_above(tmp_path):
    """`storey = "Erdgeschoss"`: the slab between the storeys (filed under "Dachgeschoss") closes
    the room from above, as `space = "Wohnen"` does; the attic's walls and roof stay out; the
    grids are the storey's spaces only."""
    X, Y, Z = HOUSE_INSIDE
    by_storey = load_scene(_house(tmp_path, 'storey = "Erdgeschoss"'))
    by_space = load_scene(_house(tmp_path, 'space = "Wohnen"'))
    for scene in (by_storey, by_space):
        assert _ceiling_cover(scene, HOUSE_SLAB[0], (0, 0), (X, Y)) == 1.0
        top = max(float(np.max(np.asarray(p)[:, 2])) for s in scene.surfaces for p in s.polygons)
        assert top == pytest.approx(HOUSE_SLAB[1])  # nothing of the attic above the slab
        assert scene.warnings == ()
    assert [g.name for g in by_storey.grids] == ["Wohnen"]
    whole = load_scene(_house(tmp_path, ""))
    assert [g.name for g in whole.grids] == ["Wohnen", "Dachraum"]


def test_a_storey_under_the_overcast_sky_has_the_daylight_its_window_admits(tmp_path):
    """The ground floor imported by storey, its window an unglazed opening (1.5 x 1.2 m, sill
    1.0 m, in a 0.2 m wall), every surface black, under the CIE overcast sky of 10 klx: the work
    plane's daylight factor is the sky component through the opening alone, the integral of
    L(Z) cos over the directions that pass both faces of the wall's opening (midpoint rule on a
    400 x 400 lattice of the inner face; L = L_z (1 + 2 cos Z) / 3, E_h = 7 pi L_z / 9). Before,
    the slab was left out and the room read 62 % (4,750-7,280 lx), the attic's grid 10,000 lx.
    Mean within 3 % (measured 0.3 %), median point within 5 % (2 %), every point within 30 %
    (18 %: the hemisphere rays' noise through a small opening, issue 19 item 4)."""
    import csv

    from conftest import run_cli

    scene = _house(tmp_path, 'storey = "Erdgeschoss"\nmaterials = { IfcWall = "black", IfcSlab = "black" }',
                   ground_window="opening")
    done = run_cli("analyze", scene, "-o", tmp_path / "out")
    assert done.returncode == 0, done.stderr
    assert "warning" not in done.stderr
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert list(report["grids"]) == ["Wohnen"]
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["warnings"] == []
    with (tmp_path / "out" / "grids" / "Wohnen.csv").open() as f:
        rows = list(csv.DictReader(f))
    pts = np.array([[float(r[k]) for k in "xyz"] for r in rows])
    df = np.array([float(r["daylight_factor"]) for r in rows])
    x0, x1, z0, z1 = HOUSE_WINDOW
    n = 400
    u = (np.arange(n) + 0.5) / n
    gx, gz = np.meshgrid(x0 + (x1 - x0) * u, z0 + (z1 - z0) * u, indexing="ij")
    inner = np.stack([gx.ravel(), np.zeros(gx.size), gz.ravel()], axis=1)  # the wall's inner face y = 0

    def sky_component(p):
        d = inner - p
        r = np.linalg.norm(d, axis=1)
        w = d / r[:, None]
        out = p + d * ((-0.2 - p[1]) / d[:, 1])[:, None]  # through the outer face y = -0.2
        ok = (out[:, 0] >= x0) & (out[:, 0] <= x1) & (out[:, 2] >= z0) & (out[:, 2] <= z1)
        e = np.sum(ok * (1 + 2 * w[:, 2]) / 3 * w[:, 2] * np.abs(w[:, 1]) / r**2) * (x1 - x0) * (z1 - z0) / n**2
        return 100 * e / (7 * math.pi / 9)

    ref = np.array([sky_component(p) for p in pts])
    assert df.max() < 20  # far below the unobstructed sky's 100 %
    assert df.mean() == pytest.approx(ref.mean(), rel=0.03)
    err = np.abs(df / ref - 1)
    assert np.median(err) < 0.05
    assert err.max() < 0.30


def test_a_windowless_storey_is_dark_with_a_wall_filed_upstairs(tmp_path):
    """No window, the slab above filed under the upper storey and the north wall too: the storey
    imported alone is closed, so the sky gives 0 lx on its work plane (under 1 lx of 10 klx);
    before, the open top read thousands of lux."""
    from radiosity.pipeline import analyze_scene

    scene = load_scene(_house(tmp_path, 'storey = "Erdgeschoss"', ground_window=None,
                              north_wall_storey="Dachgeschoss"))
    assert scene.warnings == ()
    report = analyze_scene(scene, tmp_path / "out", use_cache=False)
    st = report["grids"]["Wohnen"]
    assert st["points"] > 20 and st["E_max"] < 1.0


def test_a_room_open_to_the_sky_is_named(tmp_path):
    """A slot in the attic's roof that no opening element declares: `storey = "Dachgeschoss"`
    warns naming the space, on stderr and in summary.json; a declared opening (unfilled, or a
    skylight) does not; a model without the slab between the storeys warns for the ground floor."""
    from conftest import run_cli

    scene = _house(tmp_path, 'storey = "Dachgeschoss"', roof="hole")
    done = run_cli("solve", scene, "-o", tmp_path / "out")
    assert done.returncode == 0, done.stderr
    lines = [l for l in done.stderr.splitlines() if l.startswith("warning:")]
    assert len(lines) == 1 and "IfcSpace 'Dachraum'" in lines[0] and "open to the sky" in lines[0]
    assert "house.ifc" in lines[0]
    warnings = json.loads((tmp_path / "out" / "summary.json").read_text())["warnings"]
    assert len(warnings) == 1 and "Dachraum" in warnings[0]
    for roof in ("opening", "skylight", "closed"):
        assert load_scene(_house(tmp_path, 'storey = "Dachgeschoss"', roof=roof)).warnings == ()
    open_top = load_scene(_house(tmp_path, 'storey = "Erdgeschoss"', between_slab=False))
    assert len(open_top.warnings) == 1 and "IfcSpace 'Wohnen'" in open_top.warnings[0]
    # a space the model says is outdoors is not warned about
    import ifcopenshell

    model = ifcopenshell.open(str(tmp_path / "house.ifc"))
    for sp in model.by_type("IfcSpace"):
        sp.PredefinedType = "EXTERNAL"
    model.write(str(tmp_path / "house.ifc"))
    assert load_scene(tmp_path / "house.ifc.toml").warnings == ()
