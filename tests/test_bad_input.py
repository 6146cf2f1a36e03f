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


# --------------------------------------------------------------------------------------
# meshes out of reach (radiosity/mesh/budget.py): refused before any work
# --------------------------------------------------------------------------------------

ROOM_10 = """
[materials.w]
reflectance = 0.5
emittance = 1.0
[[surfaces]]
box = { min = [0, 0, 0], max = [10, 10, 3] }
material = "w"
[solve]
preset = "draft"
transport = "matrix"                 # the matrix path's guard (auto would take the hierarchy)
max_patch_area = %s
"""
ROOM_10_AREA = 2 * (100 + 30 + 30)  # m2


def test_impossible_patch_size_is_refused_at_once(tmp_path, capsys):
    """max_patch_area = 1e-14 once ran until killed; now exit 2 in under 5 s, naming the
    element count: the draft preset has one element per patch, so 320 m2 / 1e-14 m2."""
    import time

    from cli.main import main

    scene = tmp_path / "bad.toml"
    scene.write_text(ROOM_10 % "1e-14")
    t0 = time.perf_counter()
    rc = main(["solve", str(scene), "-o", str(tmp_path / "out"), "-q"])
    elapsed = time.perf_counter() - t0
    err = capsys.readouterr().err.strip()
    assert rc == 2 and elapsed < 5.0, (rc, elapsed, err)
    assert len(err.splitlines()) == 1 and "bad.toml" in err and "solve.max_patch_area" in err
    elements = ROOM_10_AREA / 1e-14          # draft: one element per patch
    assert f"{elements:.3g} elements" in err, err
    assert " GB for the mesh" in err
    assert not (tmp_path / "out").exists()


def test_form_factors_beyond_memory_name_the_patch_size_that_fits(tmp_path):
    """A moderate 3 cm mesh of a 10 x 10 x 3 m room (3.2e5 patches) needs E x P x 16 B of form
    factors, terabytes: refused by the real command on this machine, naming a max_patch_area;
    that value passes the same check, and 10 % smaller does not (it is the largest)."""
    import re
    from dataclasses import replace

    from radiosity.errors import InputError
    from radiosity.mesh.budget import FF_BYTES_PER_ENTRY, available_memory, check_budget, estimate
    from radiosity.pipeline import scene_settings
    from radiosity.scene.load import load_scene

    line = solve_fails(tmp_path, ROOM_10 % "1e-3", "solve.max_patch_area", "form factors", "fits is")
    assert "3.2e+05 patches" in line
    scene = load_scene(tmp_path / "bad.toml")
    st = scene_settings(scene)
    est = estimate([100, 100, 30, 30, 30, 30], st.max_patch_area, st.max_element_area)
    assert est.patches == pytest.approx(ROOM_10_AREA / 1e-3)
    assert est.form_factor_bytes == pytest.approx(est.patches * est.elements * FF_BYTES_PER_ENTRY)
    assert est.form_factor_bytes > available_memory()  # the premise: beyond this machine
    memory = available_memory()
    with pytest.raises(InputError) as info:
        check_budget(scene, st, memory=memory)
    fit = float(re.search(r"fits is ([0-9.eE+-]+)", str(info.value)).group(1))
    assert fit > 1e-3
    scaled = replace(st, max_patch_area=fit, max_element_area=fit * st.max_element_area / st.max_patch_area)
    check_budget(scene, scaled, memory=memory)  # accepted
    smaller = replace(scaled, max_patch_area=0.9 * fit, max_element_area=0.9 * scaled.max_element_area)
    with pytest.raises(InputError):
        check_budget(scene, smaller, memory=memory)


def test_adaptive_budget_counts_growth_not_the_element_cap(tmp_path):
    """With substructuring on, the check counts up to 4 x the uniform elements (or max_elements
    where smaller): a generous max_elements = 1e6 on a small room is no reason to refuse, while
    growth the memory cannot hold is refused."""
    from dataclasses import replace

    from radiosity.errors import InputError
    from radiosity.mesh.budget import ADAPTIVE_GROWTH, check_budget, estimate
    from radiosity.pipeline import scene_settings
    from radiosity.scene.load import load_scene

    scene_path = tmp_path / "room.toml"
    scene_path.write_text(ROOM_10 % "0.08")
    scene = load_scene(scene_path)
    st = scene_settings(scene, subdivision_threshold=0.1, max_elements=10**6)
    est = check_budget(scene, st, memory=1 << 40)
    uniform = estimate([100, 100, 30, 30, 30, 30], st.max_patch_area, st.max_element_area)
    assert est.elements == pytest.approx(ADAPTIVE_GROWTH * uniform.elements)
    # memory for the uniform mesh's form factors but not for four times its elements: refused
    with pytest.raises(InputError, match="max_patch_area"):
        check_budget(scene, st, memory=int(2 * uniform.bytes / 0.75))
    check_budget(scene, replace(st, subdivision_threshold=0.0), memory=int(2 * uniform.bytes / 0.75))
