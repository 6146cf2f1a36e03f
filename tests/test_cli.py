"""The commands end to end: `radiosity solve` writes what docs/outputs.md names; `export` converts;
the form-factor cache lets a material change re-solve without recomputing; the GL context chain
(EGL, OSMesa) and the raycast fallback each run for real."""

import json

import numpy as np
import pytest

from conftest import ROOT, run_cli

ROOM = """
[materials.wall]
reflectance = 0.6
[materials.lamp]
reflectance = 0.8
emittance = {emittance}
[[surfaces]]
box = {{ min = [0, 0, 0], max = [3, 2, 2.5] }}
material = "wall"
[[surfaces]]
polygon = [[1, 0.5, 2.49], [1, 1.5, 2.49], [2, 1.5, 2.49], [2, 0.5, 2.49]]
material = "lamp"
[solve]
preset = "draft"
"""


@pytest.fixture
def room(tmp_path):
    path = tmp_path / "room.toml"
    path.write_text(ROOM.format(emittance=1000))
    return path


def solve(scene, out, *extra, env=None):
    proc = run_cli("solve", scene, "-o", out, "-q", *extra, env=env)
    assert proc.returncode == 0, proc.stderr
    return json.loads((out / "summary.json").read_text())


def test_solve_writes_the_contract(room, tmp_path):
    import pyvista as pv

    out = tmp_path / "out"
    summary = solve(room, out)
    for name in ("solution.vtp", "solution.npz", "summary.json"):
        assert (out / name).is_file()
    mesh = pv.read(out / "solution.vtp")
    n = summary["counts"]["elements"]
    assert mesh.n_cells == n
    for name, shape in [("radiosity", (n, 3)), ("irradiance", (n, 3)), ("illuminance", (n,)),
                        ("luminance", (n,)), ("reflectance", (n, 3)), ("emittance", (n, 3)),
                        ("area", (n,)), ("surface_id", (n,)), ("material_id", (n,)), ("patch_id", (n,))]:
        assert mesh.cell_data[name].shape == shape, name
    for name in ("radiosity", "luminance"):
        assert name in mesh.point_data
    # luminance = Y(B) / pi, illuminance = Y(H), B = E + rho H: the arrays agree with each
    # other (test_solve_of_a_furnace_writes_its_closed_form checks their values)
    B, H = mesh.cell_data["radiosity"], mesh.cell_data["irradiance"]
    Y = np.array([0.2126, 0.7152, 0.0722])
    assert np.allclose(mesh.cell_data["luminance"], B @ Y / np.pi)
    assert np.allclose(mesh.cell_data["illuminance"], H @ Y)
    rho, E = mesh.cell_data["reflectance"], mesh.cell_data["emittance"]
    assert np.allclose(B, E + rho * H, rtol=1e-6, atol=1e-9)
    assert np.isclose(mesh.cell_data["area"].sum(), 2 * (6 + 7.5 + 5) + 1.0)
    for key in ("counts", "form_factors", "solver", "energy", "timings"):
        assert key in summary
    assert summary["counts"]["patches"] > 0 and summary["counts"]["surfaces"] == 2
    assert summary["form_factors"]["backend"] in ("hemicube", "raycast")
    assert summary["form_factors"]["renderer"]
    assert summary["solver"]["iterations"] >= 1 and summary["solver"]["converged"]
    for stage in ("meshing", "form_factors", "solve", "export"):
        assert summary["timings"][stage] >= 0
    e = summary["energy"]
    assert e["emitted_lm"] == pytest.approx(1000.0)     # 1 m2 at 1000 lm/m2
    assert abs(e["relative_residual"]) < 0.02


FURNACE = """
[materials.glow]
reflectance = 0.5
emittance = 100
[[surfaces]]
box = { min = [0, 0, 0], max = [3, 2, 2.5] }
material = "glow"
[[surfaces]]
box = { min = [1, 0.6, 0], max = [1.8, 1.2, 0.9] }
facing = "outward"
material = "glow"
[solve]
preset = "draft"
"""


