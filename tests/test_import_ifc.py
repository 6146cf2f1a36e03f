"""IFC models as surfaces (`radiosity.scene.exchange.ifc`): a room of four walls, two slabs and a
window made with ifcopenshell's API here, its interior area and materials against the model's
own dimensions, the flux identity of its solution, and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("ifcopenshell")

from ifc_files import INSIDE, WINDOW, write_room_ifc  # noqa: E402

from radiosity.errors import InputError  # noqa: E402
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
