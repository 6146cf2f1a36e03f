"""Specular transfer: Wallace virtual mirrors (hemicube), Sillion ray trees (raycast), image
sources for luminaires, Fresnel panes; and scenes without mirrors skip all of it."""

import math

import numpy as np
import pytest

from radiosity.formfactors import compute_form_factors
from radiosity.formfactors.analytic import point_to_polygon
from radiosity.mesh.build import build_mesh
from radiosity.pipeline import scene_settings, solve_scene
from radiosity.scene.load import load_scene
from radiosity.scene.materials import specular_patches
from raytrace.optics.fresnel import slab

#: floor illuminance against direct + image source (area-averaged over the floor)
MIRROR_TOLERANCE = 0.02
#: Wallace (hemicube) against Sillion (ray trees) for a planar mirror
CROSS_TOLERANCE = 0.02
#: pane transmission against the Fresnel-weighted closed form
PANE_TOLERANCE = 0.02

PANEL = np.array([[0.8, 1.8, 1.0], [0.8, 2.2, 1.0], [1.2, 2.2, 1.0], [1.2, 1.8, 1.0]])
MIRROR_SCENE = """
[materials.floor]
reflectance = 0.0
[materials.mirror]
specular = 0.9
[materials.panel]
reflectance = 0.0
emittance = 1000
[[surfaces]]
name = "floor"
polygon = [[0, 0, 0], [4, 0, 0], [4, 4, 0], [0, 4, 0]]
material = "floor"
[[surfaces]]
name = "mirror"
polygon = [[0, 0, 0], [0, 4, 0], [0, 4, 2], [0, 0, 2]]
material = "mirror"
"""


def _floor_average(sol, values):
    fl = (sol.surface_id == 0) & ~sol.hidden
    return float((values[fl] * sol.area[fl]).sum() / sol.area[fl].sum())


@pytest.fixture(scope="module")
def mirror_panel(tmp_path_factory):
    path = tmp_path_factory.mktemp("m") / "scene.toml"
    path.write_text(MIRROR_SCENE + f"""
[[surfaces]]
name = "panel"
polygon = {PANEL.tolist()}
material = "panel"
""")
    scene = load_scene(path)
    out = {}
    for backend, extra in (("hemicube", {}), ("raycast", {"rays": 4096})):
        out[backend] = solve_scene(scene, scene_settings(scene, backend=backend, **extra), workers=1)
    return out


def _expected_floor(sol, with_mirror=True):
    fl = (sol.surface_id == 0) & ~sol.hidden
    p = sol.centroid[fl]
    n = np.tile([0, 0, 1.0], (len(p), 1))
    image = PANEL.copy()
    image[:, 0] *= -1
    image = image[::-1]                        # mirrored: still counter-clockwise facing down
    direct = point_to_polygon(p, n, PANEL)
    via = 0.9 * point_to_polygon(p, n, image)  # the mirror (x = 0, 0 <= z <= 2) covers the path
    f = direct + (via if with_mirror else 0.0)
    return float((1000 * f * sol.area[fl]).sum() / sol.area[fl].sum())


@pytest.mark.parametrize("backend", ["hemicube", "raycast"])
def test_mirror_adds_the_image_source(mirror_panel, backend):
    sol = mirror_panel[backend]
    assert sol.summary["form_factors"]["backend"] == backend
    assert "specular_transfer" in sol.summary["stages"]["ran"]
    got = _floor_average(sol, sol.irradiance[:, 1])
    exact = _expected_floor(sol)
    direct = _expected_floor(sol, with_mirror=False)
    assert abs(got / exact - 1) < MIRROR_TOLERANCE, (got, exact)
    # the mirror's share itself, not just the total, within the tolerance of the total
    assert abs((got - direct) - (exact - direct)) < MIRROR_TOLERANCE * exact


def test_wallace_and_sillion_agree(mirror_panel):
    a = _floor_average(mirror_panel["hemicube"], mirror_panel["hemicube"].irradiance[:, 1])
    b = _floor_average(mirror_panel["raycast"], mirror_panel["raycast"].irradiance[:, 1])
    assert abs(a / b - 1) < CROSS_TOLERANCE


