"""Direct light and sensor grids against closed forms; luminaire flux; what-if dimming; batch."""

import csv
import json
import math

import numpy as np
import pytest

from conftest import ROOT, run_cli
from radiosity.results.grids import evaluate_grids
from radiosity.formfactors.analytic import point_to_polygon
from radiosity.pipeline import analyze_scene, scene_settings, solve_scene
from radiosity.scene.load import load_scene

PHOT = ROOT / "tests" / "data" / "photometry"
#: point sources: illuminance I cos(theta) / d^2 at grid points
POINT_TOLERANCE = 0.005
#: Lambertian area sources: pi L F (Lambert's contour integral, Howell) at grid points
AREA_TOLERANCE = 0.01
#: luminaire flux into a closed black room
FLUX_TOLERANCE = 0.01
#: area-averaged indirect illuminance of a grey cube against Phi rho / (S (1 - rho))
INDIRECT_TOLERANCE = 0.02

FLOOR = """
[materials.black]
reflectance = 0.0
[[surfaces]]
polygon = [[-3, -3, 0], [3, -3, 0], [3, 3, 0], [-3, 3, 0]]
material = "black"
[[grids]]
name = "floor"
origin = [-2, -2, 0]
u = [4, 0, 0]
v = [0, 4, 0]
spacing = 0.5
"""


def floor_grid(write_scene, luminaire):
    scene = load_scene(write_scene(FLOOR + luminaire))
    sol = solve_scene(scene, scene_settings(scene, preset="draft"), workers=1)
    (grid,) = evaluate_grids(scene, sol, n_rays=16)
    return grid


def test_isotropic_point_source(write_scene):
    g = floor_grid(write_scene, '[[luminaires]]\nname = "bulb"\nposition = [0.3, -0.2, 2]\nintensity = 250\n')
    v = g.points - np.array([0.3, -0.2, 2])
    d = np.linalg.norm(v, axis=1)
    exact = 250 * (2 / d) / d**2
    got = g.direct[:, 1]
    assert np.all(np.abs(got / exact - 1) < POINT_TOLERANCE)
    assert np.allclose(g.indirect, 0.0)


def test_cosine_ies_point_source(write_scene):
    lum = f'[[luminaires]]\nname = "c"\nposition = [0, 0, 1.5]\nphotometry = "{PHOT / "cosine.ies"}"\naim = [0, 0, -1]\n'
    g = floor_grid(write_scene, lum)
    v = g.points - np.array([0, 0, 1.5])
    d = np.linalg.norm(v, axis=1)
    cos = 1.5 / d
    exact = (1000 / math.pi) * cos * cos / d**2   # I0 cos(gamma), gamma = theta here
    assert np.all(np.abs(g.direct[:, 0] / exact - 1) < POINT_TOLERANCE)


def test_dimming_and_colour_scale_the_source(write_scene):
    lum = '[[luminaires]]\nname = "b"\nposition = [0, 0, 2]\nintensity = 100\ndimming = 0.5\ncolor = [1, 0.5, 0.25]\n'
    g = floor_grid(write_scene, lum)
    centre = np.argmin(np.linalg.norm(g.points[:, :2], axis=1))
    d2 = np.sum((g.points[centre] - [0, 0, 2]) ** 2)
    base = 100 * 0.5 * (2 / math.sqrt(d2)) / d2
    assert np.allclose(g.direct[centre], base * np.array([1, 0.5, 0.25]), rtol=POINT_TOLERANCE)


@pytest.mark.parametrize("where", ["parallel", "perpendicular"])
def test_lambertian_area_source(write_scene, where):
    M = 3000.0   # luminous exitance, lm/m2: L = M / pi
    if where == "parallel":
        panel = [[-0.5, -0.5, 1.0], [-0.5, 0.5, 1.0], [0.5, 0.5, 1.0], [0.5, -0.5, 1.0]]  # faces down
    else:
        panel = [[-2.5, -0.5, 0.2], [-2.5, 0.5, 0.2], [-2.5, 0.5, 1.2], [-2.5, -0.5, 1.2]]  # wall x=-2.5, faces +x
    text = FLOOR + f"""
[materials.panel]
reflectance = 0.0
emittance = {M}
[[surfaces]]
polygon = {panel}
material = "panel"
"""
    scene = load_scene(write_scene(text))
    sol = solve_scene(scene, scene_settings(scene, preset="draft"), workers=1)
    (g,) = evaluate_grids(scene, sol, n_rays=16)
    F = point_to_polygon(g.points, np.tile([0, 0, 1.0], (len(g.points), 1)), np.array(panel, float))
    exact = M * F   # pi L F
    lit = exact > 1e-3 * exact.max()
    err = np.abs(g.direct[lit, 1] / exact[lit] - 1)
    assert err.max() < AREA_TOLERANCE, err.max()


def closed_room(rho, luminaire, size=3.0):
    return f"""
[materials.wall]
reflectance = {rho}
[[surfaces]]
box = {{ min = [0, 0, 0], max = [{size}, {size}, {size}] }}
material = "wall"
{luminaire}
"""


