"""Radiance scene files imported as surfaces (`radiosity.scene.exchange.radiance`): geometry and
materials against closed forms and Radiance's own relations, the office against its TOML twin,
and bad input."""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from radiosity.scene.errors import InputError
from radiosity.scene.exchange.radiance import SEGMENTS
from raytrace.optics.colour import RADIANCE_EFFICACY as EFFICACY
from radiosity.scene.geometry import polygon_normal_area
from radiosity.scene.load import load_scene

OFFICE = Path(__file__).resolve().parents[1] / "sample_rooms" / "office" / "scene.toml"


def _scene(tmp_path, rad_text, extra="", entry=""):
    (tmp_path / "room.rad").write_text(rad_text)
    (tmp_path / "scene.toml").write_text(
        f'[[surfaces]]\nradiance = "room.rad"\n{entry}\n'
        '[[luminaires]]\nposition = [0.5, 0.5, 2]\nintensity = 100\n' + extra)
    return load_scene(tmp_path / "scene.toml")


def _area_by_material(scene):
    out = {}
    for s in scene.surfaces:
        for p, i in zip(s.polygons, s.material_ids):
            name = scene.materials[int(i)].name
            out[name] = out.get(name, 0.0) + polygon_normal_area(p)[1]
    return out


def test_primitives_tessellate_to_the_inscribed_polygon_areas(tmp_path):
    """A ring, a sphere, a cylinder and a cone against the closed-form areas of their
    tessellations (inscribed regular N-gons, N = SEGMENTS)."""
    rad = """void plastic a 0 0 5 .5 .5 .5 0 0
void plastic b 0 0 5 .5 .5 .5 0 0
void plastic c 0 0 5 .5 .5 .5 0 0
void plastic d 0 0 5 .5 .5 .5 0 0
a ring r 0 0 8  1 1 1  0 0 1  0.2 0.5
b cylinder cy 0 0 7  0 0 0  0 0 2  0.3
c cone co 0 0 8  3 0 0  3 0 1  0.4 0.1
d sphere s 0 0 4  5 5 1  0.5
"""
    scene = _scene(tmp_path, rad)
    area = _area_by_material(scene)
    n = SEGMENTS
    ngon = lambda r: 0.5 * n * r * r * math.sin(2 * math.pi / n)  # noqa: E731
    assert area["a"] == pytest.approx(ngon(0.5) - ngon(0.2), rel=1e-9)
    side = 2 * 0.3 * math.sin(math.pi / n)  # a chord
    assert area["b"] == pytest.approx(n * side * 2.0, rel=1e-9)
    # cone: N isosceles trapezoids between chords of the two circles
    c0, c1 = 2 * 0.4 * math.sin(math.pi / n), 2 * 0.1 * math.sin(math.pi / n)
    apothem = lambda r: r * math.cos(math.pi / n)  # noqa: E731
    slant = math.hypot(1.0, apothem(0.4) - apothem(0.1))
    assert area["c"] == pytest.approx(n * 0.5 * (c0 + c1) * slant, rel=1e-9)
    # sphere: 4 pi r^2 within the tessellation's error (N = 24: about 1.5 %)
    assert area["d"] == pytest.approx(4 * math.pi * 0.25, rel=0.03)
    assert area["d"] < 4 * math.pi * 0.25
    # outward: the sphere's facets face away from its centre
    s = scene.surfaces[0]
    for p, i in zip(s.polygons, s.material_ids):
        if scene.materials[int(i)].name == "d":
            nrm, _ = polygon_normal_area(p)
            assert nrm @ (p.mean(axis=0) - [5, 5, 1]) > 0


def test_materials_map_as_radiance_defines_them(tmp_path):
    rad = """void plastic pl 0 0 5 .6 .4 .2 .05 .1
void metal me 0 0 5 .8 .6 .4 .9 .02
void glass gl 0 0 3 .96 .9 .8
void mirror mi 0 0 3 .9 .9 .9
void light li 0 0 3 2 3 4
void alias al pl
pl polygon p1 0 0 9 0 0 0 1 0 0 0 1 0
me polygon p2 0 0 9 0 0 1 1 0 1 0 1 1
gl polygon p3 0 0 9 0 0 2 1 0 2 0 1 2
mi polygon p4 0 0 9 0 0 3 1 0 3 0 1 3
li polygon p5 0 0 9 0 0 4 1 0 4 0 1 4
al polygon p6 0 0 9 0 0 5 1 0 5 0 1 5
"""
    scene = _scene(tmp_path, rad)
    m = {x.name: x for x in scene.materials}
    np.testing.assert_allclose(m["pl"].reflectance, np.array([.6, .4, .2]) * 0.95)
    np.testing.assert_allclose(m["pl"].specular, 0.05)
    assert m["pl"].roughness == pytest.approx(0.1)
    np.testing.assert_allclose(m["me"].reflectance, np.array([.8, .6, .4]) * 0.1)
    np.testing.assert_allclose(m["me"].specular, np.array([.8, .6, .4]) * 0.9)
    np.testing.assert_allclose(m["mi"].specular, 0.9)
    np.testing.assert_allclose(m["li"].emittance, math.pi * EFFICACY * np.array([2, 3, 4]))
    assert "al" not in m  # an alias is its material
    # glass: Radiance's transmissivity tn relates to the normal transmittance Tn of the pane by
    # tn = (sqrt(.8402528435 + .0072522239 Tn^2) - .9166530661) / .0036261119 / Tn (its manual);
    # the pane's slab law with the imported internal transmittance gives that Tn back
    from raytrace.optics.fresnel import slab

    tn = m["gl"].transmittance
    assert m["gl"].ior == pytest.approx(1.52)
    _, T = slab(1.0, 1.52, tn)
    radiance_tn = (np.sqrt(.8402528435 + .0072522239 * T**2) - .9166530661) / .0036261119 / T
    np.testing.assert_allclose(radiance_tn, tn, rtol=2e-3)