def test_point_source_image_in_mirror(write_scene):
    L = np.array([1.0, 2.0, 1.5])
    scene = load_scene(write_scene(MIRROR_SCENE + f"""
[[luminaires]]
name = "bulb"
position = {L.tolist()}
intensity = 100
"""))
    sol = solve_scene(scene, scene_settings(scene, preset="draft"), workers=1)
    fl = sol.surface_id == 0
    # the element average of I cos / d^2 over 2 x 2 sample points: compare at those points
    from radiosity.transport.luminaires import element_points
    from radiosity.mesh.build import build_mesh

    st = scene_settings(scene, preset="draft")
    mesh = build_mesh(scene, st.max_patch_area, st.max_element_area)
    pts, k = element_points(mesh)
    image = L * np.array([-1, 1, 1])
    d1 = pts - L
    # straight light in Solution.direct: the element average of I cos / d^2 over 2 x 2 points
    exact = (100 * L[2] / np.linalg.norm(d1, axis=1) ** 3).reshape(-1, k).mean(axis=1)
    got = sol.direct[:, 1]
    assert np.all(np.abs(got[fl] / exact[fl] - 1) < 0.005)
    # by way of the mirror in Solution.caustic (the beam tracer's exact element averages): the
    # path to the image crosses x = 0 at height z <= 2 for every floor point here, so a fine
    # midpoint rule (8 x 8 points) of 0.9 I cos / d^2 from the image is the reference
    fine, kf = element_points(mesh, 8)
    via = (0.9 * 100 * image[2] / np.linalg.norm(fine - image, axis=1) ** 3).reshape(-1, kf).mean(axis=1)
    assert np.all(np.abs(sol.caustic[fl] / via[fl] - 1) < 0.005)
    np.testing.assert_allclose(sol.irradiance[fl, 1], got[fl] + sol.caustic[fl], rtol=1e-9)


def test_pane_passes_fresnel_weighted_light(write_scene):
    n = 1.5
    R0, T0 = slab(1.0, n, 1.0)
    assert T0 == pytest.approx(2 * n / (n * n + 1), rel=1e-12)   # the slab at normal incidence
    assert R0 + T0 == pytest.approx(1.0)                          # clear glass absorbs nothing
    scene = load_scene(write_scene("""
[materials.floor]
reflectance = 0.0
[materials.glass]
transmittance = 1.0
ior = 1.5
[materials.sky]
reflectance = 0.0
emittance = 1000
[[surfaces]]
name = "floor"
polygon = [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]
material = "floor"
[[surfaces]]
name = "pane"
polygon = [[-3, -3, 0.5], [3, -3, 0.5], [3, 3, 0.5], [-3, 3, 0.5]]
material = "glass"
[[surfaces]]
name = "sky"
polygon = [[-0.5, -0.5, 2], [-0.5, 0.5, 2], [0.5, 0.5, 2], [0.5, -0.5, 2]]
material = "sky"
"""))
    sol = solve_scene(scene, scene_settings(scene, backend="raycast", rays=4096), workers=1)
    assert sol.summary["form_factors"]["backend"] == "raycast"
    fl = (sol.surface_id == 0) & ~sol.hidden
    # closed form: 1000 * integral over the sky patch of T(theta) cos cos / (pi d^2) dA
    g = (np.arange(64) + 0.5) / 64 - 0.5
    X, Y = np.meshgrid(g, g)
    src = np.stack([X.ravel(), Y.ravel(), np.full(X.size, 2.0)], axis=1)
    p = sol.centroid[fl]
    v = src[None] - p[:, None]
    d2 = (v ** 2).sum(-1)
    cos = v[..., 2] / np.sqrt(d2)
    _, T = slab(cos, n, 1.0)
    exact = 1000 * (T * cos * cos / (np.pi * d2)).sum(axis=1) / 64 ** 2
    got = sol.irradiance[fl, 1]
    A = sol.area[fl]
    assert abs((got * A).sum() / (exact * A).sum() - 1) < PANE_TOLERANCE
    # and without the pane's Fresnel loss it would be about 8 % more
    assert (got * A).sum() < 0.95 * (exact / T.mean() * A).sum()


