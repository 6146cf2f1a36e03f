"""The Python API (`radiosity.api`, exported by `radiosity`): what the command line runs, with
the same options, outputs and one-line errors. The CLI is a client of it and of nothing else."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
import warnings
from dataclasses import replace

import numpy as np
import pytest

from conftest import ROOT, run_cli

ROOM = """
[materials.wall]
reflectance = 0.5
[materials.lamp]
reflectance = 0.5
emittance = 100
[[surfaces]]
box = { min = [0, 0, 0], max = [3, 2, 2.5] }
material = "wall"
[[surfaces]]
polygon = [[1, 0.5, 2.49], [1, 1.5, 2.49], [2, 1.5, 2.49], [2, 0.5, 2.49]]
material = "lamp"
[[luminaires]]
name = "bulb"
position = [1.5, 1, 2]
intensity = 50
[[grids]]
name = "floor"
origin = [0.25, 0.25, 0.8]
u = [2.5, 0, 0]
v = [0, 1.5, 0]
spacing = 0.5
[[views]]
name = "in"
eye = [0.3, 0.3, 1.5]
look_at = [2.5, 1.5, 1.0]
resolution = [32, 18]
samples = 1
[solve]
preset = "draft"
"""


def test_import_is_lazy_and_exports_the_api():
    """`import radiosity` loads no stage (not even numpy); the names resolve on first use."""
    code = ("import sys, radiosity; assert 'numpy' not in sys.modules and 'radiosity.api' not in sys.modules; "
            "from radiosity import load_scene, solve, analyze, render, Solution, InputError; "
            "import radiosity.api as api; assert solve is api.solve and Solution.__name__ == 'Solution'; "
            "assert {'solve', 'analyze', 'render', 'InputError'} <= set(dir(radiosity)); print('ok')")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr


def test_no_name_of_the_api_is_a_module_of_the_package():
    """A submodule, once imported, becomes the package's attribute and would hide the API's
    function of its name (``radiosity.batch`` is the module, so the API's is ``analyze_batch``)."""
    import pkgutil

    import radiosity

    modules = {m.name for m in pkgutil.iter_modules(radiosity.__path__)}
    assert not modules & set(radiosity.__all__), modules & set(radiosity.__all__)
    import radiosity.batch  # noqa: F401  (the module imported: the API's names still resolve)

    assert callable(radiosity.analyze_batch) and callable(radiosity.solve)


def test_the_cli_reaches_only_the_api():
    """cli/main.py imports `radiosity` (the API's names) and nothing below it: no stage, no
    pipeline internals."""
    tree = ast.parse((ROOT / "cli" / "main.py").read_text())
    modules = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            modules |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            modules.add(node.module)
    ours = {m for m in modules if m.split(".")[0] in ("radiosity", "raytrace")}
    assert ours == {"radiosity"}, ours


def test_solve_writes_what_the_command_writes_and_returns_the_arrays(write_scene, tmp_path):
    import radiosity

    scene_path = write_scene(ROOM)
    sol = radiosity.solve(scene_path, tmp_path / "api")
    proc = run_cli("solve", scene_path, "-o", tmp_path / "cli", "-q")
    assert proc.returncode == 0, proc.stderr
    for name in ("solution.vtp", "solution.npz", "summary.json"):
        assert (tmp_path / "api" / name).is_file()
    cli = radiosity.Solution.load(tmp_path / "cli")
    back = radiosity.Solution.load(tmp_path / "api")
    for name in radiosity.Solution.ARRAYS:   # every array of solution.npz is an attribute
        np.testing.assert_array_equal(getattr(sol, name), getattr(back, name))
        np.testing.assert_allclose(getattr(sol, name), getattr(cli, name), rtol=1e-9, atol=1e-9)
    assert sol.irradiance.shape == (len(sol.area), 3)
    np.testing.assert_allclose(sol.illuminance, sol.irradiance @ [0.2126, 0.7152, 0.0722])
    np.testing.assert_allclose(sol.luminance, (sol.radiosity @ [0.2126, 0.7152, 0.0722]) / np.pi)
    mesh = sol.mesh   # the PolyData of solution.vtp, the same arrays
    assert mesh is sol.mesh and mesh.n_cells == len(sol.area)
    import pyvista as pv

    vtp = pv.read(tmp_path / "api" / "solution.vtp")
    for name in ("radiosity", "irradiance", "illuminance", "luminance", "area", "patch_id"):
        np.testing.assert_allclose(mesh.cell_data[name], vtp.cell_data[name])
    assert json.loads((tmp_path / "api" / "summary.json").read_text())["run_id"] == sol.summary["run_id"]


def test_options_are_keyword_only_and_any_setting_flows_through(write_scene):
    import radiosity

    scene = radiosity.load_scene(write_scene(ROOM))
    with pytest.raises(TypeError):
        radiosity.solve(scene, None, "draft")
    sol = radiosity.solve(scene, tolerance=2e-5, hemicube=32)   # fields without a keyword of their own
    assert sol.summary["settings"]["tolerance"] == 2e-5 and sol.summary["settings"]["hemicube"] == 32
    assert sol.summary["solver"]["error_estimate"] <= 2e-5
    with pytest.raises(radiosity.InputError, match="max_patch_aera: is not a solver setting"):
        radiosity.solve(scene, max_patch_aera=0.1)
    from radiosity.scene.settings import Settings

    if "transport" not in Settings.__dataclass_fields__:   # until the hierarchy lands
        with pytest.raises(radiosity.InputError, match="^transport: is not a solver setting"):
            radiosity.solve(scene, transport="hierarchical")


@pytest.mark.parametrize("text, argv", [
    ("[materials.wall]\nreflectance = 1.5\n", ["solve"]),
    (ROOM.replace('preset = "draft"', 'preset = "coarse"'), ["solve"]),
    (ROOM, ["analyze", "--dim", "bulb=-1"]),
])
def test_errors_are_the_commands_one_line_messages(write_scene, tmp_path, text, argv):
    import radiosity

    path = write_scene(text)
    proc = run_cli(argv[0], path, "-o", tmp_path / "cli", *argv[1:])
    assert proc.returncode == 2, proc.stderr
    line = proc.stderr.strip().splitlines()[-1]
    with pytest.raises(radiosity.InputError) as err:
        if argv[0] == "solve":
            radiosity.solve(path, tmp_path / "api")
        else:
            radiosity.analyze(path, tmp_path / "api", dim={"bulb": -1})
    if argv[0] == "solve":
        assert line == f"radiosity: error: {err.value}"
    else:   # the CLI names its option, the API its keyword
        assert line.endswith("'bulb=-1' is not NAME=FACTOR with FACTOR >= 0")
        assert str(err.value).endswith("'bulb=-1' is not NAME=FACTOR with FACTOR >= 0")


def test_analyze_returns_the_grids_as_arrays_and_to_csv_round_trips(write_scene, tmp_path):
    """report.grids holds the CSV's columns; its statistics are report.json's (computed from the
    arrays in memory, not from the CSV); without an output folder nothing is left behind."""
    import radiosity
    from radiosity.results.analysis import read_columns

    path = write_scene(ROOM)
    report = radiosity.analyze(path, tmp_path / "out", stills=False)
    grid = report.grids["floor"]
    assert list(grid)[:7] == ["x", "y", "z", "illuminance", "direct", "indirect", "caustic"]
    st = report.json["grids"]["floor"]
    assert len(grid["x"]) == st["points"] == 15
    np.testing.assert_allclose(grid["illuminance"].mean(), st["E_avg"], rtol=1e-5)
    np.testing.assert_allclose(grid["illuminance"].max(), st["E_max"], rtol=1e-5)
    assert report.json == json.loads((tmp_path / "out" / "report.json").read_text())
    again = radiosity.Report.load(tmp_path / "out")
    np.testing.assert_array_equal(again.grids["floor"]["illuminance"], grid["illuminance"])
    back = read_columns(report.to_csv(tmp_path / "floor.csv"))
    for name, values in grid.items():
        np.testing.assert_allclose(back[name], values, rtol=1e-5)
    temp = radiosity.analyze(path, stills=False)
    assert temp.folder is None and temp.grids["floor"]["illuminance"].shape == (15,)


def test_render_returns_the_images_it_writes(write_scene, tmp_path):
    import radiosity
    from raytrace.image import read_exr

    path = write_scene(ROOM)
    sol = radiosity.solve(path)
    images = radiosity.render(path, tmp_path / "out", solution=sol)
    assert list(images) == ["in"] and images["in"].shape == (18, 32, 3)
    assert [p.name for p in images.files] == ["in.exr", "in.png"]
    np.testing.assert_allclose(read_exr(tmp_path / "out" / "in.exr"), images["in"], rtol=1e-6)
    again = radiosity.render(path, solution=sol)   # no folder: arrays only
    assert again.files == []
    np.testing.assert_array_equal(again["in"], images["in"])   # seeded: the same image


def test_scene_warnings_are_python_warnings_and_the_cli_prints_them(write_scene, tmp_path, monkeypatch, capsys):
    """A scene's loading warning (an IFC room open to the sky, here put on the scene) is a
    SceneWarning from the API and a `warning: LINE` on stderr from the command, even with -q."""
    import radiosity
    from radiosity.scene import load as loader

    read = loader.load_scene
    monkeypatch.setattr(loader, "load_scene", lambda *a, **k: replace(read(*a, **k), warnings=("room.ifc: open",)))
    path = write_scene(ROOM)
    with pytest.warns(radiosity.SceneWarning, match="room.ifc: open"):
        radiosity.load_scene(path)
    from cli.main import main

    with warnings.catch_warnings():
        warnings.simplefilter("error")   # the command must not leave it to Python's filters
        assert main(["solve", str(path), "-o", str(tmp_path / "out"), "-q"]) == 0
    err = capsys.readouterr().err
    assert err.splitlines() == ["warning: room.ifc: open"], err