def test_inline_xform_and_genbox_are_read(tmp_path):
    (tmp_path / "part.rad").write_text("void plastic w 0 0 5 .5 .5 .5 0 0\n"
                                       "w polygon q 0 0 12 0 0 0 1 0 0 1 1 0 0 1 0\n")
    rad = "!xform -t 2 3 4 part.rad\n!genbox w box 1 2 3\n"
    scene = _scene(tmp_path, rad)
    polys = scene.surfaces[0].polygons
    assert any(np.allclose(p.min(axis=0), [2, 3, 4]) for p in polys)
    area = sum(polygon_normal_area(p)[1] for p in polys)
    assert area == pytest.approx(1 + 2 * (1 * 2 + 2 * 3 + 1 * 3))


def test_a_window_cut_with_a_seam_keeps_the_wall_area(tmp_path):
    """A wall with a hole drawn as one outline with a seam: the wall's area is the outer
    rectangle less the hole."""
    rad = """void plastic w 0 0 5 .5 .5 .5 0 0
w polygon wall 0 0 30
 0 0 0  4 0 0  4 0 3  0 0 3  0 0 0
 1 0 1  1 0 2  3 0 2  3 0 1  1 0 1
"""
    scene = _scene(tmp_path, rad)
    assert _area_by_material(scene)["w"] == pytest.approx(12 - 2, rel=1e-9)


def test_mesh_primitive_reads_the_obj_it_was_compiled_from(tmp_path):
    pyradiance = pytest.importorskip("pyradiance", reason="needs Radiance's obj2mesh")

    obj2mesh = Path(pyradiance.__file__).parent / "bin" / "obj2mesh"
    src = OFFICE.parent / "furniture.obj"
    shutil.copy(src, tmp_path / "furniture.obj")
    shutil.copy(OFFICE.parent / "furniture.mtl", tmp_path / "furniture.mtl")
    subprocess.run([str(obj2mesh), "furniture.obj", "furn.rtm"], cwd=tmp_path, check=True, capture_output=True)
    rad = "void plastic f 0 0 5 .5 .5 .5 0 0\nf mesh m 5 furn.rtm -t 0 0 1 0 0\n"
    scene = _scene(tmp_path, rad)
    import trimesh

    obj = trimesh.load(src, force="mesh")
    polys = scene.surfaces[0].polygons
    assert sum(polygon_normal_area(p)[1] for p in polys) == pytest.approx(obj.area, rel=1e-6)
    assert min(p[:, 2].min() for p in polys) == pytest.approx(obj.bounds[0, 2] + 1.0)


@pytest.mark.parametrize("text, line, what", [
    ("void plastic w 0 0 5 .5 .5 .5 0 0\nw torus t 0 0 4 0 0 0 1\n", 2, "torus"),
    ("void plastic w 0 0 5 .5 .5 .5 0 0\nw polygon t 0 0 6 0 0 0 1 0 0\n", 2, "3 x k"),
    ("void plastic w 0 0 4 .5 .5 .5 0\n", 1, "needs 5 real"),
    ("w polygon t 0 0 9 0 0 0 1 0 0 0 1 0\n", 1, "not defined"),
    ("void brightfunc b 2 x y.cal 0 0\nb plastic w 0 0 5 .5 .5 .5 0 0\nw polygon t 0 0 9 0 0 0 1 0 0 0 1 0\n", 1, "brightfunc"),
    ("void plastic w 0 0 5 1 1 1 0 0\nw polygon t 0 0 9 0 0 0 1 0 0 0 1 0\n", None, "reflectance"),
    ("void plastic w 0 0 5 .5 .5 .5 0 0\nw polygon t 0 0 9 0 0 0 1 0 0 0 1 x\n", 2, "not a number"),
    ("!rm -rf /\n", 1, "not run"),
])
def test_bad_radiance_input_names_the_file_and_line(tmp_path, text, line, what):
    with pytest.raises(InputError) as e:
        _scene(tmp_path, text)
    msg = e.value.one_line()
    assert "room.rad" in msg and what in msg
    if line is not None:
        assert f"line {line}" in msg