def test_flux_into_black_room_equals_lumens(write_scene):
    from radiosity.scene.photometry import load_photometry

    lum = f'[[luminaires]]\nname = "d"\nposition = [1.4, 1.6, 2.9]\nphotometry = "{PHOT / "downlight_2002.ies"}"\n'
    scene = load_scene(write_scene(closed_room(0.0, lum)))
    sol = solve_scene(scene, scene_settings(scene), workers=1)
    lumens = load_photometry(PHOT / "downlight_2002.ies").flux()
    delivered = float((sol.area[:, None] * sol.direct).sum(axis=0)[1])
    assert abs(delivered / lumens - 1) < FLUX_TOLERANCE, (delivered, lumens)
    assert sol.summary["energy"]["luminaires_lm"] == pytest.approx(lumens)


def test_grey_cube_indirect(write_scene):
    rho, I = 0.5, 200.0
    scene = load_scene(write_scene(closed_room(rho, f'[[luminaires]]\nname = "b"\nposition = [1.2, 1.5, 1.9]\nintensity = {I}\n')))
    sol = solve_scene(scene, scene_settings(scene), workers=1)
    phi = 4 * math.pi * I
    S = 6 * 9.0
    indirect = ((sol.irradiance - sol.direct)[:, 1] * sol.area).sum() / S
    exact = phi * rho / (S * (1 - rho))
    assert abs(indirect / exact - 1) < INDIRECT_TOLERANCE, (indirect, exact)


def test_workplane_over_the_floor_skips_furniture(write_scene):
    text = closed_room(0.5, '[[luminaires]]\nname = "b"\nposition = [1.5, 1.5, 2.8]\nintensity = 300\n', size=3.0) + """
[[surfaces]]
box = { min = [0.2, 0.2, 0], max = [1.0, 1.0, 1.2] }
facing = "outward"
material = "wall"
[[grids]]
name = "wp"
height = 0.8
spacing = 0.25
margin = 0.0
"""
    scene = load_scene(write_scene(text))
    sol = solve_scene(scene, scene_settings(scene, preset="draft"), workers=1)
    (g,) = evaluate_grids(scene, sol, n_rays=64)
    assert g.shape == (12, 12)
    inside = (g.points[:, 0] > 0.2) & (g.points[:, 0] < 1.0) & (g.points[:, 1] > 0.2) & (g.points[:, 1] < 1.0)
    assert not inside.any()                    # points inside the cabinet are left out
    assert g.dropped == 9                      # 3 x 3 lattice points fall inside it
    assert np.allclose(g.points[:, 2], 0.8)
    assert np.all(g.illuminance > 0)


def test_analyze_writes_grids_and_report(write_scene, tmp_path):
    text = closed_room(0.6, '[[luminaires]]\nname = "b"\nposition = [1.5, 1.5, 2.8]\nintensity = 300\n') + """
[[grids]]
name = "workplane"
height = 0.8
spacing = 0.5
margin = 0.25
[solve]
preset = "draft"
"""
    scene_file = write_scene(text)
    out = tmp_path / "out"
    proc = run_cli("analyze", scene_file, "-o", out, "-q")
    assert proc.returncode == 0, proc.stderr
    report = json.loads((out / "report.json").read_text())
    st = report["grids"]["workplane"]
    rows = list(csv.DictReader((out / "grids" / "workplane.csv").open()))
    assert list(rows[0]) == ["x", "y", "z", "illuminance", "direct", "indirect", "caustic"]
    E = np.array([float(r["illuminance"]) for r in rows])
    d = np.array([float(r["direct"]) for r in rows])
    i = np.array([float(r["indirect"]) for r in rows])
    assert all(float(r["caustic"]) == 0 for r in rows)   # no mirror or pane here
    assert np.allclose(E, d + i, rtol=1e-5)
    assert st["points"] == len(rows) == 25
    assert st["E_avg"] == pytest.approx(E.mean(), rel=1e-5)
    assert st["U0"] == pytest.approx(E.min() / E.mean(), rel=1e-4)
    assert st["U1"] == pytest.approx(E.min() / E.max(), rel=1e-4)
    assert (out / "grids" / "workplane.png").stat().st_size > 1000
    assert {s["surface"] for s in report["surfaces"]} == {"box-0"}
    assert (out / "solution.vtp").is_file()


def test_dimming_reuses_cached_form_factors_and_direct_light(write_scene, tmp_path):
    text = closed_room(0.6, '[[luminaires]]\nname = "a"\nposition = [1, 1.5, 2.8]\nintensity = 300\n'
                       '[[luminaires]]\nname = "b"\nposition = [2, 1.5, 2.8]\nintensity = 300\n') + """
[[grids]]
name = "wp"
height = 0.8
spacing = 0.5
[solve]
preset = "draft"
"""
    scene = load_scene(write_scene(text))
    full = analyze_scene(scene, tmp_path / "full")
    out = tmp_path / "dim"
    proc = run_cli("analyze", scene.path, "-o", out, "-q", "--dim", "a=0.5", "--dim", "b=0")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["form_factors"]["cached"] is True          # no form factors were computed
    assert all(l["direct_cached"] for l in summary["luminaires"])
    dimmed = json.loads((out / "report.json").read_text())
    # light is linear in the sources: a at half, b off -> a quarter of the two at full, by symmetry
    assert dimmed["grids"]["wp"]["E_avg"] == pytest.approx(0.25 * full["grids"]["wp"]["E_avg"], rel=0.03)
    bad = run_cli("analyze", scene.path, "-o", out, "-q", "--dim", "c=0.5")
    assert bad.returncode == 2 and "'c'" in bad.stderr