@pytest.mark.parametrize("tau,lowest", [(1.0, 0.98), (0.9, 0.85)])
def test_extended_rows_sum_to_at_most_one_in_a_closed_room(write_scene, tau, lowest):
    # lost: branches past the depth or below the weight threshold, and what the glass absorbs
    # (up to 1 - tau per pass)
    scene = load_scene(write_scene(f"""
[materials.wall]
reflectance = 0.5
emittance = 1
[materials.mirror]
reflectance = 0.05
specular = 0.9
[materials.glass]
transmittance = {tau}
[[surfaces]]
box = {{ min = [0, 0, 0], max = [4, 3, 2.5] }}
material = "wall"
[[surfaces]]
polygon = [[0.001, 0.5, 0.5], [0.001, 2.5, 0.5], [0.001, 2.5, 2.0], [0.001, 0.5, 2.0]]
material = "mirror"
[[surfaces]]
polygon = [[2, 0.5, 1], [2, 2.5, 1], [2, 2.5, 2], [2, 0.5, 2]]
material = "glass"
"""))
    st = scene_settings(scene, preset="draft", backend="raycast")
    mesh = build_mesh(scene, st.max_patch_area, st.max_element_area)
    spec = specular_patches(scene.materials, mesh.patch_material)
    ff = compute_form_factors(mesh, st, workers=1, specular=spec)
    rows = np.asarray(ff.matrix.sum(axis=1)).ravel()[~ff.hidden]
    assert rows.max() <= 1.0 + 1e-6
    assert rows.min() > lowest


def test_diffuse_scene_skips_specular_machinery(write_scene):
    scene = load_scene(write_scene("""
[materials.wall]
reflectance = 0.5
emittance = 1
[[surfaces]]
box = { min = [0, 0, 0], max = [2, 2, 2] }
material = "wall"
"""))
    sol = solve_scene(scene, scene_settings(scene, preset="draft"), workers=1)
    assert "specular_transfer" not in sol.summary["stages"]["ran"]
    assert "specular_transfer" in sol.summary["stages"]["skipped"]


def test_glass_with_reflectance_is_bad_input(write_scene):
    from radiosity.scene.errors import InputError

    with pytest.raises(InputError, match="materials.g.transmittance"):
        load_scene(write_scene("""
[materials.g]
transmittance = 0.8
reflectance = 0.1
emittance = 1
[[surfaces]]
box = { min = [0, 0, 0], max = [1, 1, 1] }
material = "g"
"""))


# --- eight mirrors at depth 4: the passes are bounded ------------------------------------------

EIGHT_MIRRORS = """
[materials.wall]
reflectance = 0.5
[materials.mirror]
reflectance = 0.05
specular = 0.9
[materials.lamp]
reflectance = 0.8
emittance = 1000
[[surfaces]]
box = { min = [0, 0, 0], max = [4, 3, 2.5] }
material = "wall"
[[surfaces]]
polygon = [[1.5, 1.2, 2.49], [1.5, 1.8, 2.49], [2.5, 1.8, 2.49], [2.5, 1.2, 2.49]]
material = "lamp"
""" + "".join(f"""
[[surfaces]]
polygon = {poly}
material = "mirror"
""" for poly in (
    # two mirrors on each wall, 1 cm off it, facing into the room (counter-clockwise seen from it)
    [[0.01, 0.3, 0.5], [0.01, 1.2, 0.5], [0.01, 1.2, 2.0], [0.01, 0.3, 2.0]],
    [[0.01, 1.8, 0.5], [0.01, 2.7, 0.5], [0.01, 2.7, 2.0], [0.01, 1.8, 2.0]],
    [[3.99, 0.3, 0.5], [3.99, 0.3, 2.0], [3.99, 1.2, 2.0], [3.99, 1.2, 0.5]],
    [[3.99, 1.8, 0.5], [3.99, 1.8, 2.0], [3.99, 2.7, 2.0], [3.99, 2.7, 0.5]],
    [[0.4, 0.01, 0.5], [0.4, 0.01, 2.0], [1.6, 0.01, 2.0], [1.6, 0.01, 0.5]],
    [[2.4, 0.01, 0.5], [2.4, 0.01, 2.0], [3.6, 0.01, 2.0], [3.6, 0.01, 0.5]],
    [[0.4, 2.99, 0.5], [1.6, 2.99, 0.5], [1.6, 2.99, 2.0], [0.4, 2.99, 2.0]],
    [[2.4, 2.99, 0.5], [3.6, 2.99, 0.5], [3.6, 2.99, 2.0], [2.4, 2.99, 2.0]])) + """
[solve]
preset = "draft"
specular_depth = 4
hemicube = 32
"""
#: wall-clock bound of the eight-mirror hemicube solve (measured 5 to 17 s on 2 busy cores; the
#: full tree of 3,201 passes would hold 10 GB of atlas at this resolution, 38 GB at R = 64)
EIGHT_MIRROR_SECONDS = 120
#: memory the walk may hold (estimated 73 MB at R = 32; the full tree: 10 GB)
EIGHT_MIRROR_BYTES = 500e6
#: the floor's irradiance, Wallace (pruned passes) against Sillion's ray trees (4096 rays):
#: measured +1.6 % at R = 32; stopping after one reflection gives -7 %, after none -36 %
EIGHT_MIRROR_TOLERANCE = 0.03