def test_skip_leaves_out_a_primitive_or_a_pattern(tmp_path):
    text = ("void brightfunc b 2 x y.cal 0 0\nb plastic w 0 0 5 .5 .5 .5 0 0\n"
            "w polygon t 0 0 9 0 0 0 1 0 0 0 1 0\nw torus q 0 0 4 0 0 0 1\n")
    scene = _scene(tmp_path, text, entry='skip = ["brightfunc", "torus"]')
    assert len(scene.surfaces[0].polygons) == 1
    np.testing.assert_allclose(scene.materials[0].reflectance, 0.5)


def test_cli_reports_a_bad_rad_file_in_one_line(tmp_path):
    (tmp_path / "room.rad").write_text("void plastic w 0 0 5 .5 .5 .5 0 0\nw torus t 0 0 4 0 0 0 1\n")
    (tmp_path / "scene.toml").write_text('[[surfaces]]\nradiance = "room.rad"\n'
                                         '[[luminaires]]\nposition = [0, 0, 1]\nintensity = 1\n')
    from conftest import run_cli

    done = run_cli("solve", tmp_path / "scene.toml", "-o", tmp_path / "out")
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "room.rad" in lines[0] and "line 2" in lines[0]


def write_office_rad(scene, path: Path):
    """The office's surfaces as Radiance polygons (plastic; the panels as illum with their
    exitance as radiance / 179 / pi and the panel's reflectance as the alternate material)."""
    lines = []
    for m in scene.materials:
        lines.append(f"void plastic {m.name} 0 0 5 {' '.join(f'{x:.9g}' for x in m.reflectance)} 0 0")
        if np.any(m.emittance > 0):
            L = m.emittance / math.pi / EFFICACY
            lines.append(f"void illum {m.name}_e 1 {m.name} 0 3 {' '.join(f'{x:.12g}' for x in L)}")
    for s in scene.surfaces:
        for k, (p, i) in enumerate(zip(s.polygons, s.material_ids)):
            m = scene.materials[int(i)]
            mod = f"{m.name}_e" if np.any(m.emittance > 0) else m.name
            lines.append(f"{mod} polygon s{s.index}_{k} 0 0 {3 * len(p)} " + " ".join(f"{x:.12g}" for x in p.ravel()))
    path.write_text("\n".join(lines) + "\n")


def test_the_office_as_a_rad_file_gives_the_same_workplane(tmp_path):
    """The office's geometry and materials written as .rad and imported (luminaires, grids and
    settings from TOML) give the TOML office's work-plane grid within 0.5 % at every point."""
    import tomllib

    from radiosity.pipeline import analyze_scene

    office = load_scene(OFFICE)
    write_office_rad(office, tmp_path / "office.rad")
    data = tomllib.loads(OFFICE.read_text())
    keep = [t for t in OFFICE.read_text().split("\n[[") if t.startswith("luminaires]]")]
    text = ('[[surfaces]]\nradiance = "office.rad"\n\n'
            + "".join("[[" + t.split("\n[", 1)[0] + "\n" for t in keep)
            + '[[grids]]\nname = "workplane"\nheight = 0.8\nspacing = 0.5\nmargin = 0.5\n'
            + '[solve]\npreset = "draft"\n')
    for lum in office.luminaires:
        shutil.copy(lum.photometry, tmp_path / lum.photometry.name)
    (tmp_path / "scene.toml").write_text(text)
    imported = load_scene(tmp_path / "scene.toml")
    assert len(imported.luminaires) == len(data["luminaires"])
    base_text = OFFICE.read_text().split("[[grids]]")[0] + (
        '[[grids]]\nname = "workplane"\nheight = 0.8\nspacing = 0.5\nmargin = 0.5\n[solve]\npreset = "draft"\n')
    for f in OFFICE.parent.iterdir():
        shutil.copy(f, tmp_path / f.name) if f.name != "scene.toml" else None
    (tmp_path / "base.toml").write_text(base_text)
    base = load_scene(tmp_path / "base.toml")
    a = analyze_scene(base, tmp_path / "a", use_cache=False)
    b = analyze_scene(imported, tmp_path / "b", use_cache=False)
    ea = np.loadtxt(tmp_path / "a" / "grids" / "workplane.csv", delimiter=",", skiprows=1)[:, 3]
    eb = np.loadtxt(tmp_path / "b" / "grids" / "workplane.csv", delimiter=",", skiprows=1)[:, 3]
    assert a["grids"]["workplane"]["points"] == b["grids"]["workplane"]["points"]
    rel = np.abs(eb / ea - 1)
    assert rel.max() < 0.005, rel.max()
