"""Sensor grids through solids: points strictly inside a solid or on its faces are dropped
(and counted in report.json ``dropped_points``), whatever the solid's make-up and wherever its
faces meet other surfaces; points just outside are kept.

The reference is the geometry itself: a lattice point (0.125 + 0.25 k m, k = 0..15, in a 4 x 4 m
room) is inside a column [x0, x1] x [y0, y1] when x0 < x < x1 and y0 < y < y1, on it when it
lies on the boundary of that rectangle, and each case is counted here from the coordinates.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from radiosity.pipeline import scene_settings, solve_scene
from radiosity.results.grids import evaluate_grids, write_report
from radiosity.scene.load import load_scene

LATTICE = 0.125 + 0.25 * np.arange(16)
RECT = "[[grids]]\nname = \"g\"\norigin = [0, 0, 0.8]\nu = [4, 0, 0]\nv = [0, 4, 0]\nspacing = 0.25"
HEIGHT = "[[grids]]\nname = \"g\"\nheight = 0.8\nspacing = 0.25\nmargin = 0.0"


def _scene(tmp_path, column: str, grid: str, *, name="scene.toml"):
    text = "\n".join([
        "[scene]", 'name = "column"', "[materials.wall]", "reflectance = 0.5",
        "[[surfaces]]", 'name = "room"', "box = { min = [0, 0, 0], max = [4, 4, 3] }", 'material = "wall"',
        column,
        "[[luminaires]]", 'name = "bulb"', "position = [0.9, 1.1, 2.5]", "intensity = 1000",
        grid, "[solve]", 'preset = "draft"', 'backend = "raycast"'])
    path = tmp_path / name
    path.write_text(text + "\n")
    return load_scene(path)


def _box(lo, hi):
    return "\n".join(["[[surfaces]]", 'name = "column"', f"box = {{ min = {lo}, max = {hi} }}",
                      'facing = "outward"', 'material = "wall"'])


def _counts(x0, x1, y0, y1):
    """(strictly inside, on the boundary) lattice points of the footprint [x0, x1] x [y0, y1]."""
    x, y = np.meshgrid(LATTICE, LATTICE, indexing="ij")
    closed = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
    strict = (x > x0) & (x < x1) & (y > y0) & (y < y1)
    return int(strict.sum()), int((closed & ~strict).sum())


def _grid(scene, tmp_path=None):
    sol = solve_scene(scene, scene_settings(scene), use_cache=False, workers=1)
    (g,) = evaluate_grids(scene, sol, n_rays=64)
    return sol, g


@pytest.mark.parametrize("grid", [RECT, HEIGHT], ids=["rectangle", "height"])
def test_the_issues_column_drops_its_four_points(tmp_path, grid):
    """The issue's case: a 0.4 x 0.4 m column (a box facing outward, floor to ceiling, so its top
    is flush with the ceiling and its bottom with the floor) in the middle of a 4 x 4 m room,
    a grid at 0.8 m, 0.25 m apart: the 4 lattice points inside it are all dropped (one was),
    counted in report.json, and every kept point is lit (E_min was 0 lx, U0 0.00)."""
    scene = _scene(tmp_path, _box([1.8, 1.8, 0], [2.2, 2.2, 3]), grid)
    sol, g = _grid(scene)
    inside, on = _counts(1.8, 2.2, 1.8, 2.2)
    assert (inside, on) == (4, 0)
    assert g.shape == (16, 16) and g.dropped == 4 and len(g.points) == 252
    assert not np.any((np.abs(g.points[:, 0] - 2) < 0.2) & (np.abs(g.points[:, 1] - 2) < 0.2))
    st = g.stats()
    assert st["E_min"] > 0 and st["U0"] > 0.05, st
    report = write_report(tmp_path / "out", scene, sol, [g])
    disk = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["grids"]["g"]["dropped_points"] == disk["grids"]["g"]["dropped_points"] == 4
    assert disk["grids"]["g"]["points"] == 252


@pytest.mark.parametrize("grid", [RECT, HEIGHT], ids=["rectangle", "height"])
@pytest.mark.parametrize("grow", [0.0, 1e-3, -1e-3], ids=["on-faces", "grown-1mm", "shrunk-1mm"])
def test_points_inside_on_faces_on_edges_and_just_outside(tmp_path, grid, grow):
    """A column whose faces pass through lattice points ([1.875, 2.375] m: 1 point strictly
    inside, 4 on its faces, 4 on its vertical edges), the same grown by 1 mm (all 9 inside)
    and shrunk by 1 mm (1 inside, the 8 others 1 mm outside): the points inside and on the
    faces and edges are dropped, those 1 mm outside kept."""
    lo, hi = 1.875 - grow, 2.375 + grow
    scene = _scene(tmp_path, _box([lo, lo, 0], [hi, hi, 3]), grid)
    _, g = _grid(scene)
    inside, on = _counts(lo, hi, lo, hi)
    assert (inside, on) == {0.0: (1, 8), 1e-3: (9, 0), -1e-3: (1, 0)}[grow]
    assert g.dropped == inside + on
    x, y = g.points[:, 0], g.points[:, 1]
    assert not np.any((x >= lo) & (x <= hi) & (y >= lo) & (y <= hi))
    if grow < 0:  # the 8 points 1 mm outside the faces are kept
        ring = (np.abs(x - 2.125) < 0.3) & (np.abs(y - 2.125) < 0.3)
        assert ring.sum() == 8


def test_a_column_of_loose_polygons_open_at_the_bottom(tmp_path):
    """The same column built of five [[surfaces]] polygons (four sides and a top 0.5 m under
    the ceiling, no bottom: it stands on the floor), so no single surface entry is a closed
    solid and its open side is closed by the floor: the 4 points inside are still dropped."""
    x0, x1 = 1.8, 2.2
    h = 2.5
    sides = {
        "s1": [[x0, x0, 0], [x1, x0, 0], [x1, x0, h], [x0, x0, h]],
        "s2": [[x1, x0, 0], [x1, x1, 0], [x1, x1, h], [x1, x0, h]],
        "s3": [[x1, x1, 0], [x0, x1, 0], [x0, x1, h], [x1, x1, h]],
        "s4": [[x0, x1, 0], [x0, x0, 0], [x0, x0, h], [x0, x1, h]],
        "top": [[x0, x0, h], [x1, x0, h], [x1, x1, h], [x0, x1, h]],
    }
    column = "\n".join("\n".join(["[[surfaces]]", f'name = "{k}"', 'material = "wall"', f"polygon = {p}"])
                       for k, p in sides.items())
    scene = _scene(tmp_path, column, RECT)
    _, g = _grid(scene)
    assert g.dropped == 4 and len(g.points) == 252


def test_room_and_column_in_one_mesh_file(tmp_path):
    """The room (normals in) and the column (normals out) in one OBJ: the entry's winding number
    is 0 inside the column (-1 + 1), but each closed piece is taken on its own, so the 4 points
    inside the column are dropped and the room's are kept."""
    v, f = [], []

    def box(lo, hi, inward):
        from radiosity.scene.geometry import box_polygons

        for q in box_polygons(np.array(lo, float), np.array(hi, float), inward=inward):
            f.append([len(v) + i + 1 for i in range(4)])
            v.extend(q.tolist())

    box([0, 0, 0], [4, 4, 3], True)
    box([1.8, 1.8, 0], [2.2, 2.2, 3], False)
    obj = "\n".join([f"v {a} {b} {c}" for a, b, c in v] + ["f " + " ".join(map(str, q)) for q in f])
    (tmp_path / "room.obj").write_text(obj + "\n")
    text = "\n".join(["[scene]", 'name = "one mesh"', "[materials.wall]", "reflectance = 0.5",
                      "[[surfaces]]", 'mesh = "room.obj"', 'material = "wall"',
                      "[[luminaires]]", 'name = "bulb"', "position = [0.9, 1.1, 2.5]", "intensity = 1000",
                      RECT, "[solve]", 'preset = "draft"', 'backend = "raycast"'])
    (tmp_path / "scene.toml").write_text(text + "\n")
    _, g = _grid(load_scene(tmp_path / "scene.toml"))
    assert g.dropped == 4 and len(g.points) == 252
    assert g.stats()["E_min"] > 0