def test_solve_of_a_furnace_writes_its_closed_form(tmp_path):
    """A closed room (with a box in it) whose every surface emits E = 100 lm/m2 and reflects
    rho = 0.5: every visible element sees only emitting, reflecting surfaces, so H = B and
    B = E + rho B gives B = E / (1 - rho) = 200 lm/m2, H = 200 lux and L = 200 / pi cd/m2 on
    every element, independently of the form factors. The files the command writes carry
    those values (within 0.1 %: the solver's tolerance; measured 2.7e-5 at worst)."""
    import pyvista as pv

    path = tmp_path / "furnace.toml"
    path.write_text(FURNACE)
    out = tmp_path / "out"
    summary = solve(path, out)
    mesh = pv.read(out / "solution.vtp")
    seen = ~np.load(out / "solution.npz")["hidden"]  # the floor under the box, its bottom
    assert 0.9 * mesh.n_cells < seen.sum() < mesh.n_cells
    for name, want in (("radiosity", 200.0), ("irradiance", 200.0), ("illuminance", 200.0),
                       ("luminance", 200.0 / np.pi)):
        np.testing.assert_allclose(mesh.cell_data[name][seen], want, rtol=1e-3, err_msg=name)
    # emitted by the visible surfaces: the room, the box, less the box's bottom and the floor
    # under it (hidden): 100 (37 + 3.48 - 2 * 0.48) lm
    assert summary["energy"]["emitted_lm"] == pytest.approx(3952.0, rel=1e-9)


def test_export_formats(room, tmp_path):
    import pyvista as pv
    import trimesh

    out = tmp_path / "out"
    summary = solve(room, out)
    n = summary["counts"]["elements"]
    for suffix in ("vtp", "vtk", "vtu"):
        target = tmp_path / f"room.{suffix}"
        proc = run_cli("export", out, "-o", target)
        assert proc.returncode == 0, proc.stderr
        mesh = pv.read(target)
        assert mesh.n_cells == n and "radiosity" in mesh.cell_data
    for suffix in ("glb", "ply"):
        target = tmp_path / f"room.{suffix}"
        assert run_cli("export", out, "-o", target).returncode == 0
        # the .glb's material is unlit; trimesh keeps COLOR_0 as vertex colours without it
        loaded = trimesh.load(target, force="mesh", skip_materials=True)
        assert len(loaded.faces) >= n
        if suffix == "glb":  # COLOR_0: linear floats (glTF's rule), read back as a vertex attribute
            (part,) = trimesh.load(target).geometry.values()
            colors = np.asarray(part.visual.vertex_attributes["color"])
            assert 0.1 < colors[:, :3].max() <= 1.0   # lit, not black
        else:  # PLY: sRGB bytes
            assert loaded.visual.vertex_colors[:, :3].max() > 100


def test_cache_reuses_form_factors_when_only_materials_change(room, tmp_path):
    cache = {"RADIOSITY_CACHE": str(tmp_path / "ffcache")}
    first = solve(room, tmp_path / "a", env=cache)
    assert first["form_factors"]["cached"] is False
    text = room.read_text().replace("reflectance = 0.6", "reflectance = 0.3").replace(
        "emittance = 1000", "emittance = 2000")
    room.write_text(text)
    second = solve(room, tmp_path / "b", env=cache)
    assert second["form_factors"]["cached"] is True
    assert second["form_factors"]["cache_key"] == first["form_factors"]["cache_key"]
    assert second["energy"]["emitted_lm"] == pytest.approx(2000.0)
    # a geometry change misses the cache
    room.write_text(text.replace("max = [3, 2, 2.5]", "max = [3, 2, 2.6]"))
    third = solve(room, tmp_path / "c", env=cache)
    assert third["form_factors"]["cached"] is False


def test_hemicube_on_egl(room, tmp_path):
    s = solve(room, tmp_path / "out", "--backend", "hemicube", "--no-cache")
    assert s["form_factors"]["backend"] == "hemicube"
    assert "via egl" in s["form_factors"]["renderer"]