@pytest.fixture(scope="module")
def eight_mirrors(tmp_path_factory):
    import time

    path = tmp_path_factory.mktemp("m8") / "scene.toml"
    path.write_text(EIGHT_MIRRORS)
    scene = load_scene(path)
    out = {}
    for backend, extra in (("hemicube", {}), ("raycast", {"rays": 4096})):
        t0 = time.perf_counter()
        out[backend] = solve_scene(scene, scene_settings(scene, backend=backend, **extra),
                                   workers=1, use_cache=False)
        out[backend, "seconds"] = time.perf_counter() - t0
    return scene, out


def test_eight_mirrors_prune_their_passes(eight_mirrors):
    _, out = eight_mirrors
    sol = out["hemicube"]
    assert out["hemicube", "seconds"] < EIGHT_MIRROR_SECONDS
    ff = sol.summary["form_factors"]
    passes = ff["mirror_passes"]
    assert passes["mirrors"] == 8 and passes["depth"] == 4
    assert passes["planned"] == 1 + 8 * (1 + 7 + 49 + 343) == 3201
    assert passes["kept"] + passes["pruned"] == passes["planned"]
    assert sum(passes["pruned_by"].values()) == passes["pruned"]
    # most chains of mirrors cannot see each other through the chain
    assert passes["kept"] < passes["planned"] / 5 and passes["pruned_by"]["not_seen"] > 0
    assert passes["deepest_kept"] == 4          # parallel mirrors do see each other 4 deep
    assert ff["memory"]["estimate_bytes"] < EIGHT_MIRROR_BYTES
    assert passes["all_passes_at_once_bytes"] > 10 * ff["memory"]["estimate_bytes"]
    assert "wallace_passes" in sol.summary["stages"]["ran"]
    # the pruned passes carried nothing: the floor's light is the ray trees'
    a = _floor_average(sol, sol.irradiance[:, 1])
    b = _floor_average(out["raycast"], out["raycast"].irradiance[:, 1])
    assert abs(a / b - 1) < EIGHT_MIRROR_TOLERANCE, (a, b)


def test_mirror_chains_below_the_threshold_are_dropped(eight_mirrors):
    """specular_threshold drops a chain as the ray trees drop a branch: 0.9^4 = 0.66 < 0.7, so
    no chain of four reflections is drawn, and those cut are counted as pruned by weight."""
    scene, _ = eight_mirrors
    settings = scene_settings(scene, backend="hemicube", specular_threshold=0.7)
    mesh = build_mesh(scene, settings.max_patch_area, settings.max_element_area)
    spec = specular_patches(scene.materials, mesh.patch_material)
    ff = compute_form_factors(mesh, settings, backend="hemicube", workers=1, specular=spec)
    passes = ff.stats["mirror_passes"]
    assert passes["deepest_kept"] == 3
    assert passes["pruned_by"]["weight"] > 0
    assert passes["kept"] + passes["pruned_by"]["weight"] + passes["pruned_by"]["not_seen"] == 3201


