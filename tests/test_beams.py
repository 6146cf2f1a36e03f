"""Beam tracing of caustic polygons (radiosity.transport.beams): a point source's light by way
of a planar mirror and through a pane, against independent integrations of the image-source
law over each element; occluders in the beam; the imprinted mesh; the outputs; a directional
source (the sun); a scene without specular materials traces nothing."""

import json

import numpy as np
import pytest
import shapely

from radiosity.mesh.build import build_mesh
from radiosity.mesh.caustic_imprints import caustic_imprints
from radiosity.pipeline import analyze_scene, scene_settings, solve_scene
from radiosity.scene.load import load_scene
from radiosity.transport import beams, caustic_output
from radiosity.transport.luminaires import element_points, make_sources
from raytrace.optics.fresnel import slab

#: element averages against the independent integration, at the 95th percentile (the issue's)
ELEMENT_TOLERANCE = 0.02
#: the caustic part alone, where it is exact by construction (polygon integration)
CAUSTIC_TOLERANCE = 1e-3
#: the element quadrature against one 8 times finer (the docstring's figure is 1e-5)
QUADRATURE_TOLERANCE = 1e-5

I0 = 100.0
LAMP = np.array([1.0, 2.0, 1.0])
IMAGE = LAMP * np.array([-1, 1, 1])    # in the mirror x = 0
MIRROR_Y, MIRROR_Z = (1.0, 3.0), (0.3, 1.5)
MIRROR_SCENE = f"""
[materials.floor]
reflectance = 0.0
[materials.mirror]
specular = 0.9
[[surfaces]]
name = "floor"
polygon = [[0, 0, 0], [4, 0, 0], [4, 4, 0], [0, 4, 0]]
material = "floor"
[[surfaces]]
name = "mirror"
polygon = [[0, 1, 0.3], [0, 3, 0.3], [0, 3, 1.5], [0, 1, 1.5]]
material = "mirror"
[[luminaires]]
name = "bulb"
position = {LAMP.tolist()}
intensity = {I0}
[solve]
backend = "raycast"
rays = 64
max_patch_area = 0.16
max_element_area = 0.04
"""
PLATE = "[[1.6, 1.6, 0.4], [2.0, 1.6, 0.4], [2.0, 2.4, 0.4], [1.6, 2.4, 0.4]]"


def _imprinted_mesh(scene):
    """The mesh the solve builds: the caustic polygons' edges imprinted."""
    st = scene_settings(scene)
    trace, _ = beams.plan_beams(scene, make_sources(scene), st.specular_depth, st.specular_threshold)
    return build_mesh(scene, st.max_patch_area, st.max_element_area, imprints=caustic_imprints(trace))


def _fine_points(mesh, elems, n=16):
    """Midpoints of an n x n barycentric split of each element's triangles: (points (k, m, 3),
    weights (k, m)) summing to 1 per element (an independent midpoint rule)."""
    tris, owner = mesh.element_triangles()
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    up = (i + j) < n
    bu = np.concatenate([(i[up] + 1 / 3), (i[(i + j) < n - 1] + 2 / 3)]) / n
    bv = np.concatenate([(j[up] + 1 / 3), (j[(i + j) < n - 1] + 2 / 3)]) / n
    pts_all, w_all = [], []
    for e in elems:
        ts = tris[owner == e]
        a = 0.5 * np.linalg.norm(np.cross(ts[:, 1] - ts[:, 0], ts[:, 2] - ts[:, 0]), axis=1)
        p = ts[:, None, 0] + bu[None, :, None] * (ts[:, None, 1] - ts[:, None, 0]) \
            + bv[None, :, None] * (ts[:, None, 2] - ts[:, None, 0])
        w = np.repeat(a / a.sum() / len(bu), len(bu))
        pts_all.append(p.reshape(-1, 3))
        w_all.append(w)
    return np.stack(pts_all), np.stack(w_all)


def _segment_crosses(a, b, z, x_range, y_range):
    """(m,) bool: the segments a -> b (m, 3) cross the plane z = const inside the rectangle."""
    t = (z - a[..., 2]) / (b[..., 2] - a[..., 2])
    x = a[..., 0] + t * (b[..., 0] - a[..., 0])
    y = a[..., 1] + t * (b[..., 1] - a[..., 1])
    return (t > 0) & (t < 1) & (x > x_range[0]) & (x < x_range[1]) & (y > y_range[0]) & (y < y_range[1])