def test_batch_with_a_broken_scene(tmp_path):
    good = closed_room(0.5, '[[luminaires]]\nname = "b"\nposition = [1.5, 1.5, 2.8]\nintensity = 300\n') + \
        '[[grids]]\nname = "wp"\nheight = 0.8\nspacing = 0.5\n[solve]\npreset = "draft"\n'
    (tmp_path / "a.toml").write_text(good)
    (tmp_path / "b.toml").write_text(good.replace("intensity = 300", "intensity = 600"))
    (tmp_path / "broken.toml").write_text(good.replace("reflectance = 0.5", "reflectance = 1.5"))
    out = tmp_path / "batch"
    proc = run_cli("batch", tmp_path / "a.toml", tmp_path / "broken.toml", tmp_path / "b.toml",
                   "-o", out, "--workers", "2", "-q")
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.DictReader((out / "batch.csv").open()))
    assert list(rows[0]) == ["scene", "grid", "E_avg", "E_min", "E_max", "U0", "U1", "seconds", "status", "error"]
    by = {r["scene"].rsplit("/", 1)[-1]: r for r in rows}
    assert by["broken.toml"]["status"] == "error"
    assert "reflectance" in by["broken.toml"]["error"]
    assert by["a.toml"]["status"] == by["b.toml"]["status"] == "ok"
    assert float(by["b.toml"]["E_avg"]) == pytest.approx(2 * float(by["a.toml"]["E_avg"]), rel=0.02)
    assert (out / "a" / "report.json").is_file() and (out / "b" / "grids" / "wp.csv").is_file()


TWO_MIRRORS = """
[materials.wall]
reflectance = 0.5
[materials.mirror]
reflectance = 0.05
specular = {specular}
[[surfaces]]
box = {{ min = [0, 0, 0], max = [4, 3, 2.5] }}
material = "wall"
[[surfaces]]
polygon = [[0.001, 0.2, 0.3], [0.001, 2.8, 0.3], [0.001, 2.8, 2.3], [0.001, 0.2, 2.3]]
material = "mirror"
[[surfaces]]
polygon = [[3.999, 0.2, 0.3], [3.999, 0.2, 2.3], [3.999, 2.8, 2.3], [3.999, 2.8, 0.3]]
material = "mirror"
[[luminaires]]
name = "b"
position = [1.3, 1.5, 2.4]
intensity = 300
[[grids]]
name = "wp"
height = 0.8
spacing = 0.5
margin = 0.25
[solve]
preset = "draft"
backend = "raycast"
"""


def test_grid_ray_trees_follow_the_solve_settings(write_scene):
    """Gathers between two facing mirrors: the [solve] specular_depth bounds the ray trees (1 and
    4 bounces differ); at depth 0 no specular path is followed, which is the grid of the same
    solution with the mirrors' specular part taken away (1e-9: only summation order differs)."""
    from dataclasses import replace

    scene = load_scene(write_scene(TWO_MIRRORS.format(specular=0.9)))
    st = scene_settings(scene)
    sol = solve_scene(scene, st, workers=1)
    grid = {d: evaluate_grids(scene, sol, n_rays=64, settings=replace(st, specular_depth=d))[0]
            for d in (0, 1, 4)}
    plain_scene = load_scene(write_scene(TWO_MIRRORS.format(specular=0.0), name="plain.toml"))
    (plain,) = evaluate_grids(plain_scene, sol, n_rays=64, settings=st)
    np.testing.assert_allclose(grid[0].illuminance, plain.illuminance, rtol=1e-9)
    # light between the mirrors: deeper trees find more of it (same seeded rays at both depths,
    # so the difference is the depth's alone: 0.8 % measured; 0 if the depth were fixed)
    gain = grid[4].indirect[:, 1].mean() / grid[1].indirect[:, 1].mean() - 1
    assert gain > 0.004, gain
    assert grid[1].caustic[:, 1].mean() > 0 == grid[0].caustic[:, 1].max()  # the mirror images
    # the threshold prunes: one above every branch's weight is depth 0's gather
    (cut,) = evaluate_grids(scene, sol, n_rays=64, settings=replace(st, specular_threshold=0.95))
    np.testing.assert_allclose(cut.indirect, grid[0].indirect, rtol=1e-9)
    # without settings the grid reads the solution's own (depth 4 here)
    (own,) = evaluate_grids(scene, sol, n_rays=64)
    np.testing.assert_allclose(own.illuminance, grid[4].illuminance, rtol=1e-12)
