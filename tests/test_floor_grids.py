"""Sensor grids lying on the floor (a work plane at height 0: EN 1838 open areas, floor
illuminance): the floor they measure does not drop their points, a column standing on it drops
exactly its own, and the illuminance is a point source's closed form I cos^3(gamma) / h^2."""

from __future__ import annotations

import numpy as np
import pytest

from radiosity.scene import tolerances
from radiosity.pipeline import scene_settings, solve_scene
from radiosity.results.grids import evaluate_grids
from radiosity.scene.load import load_scene

LAMP = np.array([0.9, 1.1, 2.5])
I_CD = 400.0
COLUMN = (1.875, 2.375)  # its faces pass through lattice points (0.125 + 0.25 k)


def _scene(tmp_path, grid: str):
    lo, hi = COLUMN
    text = f"""
[materials.black]
reflectance = 0.0
[[surfaces]]
name = "room"
box = {{ min = [0, 0, 0], max = [4, 4, 3] }}
material = "black"
[[surfaces]]
name = "column"
box = {{ min = [{lo}, {lo}, 0], max = [{hi}, {hi}, 3] }}
facing = "outward"
material = "black"
[[luminaires]]
name = "bulb"
position = {LAMP.tolist()}
intensity = {I_CD}
{grid}
[solve]
preset = "draft"
backend = "raycast"
"""
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return load_scene(path)


def _in_column_shadow(p):
    """Whether the segment from p to the lamp passes through the column (sampled finely)."""
    lo, hi = COLUMN
    t = np.linspace(0.0, 1.0, 4001)[:, None]
    x = p[None] + t * (LAMP - p)[None]
    return bool(np.any((x[:, 0] > lo) & (x[:, 0] < hi) & (x[:, 1] > lo) & (x[:, 1] < hi)))


@pytest.mark.parametrize("probe", [tolerances.GRID_ON_SURFACE, 5e-5], ids=["default-probe", "probe-beyond-lift"])
@pytest.mark.parametrize("grid", [
    '[[grids]]\nname = "floor"\nheight = 0\nspacing = 0.25\nmargin = 0',
    '[[grids]]\nname = "floor"\norigin = [0, 0, 0]\nu = [4, 0, 0]\nv = [0, 4, 0]\nspacing = 0.25',
], ids=["height-0", "rectangle-on-floor"])
def test_a_floor_grid_keeps_its_points_and_drops_the_columns(tmp_path, monkeypatch, grid, probe):
    """A 0.25 m lattice on the floor of a 4 x 4 m room (256 points) round a floor-to-ceiling
    column whose faces pass through lattice points: the 1 point inside it and the 8 on its
    faces are dropped, all 247 others kept, also where the on-surface probe reaches further
    than the grid's lift off the floor (5e-5 of the diagonal against the 1e-5 lift: the floor,
    the grid's own supporting surface, does not count). Every kept point's illuminance is
    I cos^3(gamma) / h^2 = I h / d^3 of the bare 400 cd source (h = 2.5 m) in a black room
    (rel 1e-4: a sensor point is evaluated 1e-5 of the scene's diagonal off its plane, 5.8e-5 m
    here, +4.7e-5 of E), 0 in the column's shadow."""
    monkeypatch.setattr(tolerances, "GRID_ON_SURFACE", probe)
    scene = _scene(tmp_path, grid)
    sol = solve_scene(scene, scene_settings(scene), use_cache=False, workers=1)
    (g,) = evaluate_grids(scene, sol, n_rays=16)
    lattice = 0.125 + 0.25 * np.arange(16)
    x, y = np.meshgrid(lattice, lattice, indexing="ij")
    lo, hi = COLUMN
    closed = (x >= lo) & (x <= hi) & (y >= lo) & (y <= hi)
    assert int(closed.sum()) == 9 and g.shape == (16, 16)
    assert g.dropped == 9 and len(g.points) == 247
    kept = {(round(a, 6), round(b, 6)) for a, b in g.points[:, :2]}
    assert kept == {(round(a, 6), round(b, 6)) for a, b in zip(x[~closed], y[~closed])}
    assert np.allclose(g.points[:, 2], 0.0)
    d = np.linalg.norm(g.points - LAMP, axis=1)
    want = I_CD * LAMP[2] / d ** 3
    shadow = np.array([_in_column_shadow(p) for p in g.points])
    assert 0 < shadow.sum() < len(shadow)
    np.testing.assert_allclose(g.illuminance[~shadow], want[~shadow], rtol=1e-4)
    assert np.all(g.illuminance[shadow] == 0)
    np.testing.assert_allclose(g.indirect, 0.0, atol=1e-12)