def _mirror_law(p, plate=False):
    """(direct, by way of the mirror) lux at floor points p (..., 3): I z / d^3 from the lamp
    and 0.9 I z / d^3 from its image where the path crosses the mirror's outline (and, with
    the plate, neither where a leg crosses it)."""
    d1 = np.linalg.norm(p - LAMP, axis=-1)
    d2 = np.linalg.norm(p - IMAGE, axis=-1)
    s = -IMAGE[0] / (p[..., 0] - IMAGE[0])                   # where image -> p meets x = 0
    y = IMAGE[1] + s * (p[..., 1] - IMAGE[1])
    z = IMAGE[2] + s * (p[..., 2] - IMAGE[2])
    seen = (y > MIRROR_Y[0]) & (y < MIRROR_Y[1]) & (z > MIRROR_Z[0]) & (z < MIRROR_Z[1])
    direct = I0 * LAMP[2] / d1 ** 3
    via = 0.9 * I0 * IMAGE[2] / d2 ** 3 * seen
    if plate:
        on_mirror = np.stack([np.zeros_like(y), y, z], axis=-1)
        rng = ((1.6, 2.0), (1.6, 2.4))
        direct = direct * ~_segment_crosses(p, np.broadcast_to(LAMP, p.shape), 0.4, *rng)
        via = via * ~_segment_crosses(p, on_mirror, 0.4, *rng) \
            * ~_segment_crosses(on_mirror, np.broadcast_to(LAMP, p.shape), 0.4, *rng)
    return direct, via


@pytest.fixture(scope="module")
def mirror_solution(tmp_path_factory):
    path = tmp_path_factory.mktemp("mirror") / "scene.toml"
    path.write_text(MIRROR_SCENE)
    scene = load_scene(path)
    return scene, solve_scene(scene, scene_settings(scene), workers=1, use_cache=False)


def test_point_source_beside_a_mirror_gives_exact_element_averages(mirror_solution):
    scene, sol = mirror_solution
    assert "caustic_beams" in sol.summary["stages"]["ran"]
    info = sol.summary["caustic_beams"]
    assert info["polygons"] == 1 and info["beams"] == 1
    floor = np.nonzero(sol.surface_id == 0)[0]
    st = scene_settings(scene)
    mesh = _imprinted_mesh(scene)
    assert mesh.n_elements == len(sol.area)
    pts, w = _fine_points(mesh, floor)
    direct, via = _mirror_law(pts)
    ref_direct = (direct * w).sum(axis=1)
    ref_via = (via * w).sum(axis=1)
    got = sol.irradiance[floor, 1]
    err = np.abs(got / (ref_direct + ref_via) - 1)
    assert np.quantile(err, 0.95) < ELEMENT_TOLERANCE, np.quantile(err, 0.95)
    # the elements at the edge of the reflected patch: lit, with an unlit point just outside
    lit = ref_via > 0
    grow = sol.centroid[floor][:, None] + 1.1 * (pts - sol.centroid[floor][:, None])
    edge = lit & np.any(_mirror_law(grow)[1] == 0, axis=1)
    assert edge.sum() >= 10
    assert np.quantile(err[edge], 0.95) < ELEMENT_TOLERANCE, np.quantile(err[edge], 0.95)
    # the part by way of the mirror is Solution.caustic, exact; direct is the straight part
    np.testing.assert_allclose(sol.caustic[floor], ref_via, rtol=CAUSTIC_TOLERANCE, atol=1e-9 * ref_via.max())
    assert np.abs(sol.direct[floor, 1] / ref_direct - 1).max() < ELEMENT_TOLERANCE
    # the imprints: no floor element straddles the patch's edge (each is wholly lit or dark)
    frac = (w * (via > 0)).sum(axis=1)
    assert np.all((frac < 1e-9) | (frac > 1 - 1e-9))
    # the method this replaces (the image source at 2 x 2 points per element on a mesh without
    # the imprints) misses the tolerance at the patch's edge: the test can tell them apart
    plain = build_mesh(scene, st.max_patch_area, st.max_element_area)
    pf = np.nonzero(plain.elem_surface == 0)[0]
    sp, k = element_points(plain)
    old = _mirror_law(sp)[1].reshape(-1, k).mean(axis=1)[pf]
    ppts, pw = _fine_points(plain, pf)
    exact = (_mirror_law(ppts)[1] * pw).sum(axis=1)
    straddle = ((pw * (_mirror_law(ppts)[1] > 0)).sum(axis=1) > 0.01) & (exact < 0.99 * exact.max())
    worst = np.abs(old[straddle] - exact[straddle]) / (_mirror_law(ppts)[0] * pw).sum(axis=1)[straddle]
    assert worst.max() > ELEMENT_TOLERANCE