def _osmesa_missing() -> str | None:
    """Why the OSMesa context cannot be tried here, or None (CI installs libosmesa6)."""
    import ctypes.util
    import importlib.util

    if ctypes.util.find_library("OSMesa") is None:
        return "Debian's libosmesa6 (libOSMesa.so) is not installed: apt-get install libosmesa6"
    if importlib.util.find_spec("OpenGL") is None:
        return "PyOpenGL is not installed"
    return None


@pytest.mark.skipif(_osmesa_missing() is not None, reason=str(_osmesa_missing()))
def test_hemicube_on_osmesa(room, tmp_path):
    s = solve(room, tmp_path / "out", "--backend", "hemicube", "--no-cache",
              env={"RADIOSITY_GL": "osmesa"})
    assert "via osmesa" in s["form_factors"]["renderer"]
    ref = solve(room, tmp_path / "ref", "--backend", "hemicube", "--no-cache")
    a = np.load(tmp_path / "out" / "solution.npz")["radiosity"]
    b = np.load(tmp_path / "ref" / "solution.npz")["radiosity"]
    assert np.allclose(a, b, rtol=1e-4)   # same rasterizer behind both: same answer


@pytest.fixture
def gl_probe(monkeypatch):
    """Replace the GL context factory: gl_probe(None) makes it fail as on a machine without any
    GL, gl_probe("NAME") makes it return a context whose renderer is NAME. The probe's cache
    is cleared before and after."""
    from radiosity import formfactors
    from radiosity.scene.errors import BackendUnavailable
    from radiosity.formfactors import glcontext

    class FakeContext:
        def __init__(self, name):
            self.info = {"GL_RENDERER": name, "GL_VERSION": "4.6"}

        def release(self):
            pass

    def use(name):
        def create_context(prefer=None):
            if name is None:
                raise BackendUnavailable("no OpenGL context: egl: test; osmesa: test")
            return FakeContext(name), "egl"

        monkeypatch.setattr(glcontext, "create_context", create_context)
        formfactors.probe_renderer.cache_clear()

    yield use
    formfactors.probe_renderer.cache_clear()


def test_raycast_when_no_gl_context(room, tmp_path, gl_probe):
    from radiosity.formfactors import choose_backend, compute_form_factors, probe_renderer
    from radiosity.mesh.build import build_mesh
    from radiosity.pipeline import scene_settings
    from radiosity.scene.load import load_scene

    scene = load_scene(room)
    st = scene_settings(scene)
    mesh = build_mesh(scene, st.max_patch_area, st.max_element_area)
    # a GPU's renderer would take the hemicube: the rule does look at the probe
    gl_probe("NVIDIA H100 PCIe/PCIe/SSE2")
    assert choose_backend(probe_renderer()[0]) == "hemicube"
    # no context at all: auto must fall back to ray casting, and really compute
    gl_probe(None)
    assert probe_renderer() == (None, None)
    ff = compute_form_factors(mesh, st, backend="auto", workers=1)
    assert ff.backend == "raycast" and "Embree" in ff.renderer
    assert ff.matrix.nnz > 0


def test_hemicube_without_gl_says_what_to_install(room, tmp_path):
    proc = run_cli("solve", room, "-o", tmp_path / "x", "--backend", "hemicube", "-q", "--no-cache",
                   env={"RADIOSITY_GL": "none"})
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "internal error" not in lines[0]
    assert "OpenGL" in lines[0] and "apt-get install libosmesa6" in lines[0]
    assert "--backend raycast" in lines[0]


def test_sample_rooms_load():
    from radiosity.mesh.build import build_mesh
    from radiosity.pipeline import scene_settings
    from radiosity.scene.load import load_scene

    for name in ("office", "cornell_box"):
        scene = load_scene(ROOT / "sample_rooms" / name / "scene.toml")
        st = scene_settings(scene)
        mesh = build_mesh(scene, st.max_patch_area, st.max_element_area)
        assert 200 < mesh.n_patches < 2000
