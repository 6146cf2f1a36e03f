"""Bad input: one line naming the file and the key, exit code 2, no traceback, nothing written."""

import pytest

from conftest import run_cli

GOOD_MATERIAL = """
[materials.w]
reflectance = 0.5
emittance = 1.0
"""
BOX = """
[[surfaces]]
box = { min = [0, 0, 0], max = [1, 1, 1] }
material = "w"
"""


def solve_fails(tmp_path, text, *expected):
    scene = tmp_path / "bad.toml"
    scene.write_text(text)
    out = tmp_path / "out"
    proc = run_cli("solve", scene, "-o", out)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "bad.toml" in lines[0]
    for word in expected:
        assert word in lines[0], lines[0]
    assert not (out / "solution.npz").exists()
    return lines[0]


def test_unknown_top_level_key(tmp_path):
    solve_fails(tmp_path, GOOD_MATERIAL + BOX + "\n[lighting]\nx = 1\n", "lighting", "unknown key")


def test_unknown_material_key(tmp_path):
    solve_fails(tmp_path, GOOD_MATERIAL + "reflectence = 0.3\n" + BOX, "materials.w.reflectence", "unknown key")


def test_unknown_surface_key(tmp_path):
    solve_fails(tmp_path, GOOD_MATERIAL + BOX + "colour = 'red'\n", "surfaces[0].colour", "unknown key")


def test_unknown_solve_key(tmp_path):
    solve_fails(tmp_path, GOOD_MATERIAL + BOX + "[solve]\nhemicub = 64\n", "solve.hemicub", "unknown key")


def test_missing_scene_file(tmp_path):
    proc = run_cli("solve", tmp_path / "nowhere.toml", "-o", tmp_path / "out")
    assert proc.returncode == 2
    assert "nowhere.toml" in proc.stderr and "not found" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_missing_mesh_file(tmp_path):
    solve_fails(tmp_path, GOOD_MATERIAL + BOX + '[[surfaces]]\nmesh = "chair.obj"\nmaterial = "w"\n',
                "surfaces[1].mesh", "chair.obj", "not found")


@pytest.mark.parametrize("value", ["1.0", "1.2", "-0.1", "[0.5, 1.0, 0.5]"])
def test_reflectance_out_of_range(tmp_path, value):
    text = f"[materials.w]\nreflectance = {value}\nemittance = 1.0\n" + BOX
    solve_fails(tmp_path, text, "materials.w.reflectance", "out of range")


def test_negative_emittance(tmp_path):
    text = "[materials.w]\nreflectance = 0.5\nemittance = -3\n" + BOX
    solve_fails(tmp_path, text, "materials.w.emittance", "out of range")


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_nan_or_inf_coordinate(tmp_path, value):
    text = GOOD_MATERIAL + f'[[surfaces]]\npolygon = [[0, 0, 0], [1, 0, 0], [1, {value}, 0]]\nmaterial = "w"\n'
    solve_fails(tmp_path, text, "surfaces[0].polygon", "not a finite number")


def test_nan_in_box(tmp_path):
    text = GOOD_MATERIAL + '[[surfaces]]\nbox = { min = [0, 0, nan], max = [1, 1, 1] }\nmaterial = "w"\n'
    solve_fails(tmp_path, text, "surfaces[0].box.min", "not a finite number")


@pytest.mark.parametrize("points", [
    "[[0, 0, 0], [1, 0, 0], [2, 0, 0]]",          # collinear
    "[[0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0]]",  # repeated
])
def test_degenerate_polygon(tmp_path, points):
    text = GOOD_MATERIAL + f'[[surfaces]]\npolygon = {points}\nmaterial = "w"\n'
    solve_fails(tmp_path, text, "surfaces[0].polygon", "degenerate")


def test_non_planar_polygon(tmp_path):
    text = GOOD_MATERIAL + '[[surfaces]]\npolygon = [[0, 0, 0], [1, 0, 0], [1, 1, 0.2], [0, 1, 0]]\nmaterial = "w"\n'
    solve_fails(tmp_path, text, "surfaces[0].polygon", "not planar")


def test_empty_scene(tmp_path):
    solve_fails(tmp_path, GOOD_MATERIAL, "surfaces", "no surfaces")


def test_nothing_emits(tmp_path):
    solve_fails(tmp_path, "[materials.w]\nreflectance = 0.5\n" + BOX, "nothing emits")


def test_undefined_material(tmp_path):
    solve_fails(tmp_path, GOOD_MATERIAL + BOX.replace('"w"', '"brick"'), "surfaces[0].material", "brick")


def test_not_toml(tmp_path):
    solve_fails(tmp_path, "[materials.w\nreflectance = ", "not valid TOML")


def test_wrong_type(tmp_path):
    solve_fails(tmp_path, "[materials.w]\nreflectance = 'shiny'\nemittance = 1\n" + BOX,
                "materials.w.reflectance", "expected a number")


def test_bad_preset(tmp_path):
    solve_fails(tmp_path, GOOD_MATERIAL + BOX + "[solve]\npreset = 'ultra'\n", "solve.preset", "ultra")


def test_export_of_missing_solution(tmp_path):
    proc = run_cli("export", tmp_path / "nothing", "-o", tmp_path / "x.vtp")
    assert proc.returncode == 2
    assert "solution.npz" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_export_unknown_format(tmp_path):
    # a real solution first, then a bad suffix
    scene = tmp_path / "ok.toml"
    scene.write_text(GOOD_MATERIAL + BOX + "[solve]\npreset = 'draft'\n")
    assert run_cli("solve", scene, "-o", tmp_path / "out", "-q").returncode == 0
    proc = run_cli("export", tmp_path / "out", "-o", tmp_path / "x.obj")
    assert proc.returncode == 2 and "x.obj" in proc.stderr and "unknown export format" in proc.stderr