def test_element_quadrature_converges(mirror_solution, monkeypatch):
    scene, _ = mirror_solution
    trace, _ = beams.plan_beams(scene, make_sources(scene), 4, 1e-3)
    st = scene_settings(scene)
    mesh = build_mesh(scene, st.max_patch_area, 0.5)                 # big elements
    hidden = np.zeros(mesh.n_elements, bool)
    coarse = caustic_output.element_caustic(mesh, trace, hidden)
    monkeypatch.setattr(caustic_output, "QUADRATURE_SPAN", caustic_output.QUADRATURE_SPAN / 8)
    fine = caustic_output.element_caustic(mesh, trace, hidden)
    lit = fine[0] > 0
    assert lit.sum() > 5
    assert np.abs(coarse[0][lit] / fine[0][lit] - 1).max() < QUADRATURE_TOLERANCE


def test_occluder_in_the_beam_casts_its_shadow_in_the_patch(write_scene):
    scene = load_scene(write_scene(MIRROR_SCENE + f"""
[materials.plate]
reflectance = 0.0
[[surfaces]]
name = "plate"
polygon = {PLATE}
material = "plate"
"""))
    sol = solve_scene(scene, scene_settings(scene), workers=1, use_cache=False)
    floor = np.nonzero(sol.surface_id == 0)[0]
    mesh = _imprinted_mesh(scene)
    pts, w = _fine_points(mesh, floor)
    ref = (_mirror_law(pts, plate=True)[1] * w).sum(axis=1)
    unshaded = (_mirror_law(pts)[1] * w).sum(axis=1)
    shadow = (unshaded > 0) & (ref < 1e-9 * unshaded.max())
    assert shadow.sum() >= 3                                  # the plate's shadow in the patch
    assert np.all(sol.caustic[floor][shadow] < 1e-9 * unshaded.max())
    lit = ref > 0
    err = np.abs(sol.caustic[floor][lit] / ref[lit] - 1)
    assert np.quantile(err, 0.95) < ELEMENT_TOLERANCE, np.quantile(err, 0.95)
    # the plate's top receives its own caustic polygon (the reflected beam meets it first)
    assert sol.summary["caustic_beams"]["polygons"] == 2


PANE_SCENE = """
[materials.floor]
reflectance = 0.0
[materials.glass]
transmittance = 1.0
ior = 1.5
[[surfaces]]
name = "floor"
polygon = [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]
material = "floor"
[[surfaces]]
name = "pane"
polygon = [[-3, -3, 0.5], [-3, 3, 0.5], [3, 3, 0.5], [3, -3, 0.5]]   # facing down
material = "glass"
[[luminaires]]
name = "bulb"
position = [0, 0, 1.5]
intensity = 100
[[grids]]
name = "g"
origin = [-0.9, -0.9, 0.1]
u = [1.8, 0, 0]
v = [0, 1.8, 0]
spacing = 0.3
[solve]
backend = "raycast"
rays = 64
max_element_area = 0.04
"""


def _pane_law(p):
    """T(theta) I cos(theta) / d^2 at points p (..., 3) under the lamp at (0, 0, 1.5)."""
    v = np.array([0, 0, 1.5]) - p
    d = np.linalg.norm(v, axis=-1)
    cos = v[..., 2] / d
    return slab(cos, 1.5, 1.0)[1] * 100 * cos / d ** 2