def test_mirror_passes_reduce_or_refuse_what_does_not_fit(eight_mirrors, monkeypatch):
    """The memory is estimated before anything is allocated: with too little, the batch of
    hemicubes shrinks (same rows); with less than one hemicube needs, a one-line InputError
    gives the figure."""
    from radiosity.scene.errors import InputError
    from radiosity.formfactors import mirrors
    from raytrace import memory

    scene, out = eight_mirrors
    settings = scene_settings(scene, backend="hemicube")
    mesh = build_mesh(scene, settings.max_patch_area, settings.max_element_area)
    spec = specular_patches(scene.materials, mesh.patch_material)
    full = out["hemicube"].summary["form_factors"]["memory"]
    one = mirrors.memory_estimate(3 * 32 * 32, 1, mesh.n_patches, True)
    reference = compute_form_factors(mesh, settings, backend="hemicube", workers=1, specular=spec)
    monkeypatch.setattr(memory, "available_memory", lambda: 2 * 8 * one / mirrors.MEMORY_SHARE)
    small = compute_form_factors(mesh, settings, backend="hemicube", workers=1, specular=spec)
    assert small.stats["memory"]["batch"] <= 16 < full["batch"]
    assert small.stats["memory"]["estimate_bytes"] <= small.stats["memory"]["budget_bytes"]
    assert abs(small.matrix - reference.matrix).max() < 5e-3
    monkeypatch.setattr(memory, "available_memory", lambda: one)
    with pytest.raises(InputError, match=r"needs \d+\.\d MB per worker and \d+\.\d MB is available"):
        compute_form_factors(mesh, settings, backend="hemicube", workers=1, specular=spec)


# --- a mirror and a pane together ----------------------------------------------------------------

def _facing(poly, normal):
    """``poly`` as a TOML list, counter-clockwise seen from the side ``normal`` points to."""
    p = np.array(poly, dtype=float)
    if np.cross(p[1] - p[0], p[2] - p[0]) @ np.array(normal, dtype=float) < 0:
        p = p[::-1]
    return p.tolist()


def _surfaces(name, material, *faces):
    return "".join(f"""
[[surfaces]]
name = "{name} {i}"
polygon = {_facing(poly, normal)}
material = "{material}"
""" for i, (poly, normal) in enumerate(faces))


# a room 4 x 3 x 2.5 m with a mirror on the wall x = 0 and a skylight: a clear pane in the
# ceiling over a light well (x 1.5..2.5, y 1..2, up to z = 3.5) with a lamp at its top. The
# ceiling sees the mirror but never the pane (it lies in the ceiling's plane, and so do its
# images in the vertical mirror): its rows are Wallace's; the floor and walls see the pane.
MIRROR_AND_PANE = """
[materials.wall]
reflectance = 0.5
[materials.mirror]
reflectance = 0.05
specular = 0.9
[materials.glass]
transmittance = 1.0
ior = 1.52
[materials.lamp]
reflectance = 0.0
emittance = 1000
[solve]
preset = "draft"
specular_depth = 4
""" + _surfaces("floor", "wall", ([[0, 0, 0], [4, 0, 0], [4, 3, 0], [0, 3, 0]], [0, 0, 1])) \
    + _surfaces("ceiling", "wall",
                ([[0, 0, 2.5], [4, 0, 2.5], [4, 1, 2.5], [0, 1, 2.5]], [0, 0, -1]),
                ([[0, 2, 2.5], [4, 2, 2.5], [4, 3, 2.5], [0, 3, 2.5]], [0, 0, -1]),
                ([[0, 1, 2.5], [1.5, 1, 2.5], [1.5, 2, 2.5], [0, 2, 2.5]], [0, 0, -1]),
                ([[2.5, 1, 2.5], [4, 1, 2.5], [4, 2, 2.5], [2.5, 2, 2.5]], [0, 0, -1])) \
    + _surfaces("wall", "wall",
                ([[0, 0, 0], [4, 0, 0], [4, 0, 2.5], [0, 0, 2.5]], [0, 1, 0]),
                ([[4, 0, 0], [4, 3, 0], [4, 3, 2.5], [4, 0, 2.5]], [-1, 0, 0]),
                ([[4, 3, 0], [0, 3, 0], [0, 3, 2.5], [4, 3, 2.5]], [0, -1, 0]),
                ([[0, 3, 0], [0, 0, 0], [0, 0, 2.5], [0, 3, 2.5]], [1, 0, 0])) \
    + _surfaces("mirror", "mirror", ([[0.01, 0.3, 0.5], [0.01, 2.7, 0.5], [0.01, 2.7, 2.2],
                                      [0.01, 0.3, 2.2]], [1, 0, 0])) \
    + _surfaces("skylight", "glass", ([[1.5, 1, 2.5], [2.5, 1, 2.5], [2.5, 2, 2.5], [1.5, 2, 2.5]],
                                      [0, 0, -1])) \
    + _surfaces("well", "wall",
                ([[1.5, 1, 2.5], [2.5, 1, 2.5], [2.5, 1, 3.5], [1.5, 1, 3.5]], [0, 1, 0]),
                ([[2.5, 1, 2.5], [2.5, 2, 2.5], [2.5, 2, 3.5], [2.5, 1, 3.5]], [-1, 0, 0]),
                ([[2.5, 2, 2.5], [1.5, 2, 2.5], [1.5, 2, 3.5], [2.5, 2, 3.5]], [0, -1, 0]),
                ([[1.5, 2, 2.5], [1.5, 1, 2.5], [1.5, 1, 3.5], [1.5, 2, 3.5]], [1, 0, 0])) \
    + _surfaces("lamp", "lamp", ([[1.5, 1, 3.5], [1.5, 2, 3.5], [2.5, 2, 3.5], [2.5, 1, 3.5]],
                                 [0, 0, -1]))