def test_winding_numbers_of_a_box(tmp_path):
    """The envelope's generalized winding number of an outward box against its values by
    symmetry: 1 inside, 1/4 on an edge, 1/8 at a corner, 0 outside (to 1e-12), and -1 inside
    the room (normals in); the on-surface probe finds the points on faces and edges and not
    those 1 mm off."""
    from radiosity.mesh.envelope import scene_envelope
    from radiosity.transport.points import SceneRays
    from radiosity.transport.sensors import on_surface

    scene = _scene(tmp_path, _box([1.8, 1.8, 0.5], [2.2, 2.2, 2.5]), RECT)
    env = scene_envelope(scene)
    room = env.component[0]
    column = env.component[6]
    assert room != column and env.closed.all()
    pts = np.array([[2.0, 2.0, 1.0], [1.8, 1.8, 1.0], [1.8, 1.8, 0.5], [2.0, 2.0, 2.6], [1.0, 1.0, 1.0]])
    np.testing.assert_allclose(env.winding(pts, column), [1.0, 0.25, 0.125, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(env.winding(pts, room), -1.0, atol=1e-12)
    sol = solve_scene(scene, scene_settings(scene), use_cache=False, workers=1)
    rays = SceneRays(sol)
    probe = np.array([[1.8, 2.0, 1.0], [1.8, 1.8, 1.0], [2.2, 2.2, 0.5], [1.799, 2.0, 1.0],
                      [2.0, 2.0, 2.501], [1.0, 1.0, 1.0]])
    assert on_surface(probe, rays).tolist() == [True, True, True, False, False, False]