def test_point_source_above_a_pane_gives_fresnel_transmitted_light(write_scene, tmp_path):
    scene = load_scene(write_scene(PANE_SCENE))
    out = tmp_path / "out"
    report = analyze_scene(scene, out, scene_settings(scene), workers=1, use_cache=False)
    sol_summary = json.loads((out / "summary.json").read_text())
    assert sol_summary["caustic_beams"]["polygons"] == 1        # the floor, through the pane
    from radiosity.results.solution import Solution

    sol = Solution.load(out)
    floor = np.nonzero(sol.surface_id == 0)[0]
    st = scene_settings(scene)
    mesh = build_mesh(scene, st.max_patch_area, st.max_element_area)
    pts, w = _fine_points(mesh, floor)
    ref = (_pane_law(pts) * w).sum(axis=1)
    np.testing.assert_allclose(sol.caustic[floor], ref, rtol=CAUSTIC_TOLERANCE)
    np.testing.assert_allclose(sol.irradiance[floor, 1], ref, rtol=CAUSTIC_TOLERANCE)
    assert np.all(sol.direct[floor] == 0)                        # the pane shadows straight light
    # the sensor grid: the caustic column is the closed form at each point, direct is 0
    rows = np.loadtxt(out / "grids" / "g.csv", delimiter=",", skiprows=1)
    header = (out / "grids" / "g.csv").read_text().splitlines()[0].split(",")
    col = {h: i for i, h in enumerate(header)}
    np.testing.assert_allclose(rows[:, col["caustic"]], _pane_law(rows[:, :3]), rtol=1e-5)
    assert np.all(rows[:, col["direct"]] == 0)
    g = report["grids"]["g"]
    assert g["caustic_avg"] == pytest.approx(_pane_law(rows[:, :3]).mean(), rel=1e-5)
    # without Fresnel's loss it would be about 8 % more: the law is T's, not 1's
    assert g["caustic_avg"] < 0.95 * (100 * 1.4 / np.linalg.norm(rows[:, :3] - [0, 0, 1.5], axis=1) ** 3).mean()
    # OUT/caustics.vtp, written with the set: irradiance at each cell's centroid, the source
    import pyvista as pv

    vtp = pv.read(out / "caustics.vtp")
    assert vtp.n_cells >= 1
    assert list(vtp.field_data["source_names"]) == ["bulb"]
    assert str(vtp.field_data["run_id"][0]) == sol_summary["run_id"]
    centres = vtp.cell_centers().points
    np.testing.assert_allclose(vtp.cell_data["irradiance"], _pane_law(centres), rtol=1e-9)
    assert np.all(vtp.cell_data["source"] == 0)


def test_directional_source_through_a_pane():
    """The sun (a `DirectionalSource`) through a horizontal pane: a parallel beam whose patch on
    the floor is the pane's outline shifted along the sun's direction, at E_n cos T(theta)."""
    from radiosity.scene.geometry import plane_frame, polygon_normal_area, to_plane

    def poly(i, pts, kind, ior=1.5, tau=1.0):
        pts = np.asarray(pts, float)
        n, _ = polygon_normal_area(pts)
        f = plane_frame(pts, n)
        return beams.Polygon(i, pts, n, f, shapely.Polygon(to_plane(pts, f)), kind, 0.0, ior, tau)

    floor = poly(0, [[-3, -3, 0], [3, -3, 0], [3, 3, 0], [-3, 3, 0]], 0)
    pane = poly(1, [[-0.5, -0.5, 1], [0.5, -0.5, 1], [0.5, 0.5, 1], [-0.5, 0.5, 1]], 2, tau=0.9)
    d = np.array([0.6, 0.0, -0.8])
    sun = beams.DirectionalSource(d, 80000.0)
    trace = beams.trace_beams([floor, pane], [sun], depth=4, threshold=1e-3)
    (c,) = trace.caustics
    # (in the floor's frame: origin at its first corner (-3, -3), axes x and y)
    shifted = shapely.box(-0.5 + 0.75 + 3, -0.5 + 3, 0.5 + 0.75 + 3, 0.5 + 3)
    assert c.region.symmetric_difference(shifted).area < 1e-12
    E = 80000 * 0.8 * slab(0.8, 1.5, 0.9)[1]
    flux = caustic_output.caustic_flux(trace)
    assert flux[0] == pytest.approx(E * 1.0, rel=1e-12)         # 1 m2 of patch, parallel light
    # a point in the patch, one outside, one under the patch's edge in the shade of nothing
    pts = np.array([[0.75, 0.0, 0.0], [-0.6, 0.0, 0.0], [0.75, 0.0, 0.5]])
    from raytrace.intersect import Intersector

    engine = Intersector(np.array([[[-3, -3, 0], [3, -3, 0], [3, 3, 0]], [[-3, -3, 0], [3, 3, 0], [-3, 3, 0]]], float))
    got = beams.caustic_at_points(trace, pts, np.tile([0, 0, 1.0], (3, 1)), engine, 1e-6)[0]
    np.testing.assert_allclose(got, [E, 0.0, E], rtol=1e-12)