#: extended surface-to-surface form factors, hemicube (Wallace, plus the pane paths by ray
#: trees) against raycast (ray trees for all, 4096 rays), absolute (entries 0.01 .. 0.8):
#: measured 0.0102 at most, the lamp to the well walls it touches, where the plain backends
#: (no mirror, no pane) differ by as much (0.0104: centroid against area-averaged rows)
MIXED_TOLERANCE = 0.015
#: what the mirror and the pane change (extended less plain rows), hemicube against raycast:
#: measured 0.0049 at most (the ceiling's share received by the mirror, -0.082 against -0.078)
INCREMENT_TOLERANCE = 0.0075


def _grouped(mesh, ff, groups):
    """Extended form factors between groups of surfaces (named by prefix), (g, g)."""
    from conftest import surface_form_factors

    F = surface_form_factors(mesh, ff)
    area = np.bincount(mesh.elem_surface, weights=mesh.elem_area, minlength=len(F))
    G = np.stack([g.astype(float) for g in groups])          # (g, ns) membership
    return (G * area) @ F @ G.T / (G @ area)[:, None]


def test_mirror_and_pane_work_together(write_scene):
    scene = load_scene(write_scene(MIRROR_AND_PANE))
    labels = [s.label for s in scene.surfaces]
    prefixes = ("floor", "ceiling", "wall", "mirror", "skylight", "well", "lamp")
    groups = [np.array([lb.startswith(p) for lb in labels]) for p in prefixes]
    settings = scene_settings(scene, backend="hemicube", rays=4096)
    mesh = build_mesh(scene, settings.max_patch_area, settings.max_element_area)
    spec = specular_patches(scene.materials, mesh.patch_material)
    ff = {(b, s is None): compute_form_factors(mesh, settings, backend=b, workers=1, specular=s)
          for b in ("hemicube", "raycast") for s in (spec, None)}
    hemi = ff["hemicube", False]
    info = hemi.stats["specular"]
    assert hemi.backend == "hemicube" and info["method"] == "wallace+ray_trees"
    assert hemi.stats["mirror_passes"]["kept"] >= 2             # the Wallace passes ran
    ceiling = np.isin(mesh.elem_surface, np.flatnonzero(groups[1]))
    assert info["rows"]["wallace"] == mesh.n_elements
    assert 0 < info["rows"]["pane_paths_by_ray_trees"] <= mesh.n_elements - ceiling.sum()
    G = {k: _grouped(mesh, f, groups) for k, f in ff.items()}
    H, R = G["hemicube", False], G["raycast", False]
    assert np.abs(H - R).max() < MIXED_TOLERANCE, np.abs(H - R).max()
    dh = H - G["hemicube", True]
    dr = R - G["raycast", True]
    assert np.abs(dh - dr).max() < INCREMENT_TOLERANCE, np.abs(dh - dr).max()
    # the ceiling's rows carry the mirror's images (Wallace only: it never sees the pane), the
    # floor's the light well seen through the pane (the ray trees' part)
    assert dr[1, 0] > 5 * INCREMENT_TOLERANCE and dr[0, 5] > 2 * INCREMENT_TOLERANCE
