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
    """A 0.1 mm2 mesh of a 10 x 10 x 3 m room (3.2e6 patches, one element each at draft) needs,
    at the draft preset's 256 rays a row, 3.2e6 x 256 entries of 28 bytes at the solve's peak
    (23 GB; a hemicube's rows more): refused by the real command, naming a max_patch_area; that
    value passes the same check, and 10 % smaller does not (it is the largest)."""
    import re
    from dataclasses import replace

    from radiosity.scene.errors import InputError
    from radiosity.mesh.budget import check_budget, estimate
    from radiosity.pipeline import scene_settings
    from radiosity.scene.load import load_scene

    line = solve_fails(tmp_path, ROOM_10 % "1e-5", "solve.max_patch_area", "form factors", "fits is")
    assert "3.2e+07 patches" in line and "rows" in line
    scene = load_scene(tmp_path / "bad.toml")
    st = scene_settings(scene)
    est = estimate([100, 100, 30, 30, 30, 30], st.max_patch_area, st.max_element_area)
    assert est.patches == pytest.approx(ROOM_10_AREA / 1e-5) and est.elements == est.patches
    est = check_budget(scene, st, memory=1 << 60, backend="raycast")
    assert est.row_entries == 256  # the draft preset's rays: far fewer than the patches
    assert est.form_factor_bytes == pytest.approx(est.elements * 256 * (8 + 8 + 12), rel=1e-12)
    memory = int(est.bytes / 0.75 / 4)  # a quarter of what it needs
    with pytest.raises(InputError) as info:
        check_budget(scene, st, memory=memory, backend="raycast")
    fit = float(re.search(r"fits is ([0-9.eE+-]+)", str(info.value)).group(1))
    assert fit > 1e-5
    scaled = replace(st, max_patch_area=fit, max_element_area=fit * st.max_element_area / st.max_patch_area)
    check_budget(scene, scaled, memory=memory, backend="raycast")  # accepted
    smaller = replace(scaled, max_patch_area=0.9 * fit, max_element_area=0.9 * scaled.max_element_area)
    with pytest.raises(InputError):
        check_budget(scene, smaller, memory=memory, backend="raycast")


def test_row_bounds_of_each_backend_by_hand():
    """A row holds no more entries than the backend makes: rays x the ray tree's deposits
    (1 + 2 + 4 + 8 + 16 = 31 with panes at depth 4, 1 + 4 = 5 along mirrors, a 1e-1 threshold
    cutting level 4's 16 branches to 10), a hemicube's 3 R^2 pixels (x 5 along mirror chains,
    plus the pane rows' ray trees); unresolved "auto" takes the larger."""
    from types import SimpleNamespace

    from radiosity.mesh.budget import ray_tree_deposits, row_entries_bound

    st = SimpleNamespace(rays=1024, hemicube=128, specular_depth=4, specular_threshold=1e-3, backend="auto")
    assert ray_tree_deposits(4, 1e-3, mirrors=False, panes=False) == 1
    assert ray_tree_deposits(4, 1e-3, mirrors=True, panes=False) == 5
    assert ray_tree_deposits(4, 1e-3, mirrors=False, panes=True) == 31
    assert ray_tree_deposits(4, 0.1, mirrors=True, panes=True) == 1 + 2 + 4 + 8 + 10
    assert row_entries_bound("raycast", st).entries == 1024
    assert row_entries_bound("raycast", st, panes=True).entries == 1024 * 31
    assert row_entries_bound("hemicube", st).entries == 3 * 128 ** 2
    assert row_entries_bound("hemicube", st, mirrors=True).entries == 5 * 3 * 128 ** 2
    assert row_entries_bound("hemicube", st, panes=True).entries == 3 * 128 ** 2 + 1024 * 31
    assert row_entries_bound("auto", st).entries == 3 * 128 ** 2


OFFICE_FLOOR = """
[materials.w]
reflectance = 0.5
[materials.lamp]
reflectance = 0.0
emittance = 500
[[surfaces]]
box = { min = [0, 0, 0], max = [6, 4, 3] }
material = "w"
[[surfaces]]
box = { min = [2, 1.5, 0], max = [2.4, 1.9, 3] }
facing = "outward"
material = "w"
[[surfaces]]
polygon = [[4, 1, 2.99], [5, 1, 2.99], [5, 2, 2.99], [4, 2, 2.99]]
material = "lamp"
[solve]
preset = "draft"
backend = "raycast"
transport = "matrix"                 # the matrix's guard (auto would take the hierarchy for this mesh)
max_patch_area = 0.005
"""