def test_scene_without_specular_materials_traces_nothing(write_scene, tmp_path):
    scene = load_scene(write_scene(MIRROR_SCENE.replace("specular = 0.9", "reflectance = 0.3")))
    sol = solve_scene(scene, scene_settings(scene), workers=1, use_cache=False)
    assert "caustic_beams" not in sol.summary["stages"]["ran"]
    assert sol.summary["stages"]["skipped"]["caustic_beams"] == "no mirror or pane in the scene"
    assert not sol.caustic.any() and not sol.outputs
    # and at specular_depth 0 the mirror is traced by no beam
    from dataclasses import replace

    mirror = load_scene(write_scene(MIRROR_SCENE, name="mirror.toml"))
    sol0 = solve_scene(mirror, replace(scene_settings(mirror), specular_depth=0), workers=1, use_cache=False)
    assert sol0.summary["stages"]["skipped"]["caustic_beams"] == "specular_depth is 0"
    assert not sol0.caustic.any()


CORNER_SCENE = """
[materials.floor]
reflectance = 0.0
[materials.mirror]
specular = 0.9
[[surfaces]]
name = "floor"
polygon = [[0, 0, 0], [4, 0, 0], [4, 4, 0], [0, 4, 0]]
material = "floor"
[[surfaces]]
name = "mirror x=0"
polygon = [[0, 0, 0], [0, 4, 0], [0, 4, 2], [0, 0, 2]]
material = "mirror"
[[surfaces]]
name = "mirror y=0"
polygon = [[0, 0, 0], [0, 0, 2], [4, 0, 2], [4, 0, 0]]
material = "mirror"
[[luminaires]]
name = "bulb"
position = [1.0, 1.5, 1.0]
intensity = 100
[solve]
max_patch_area = 0.16
max_element_area = 0.09
"""


@pytest.mark.parametrize("depth", [1, 2])
def test_corner_reflector_chains_to_the_depth(write_scene, depth):
    """Two mirrors at right angles (a corner reflector): every floor point of the quadrant sees
    the lamp, its two images (0.9 each) and, from depth 2 on, the double image (0.81) through
    one or the other order of the mirrors (the two beams' caustic polygons tile the floor)."""
    scene = load_scene(write_scene(CORNER_SCENE))
    st = scene_settings(scene)
    trace, _ = beams.plan_beams(scene, make_sources(scene), depth, st.specular_threshold)
    assert max(b.depth for b in trace.beams) == depth
    mesh = build_mesh(scene, st.max_patch_area, st.max_element_area, imprints=caustic_imprints(trace))
    floor = np.nonzero(mesh.elem_surface == 0)[0]
    got = caustic_output.element_caustic(mesh, trace, np.zeros(mesh.n_elements, bool))[0, floor]
    pts, w = _fine_points(mesh, floor, n=12)
    lamp = np.array([1.0, 1.5, 1.0])
    images = [(lamp * [-1, 1, 1], 0.9), (lamp * [1, -1, 1], 0.9)] + ([(lamp * [-1, -1, 1], 0.81)] if depth >= 2 else [])
    ref = sum(s * 100 * 1.0 / np.linalg.norm(pts - p, axis=-1) ** 3 for p, s in images)
    np.testing.assert_allclose(got, (ref * w).sum(axis=1), rtol=CAUSTIC_TOLERANCE)