def test_a_scene_just_inside_the_budget_runs_and_just_outside_is_refused(tmp_path, monkeypatch, capsys):
    """A 6 x 4 x 3 m room with a column at 0.005 m2 patches (about 23,000, one element each,
    draft's 256 rays a row: the rows, not the patches, bound F): with the memory the guard
    estimates (over its budget share) plus 1 %, `radiosity solve` runs, and the arrays it
    holds at their peak (tracemalloc) stay inside the estimate (measured: 375 MB, the emitting
    panel's shadow rays beside F, against 508 MB); with 1 % less it exits 2 before any work,
    one line naming the file, the key and the bytes of the ray-cast rows."""
    import tracemalloc

    from cli.main import main
    from radiosity.mesh import budget
    from radiosity.pipeline import scene_settings
    from radiosity.scene.load import load_scene

    path = tmp_path / "floor.toml"
    path.write_text(OFFICE_FLOOR)
    scene = load_scene(path)
    est = budget.check_budget(scene, scene_settings(scene), memory=1 << 50, backend="raycast")
    assert est.patches > 20000 and est.row_entries == 256 and est.row_limit.startswith("raycast rows")
    need = est.bytes / budget.MEMORY_FRACTION
    monkeypatch.setattr(budget, "available_memory", lambda: int(0.99 * need))
    assert main(["solve", str(path), "-o", str(tmp_path / "out"), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "floor.toml" in err and "solve.max_patch_area" in err, err
    assert f"{est.form_factor_bytes / 1e9:.3g} GB for the form factors" in err, err
    assert "raycast rows: 256 rays" in err and "Traceback" not in err
    assert not (tmp_path / "out" / "solution.npz").exists()
    monkeypatch.setattr(budget, "available_memory", lambda: int(1.01 * need))
    tracemalloc.start()
    try:
        assert main(["solve", str(path), "-o", str(tmp_path / "out"), "-q"]) == 0
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert (tmp_path / "out" / "solution.npz").is_file()
    assert peak < est.bytes, (peak, est.bytes)


def _open_plan_floor() -> str:
    """Issue 19's open-plan floor, 30 x 20 x 3 m, eight columns, a 6 x 4 m core and twelve
    partitions, meshed at max_patch_area = 0.035, max_element_area = 0.0088 (about 2e5
    elements) at the balanced preset (1024 rays a row)."""
    lines = ["[materials.w]", "reflectance = 0.5", "[[surfaces]]",
             "box = { min = [0, 0, 0], max = [30, 20, 3] }", 'material = "w"',
             "[[luminaires]]", "position = [15, 3, 2.9]", "intensity = 1000"]

    def solid(lo, hi):
        lines.extend(["[[surfaces]]", f"box = {{ min = {lo}, max = {hi} }}", 'facing = "outward"',
                      'material = "w"'])

    for x in (6, 12, 18, 24):
        for y in (6, 14):
            solid([x - 0.2, y - 0.2, 0], [x + 0.2, y + 0.2, 3])
    solid([13, 8, 0], [19, 12, 3])
    for i in range(6):
        solid([2 + 4.5 * i, 4, 0], [5 + 4.5 * i, 4.05, 1.5])
        solid([2 + 4.5 * i, 16, 0], [5 + 4.5 * i, 16.05, 1.5])
    lines += ["[solve]", 'preset = "balanced"', "max_patch_area = 0.035", "max_element_area = 0.0088"]
    return "\n".join(lines) + "\n"


def test_the_open_plan_floor_fits_its_raycast_rows_not_dense_ones(tmp_path):
    """The floor the guard refused for 168 GB of dense rows (it ran in 5.8 GB): its ray-cast rows
    hold at most 1024 entries (the rays) of its 5e4 patches, so the estimate is 2e5 x 1024 x 28
    bytes, 5 to 8 GB, and 10 GB of memory accept it; the hemicube's rows (3 x 128^2 pixels,
    about every patch) are refused there, and the message says the ray-cast rows would fit."""
    from radiosity.scene.errors import InputError
    from radiosity.mesh.budget import check_budget
    from radiosity.pipeline import scene_settings
    from radiosity.scene.load import load_scene

    path = tmp_path / "floor.toml"
    path.write_text(_open_plan_floor())
    scene = load_scene(path)
    st = scene_settings(scene)
    est = check_budget(scene, st, memory=int(10e9), backend="raycast")  # accepted
    assert 1.9e5 < est.elements < 2.2e5 and est.patches > 4.5e4
    assert est.row_entries == 1024 and est.entries == est.elements * 1024
    assert est.form_factor_bytes == pytest.approx(est.entries * 28, rel=1e-12)
    assert 5e9 < est.bytes < 8e9
    assert est.elements * est.patches * 16 > 100e9  # what the dense estimate said
    with pytest.raises(InputError, match=r"hemicube rows: 3 x 128\^2 pixels.*--backend raycast"):
        check_budget(scene, st, memory=int(10e9), backend="hemicube")


def test_panes_widen_the_raycast_bound_the_solve_checks(tmp_path, monkeypatch, capsys):
    """A room with a glass pane: `radiosity solve` checks the ray trees' rows (draft's 256 rays
    x 31 deposits at depth 4), named in the one-line refusal."""
    from cli.main import main
    from radiosity.mesh import budget

    glass = """[materials.glass]
transmittance = 0.9
ior = 1.5
[[surfaces]]
polygon = [[2, 0.01, 1], [2, 0.01, 2], [4, 0.01, 2], [4, 0.01, 1]]
material = "glass"
[solve]
backend = "raycast"
specular_depth = 4"""
    path = tmp_path / "pane.toml"
    path.write_text(ROOM_10.replace("[solve]", glass) % "0.05")
    monkeypatch.setattr(budget, "available_memory", lambda: 10**6)
    assert main(["solve", str(path), "-o", str(tmp_path / "out"), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "pane.toml" in err and "solve.max_patch_area" in err
    assert "raycast rows: 256 rays x 31 ray-tree deposits" in err, err


def test_adaptive_budget_counts_growth_not_the_element_cap(tmp_path):
    """With substructuring on, the check counts up to 4 x the uniform elements (or max_elements
    where smaller): a generous max_elements = 1e6 on a small room is no reason to refuse, while
    growth the memory cannot hold is refused."""
    from dataclasses import replace

    from radiosity.scene.errors import InputError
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
