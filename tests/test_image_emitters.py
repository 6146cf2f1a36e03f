"""Emitting polygons by way of planar mirrors and panes (radiosity.transport.image_emitters):
a small panel above a black floor beside a mirror wall, between two facing mirrors (depth 2),
and above a horizontal pane, against references written here from the defining integrals:

    H(x) = (E / pi) sum over images  integral over the panel  w cos_r cos_e / d^2 dA

each image the panel unfolded about the mirrors' planes (w = s^k, the path kept only where
its straight line crosses every mirror plane inside the mirror), or seen through the pane
(w = T_slab(theta) at each direction), by a fine midpoint rule over the panel and over each
floor element (the exact area average of the element), independent of the code's clipping,
form factors and shadow rays."""

import numpy as np
import pytest

from radiosity.pipeline import scene_settings, solve_scene
from radiosity.scene.load import load_scene

#: element averages against the integral: the issue's bar (median, worst)
MEDIAN, WORST = 0.02, 0.06
#: sensor points against the integral at the point (same targets, no element average)
GRID_TOLERANCE = 0.02

E_PANEL = 1000.0
PANEL = (0.85, 1.15, 1.5, 1.8, 1.0)  # x0, x1, y0, y1, z: facing down
S = 0.9
MIRROR_Z = (0.3, 1.5)

MATERIALS = {"black": "reflectance = 0.0", "mirror": f"reflectance = 0.0\nspecular = {S}",
             "glass": "transmittance = 1.0\nior = 1.52",
             "panel": f"reflectance = 0.0\nemittance = {E_PANEL}"}
FLOOR = """
[[surfaces]]
name = "floor"
polygon = [[0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0]]
material = "black"
"""
PANEL_SURFACE = """
[[surfaces]]
name = "panel"
polygon = [[{0}, {2}, {4}], [{0}, {3}, {4}], [{1}, {3}, {4}], [{1}, {2}, {4}]]
material = "panel"
""".format(*PANEL)
WALL_Y2 = """
[[surfaces]]
name = "wall y=2"
polygon = [[0, 2, {z0}], [2, 2, {z0}], [2, 2, {z1}], [0, 2, {z1}]]
material = "{material}"
"""
WALL_Y0 = """
[[surfaces]]
name = "wall y=0"
polygon = [[0, 0, {z0}], [0, 0, {z1}], [2, 0, {z1}], [2, 0, {z0}]]
material = "{material}"
"""
PANE = """
[[surfaces]]
name = "pane"
polygon = [[0, 0, 0.5], [2, 0, 0.5], [2, 2, 0.5], [0, 2, 0.5]]
material = "glass"
"""
GRID = """
[[grids]]
name = "plane"
height = 0.1
spacing = 0.2
margin = 0.1
"""


def wall(template, material, z=MIRROR_Z):
    return template.format(z0=z[0], z1=z[1], material=material)


def panel_points(n=16):
    x0, x1, y0, y1, z = PANEL
    gx = x0 + (np.arange(n) + 0.5) / n * (x1 - x0)
    gy = y0 + (np.arange(n) + 0.5) / n * (y1 - y0)
    X, Y = np.meshgrid(gx, gy, indexing="ij")
    return np.stack([X.ravel(), Y.ravel(), np.full(n * n, z)], axis=1), (x1 - x0) * (y1 - y0) / n**2


def unfolded(points, orders, z=MIRROR_Z):
    """Irradiance (m,) lux at upward-facing points (m, 3) from the panel and its images between
    mirror planes y = 0 (facing +y) and y = 2 (facing -y), heights z (z0, z1), x in [0, 2]: image k
    of a panel point (x, y, z) is (x, y + 2k, z) for even k, (x, 2k + 2 - y, z) for odd k; its
    light crosses the planes y = 2, 4, .. 2k (k > 0) or y = 0, -2, .. 2k + 2 (k < 0)."""
    P, dA = panel_points()
    out = np.zeros(len(points))
    for k in orders:
        Q = P.copy()
        Q[:, 1] = P[:, 1] + 2 * k if k % 2 == 0 else 2 * k + 2 - P[:, 1]
        v = Q[None] - points[:, None]
        d2 = (v**2).sum(-1)
        ok = np.ones(d2.shape, dtype=bool)
        planes = range(2, 2 * k + 1, 2) if k > 0 else range(0, 2 * k + 1, -2)
        for y in planes:
            t = (y - points[:, None, 1]) / v[..., 1]
            hit = points[:, None] + t[..., None] * v
            ok &= (hit[..., 2] >= z[0]) & (hit[..., 2] <= z[1])
            ok &= (hit[..., 0] >= 0) & (hit[..., 0] <= 2)
        # cos_r = v_z / d at the floor, cos_e = v_z / d at the panel (it faces down)
        out += S ** abs(k) * E_PANEL / np.pi * (np.where(ok, v[..., 2] ** 2 / d2**2, 0.0) * dA).sum(1)
    return out


def through_pane(points, ior=1.52):
    """Irradiance (m,) lux at upward-facing points below the pane: each direction weighted by
    the slab's unpolarised Fresnel transmittance, from the interface law written out here
    (Fresnel's s and p reflectances, the lossless slab series T = (1 - R) / (1 + R) each)."""
    P, dA = panel_points()
    v = P[None] - points[:, None]
    d2 = (v**2).sum(-1)
    ci = v[..., 2] / np.sqrt(d2)
    ct = np.sqrt(1 - (1 - ci**2) / ior**2)
    rs = ((ci - ior * ct) / (ci + ior * ct)) ** 2
    rp = ((ct - ior * ci) / (ct + ior * ci)) ** 2
    T = 0.5 * ((1 - rs) / (1 + rs) + (1 - rp) / (1 + rp))
    return E_PANEL / np.pi * (T * v[..., 2] ** 2 / d2**2 * dA).sum(1)


def element_average(corners, law, n=3):
    """(ne,) the area average of ``law`` over quads (ne, 4, 3) by an n x n midpoint rule."""
    a, b, d = corners[:, 0], corners[:, 1], corners[:, 3]
    g = (np.arange(n) + 0.5) / n
    s, t = (x.ravel() for x in np.meshgrid(g, g, indexing="ij"))
    pts = a[:, None] + s[None, :, None] * (b - a)[:, None] + t[None, :, None] * (d - a)[:, None]
    return law(pts.reshape(-1, 3)).reshape(len(a), -1).mean(axis=1)


def floor_of(sol):
    sid = sol.summary["surfaces"].index("floor")
    m = (sol.surface_id == sid) & ~sol.hidden
    assert (sol.elem_corners[m, 3] >= 0).all()  # quads
    return m, sol.vertices[sol.elem_corners[m]]


def solve(write_scene, text, name, backend="raycast", element=0.01, **extra):
    used = "".join(f"[materials.{k}]\n{v}\n" for k, v in MATERIALS.items() if f'material = "{k}"' in text)
    scene = load_scene(write_scene(used + text, name))
    settings = scene_settings(scene, backend=backend, max_patch_area=max(0.04, element),
                              max_element_area=element, **extra)
    return scene, settings, solve_scene(scene, settings, workers=1, use_cache=False)


def errors(got, ref, scale=None):
    """(median, worst) of |got - ref| / scale (default: ref) over the elements."""
    e = np.abs(got - ref) / (ref if scale is None else scale)
    return float(np.median(e)), float(e.max())


@pytest.mark.parametrize("backend", ["raycast", "hemicube"])
def test_panel_beside_a_mirror_wall(write_scene, backend):
    """Every floor element takes the panel's direct light plus its image in the mirror, clipped
    to the mirror's outline (the band of floor along the wall sees the image below the
    mirror's lower edge at z = 0.3: none of it); the image part is the caustic (its error here
    relative to the element's illuminance). Before (the extended form factors
    carrying the emitter): raycast median 10.5 % worst 140 %, hemicube 2.3 % / 8.9 %."""
    scene, settings, sol = solve(write_scene, FLOOR + wall(WALL_Y2, "mirror") + PANEL_SURFACE + GRID,
                                 "mirror.toml", backend)
    assert sol.summary["emitters"]["method"] == "shadow_rays"
    assert sol.summary["emitters"]["image_chains"] == 1
    m, corners = floor_of(sol)
    direct = element_average(corners, lambda p: unfolded(p, [0]))
    image = element_average(corners, lambda p: unfolded(p, [1]))
    med, worst = errors(sol.illuminance[m], direct + image)
    assert med <= MEDIAN and worst <= WORST, (med, worst)
    med, worst = errors(sol.caustic[m], image, direct + image)
    assert med <= MEDIAN and worst <= WORST, (med, worst)
    # the image matters (the direct light alone would miss the bar) and is clipped (none of it
    # on the band along the wall)
    assert errors(direct, direct + image)[0] > 5 * MEDIAN and (image == 0).sum() >= 20

    if backend == "raycast":
        # sensor points: the image light in the caustic column, none of it gathered as indirect
        from radiosity.results.grids import evaluate_grids

        (g,) = evaluate_grids(scene, sol, n_rays=64, settings=settings)
        Y = np.array([0.2126, 0.7152, 0.0722])
        ref_d, ref_i = unfolded(g.points, [0]), unfolded(g.points, [1])
        assert np.abs(g.direct @ Y / ref_d - 1).max() < GRID_TOLERANCE
        assert np.abs(g.caustic @ Y / ref_i - 1).max() < GRID_TOLERANCE
        assert (g.indirect @ Y).max() < 1e-9 * ref_i.min()


def test_mirror_removed_is_todays_direct_light(write_scene):
    """The same room with a black wall where the mirror was: no specular transfer, the panel's
    light by the emitters' shadow rays as before (no caustic), equal to the mirror room's direct
    part element by element and to the integral."""
    _, _, black = solve(write_scene, FLOOR + wall(WALL_Y2, "black") + PANEL_SURFACE, "black.toml", element=0.02)
    _, _, mirror = solve(write_scene, FLOOR + wall(WALL_Y2, "mirror") + PANEL_SURFACE, "mirror.toml",
                         element=0.02)
    assert "specular_transfer" in black.summary["stages"]["skipped"]
    assert black.summary["emitters"]["image_chains"] == 0
    assert not black.caustic.any()
    m, corners = floor_of(black)
    np.testing.assert_allclose(black.illuminance[m], mirror.illuminance[m] - mirror.caustic[m],
                               rtol=1e-9, atol=1e-12)
    med, worst = errors(black.illuminance[m], element_average(corners, lambda p: unfolded(p, [0])))
    assert med <= MEDIAN and worst <= WORST, (med, worst)


@pytest.mark.parametrize("depth, orders", [(1, [-1, 0, 1]), (2, [-2, -1, 0, 1, 2])])
def test_two_facing_mirrors_to_specular_depth(write_scene, depth, orders):
    """Between mirrors at y = 0 and y = 2 (0 to 2 m high) the floor takes the images of orders
    |k| <= depth (weights s^|k|), each clipped to the mirrors' outlines at every crossing. The
    second order is up to 12 % of an element's light at depth 2: without it the bar fails."""
    z = (0.0, 2.0)
    _, _, sol = solve(write_scene, FLOOR + wall(WALL_Y2, "mirror", z) + wall(WALL_Y0, "mirror", z) + PANEL_SURFACE,
                      "two.toml", element=0.04, specular_depth=depth)
    assert sol.summary["emitters"]["image_chains"] == len(orders) - 1
    m, corners = floor_of(sol)
    ref = element_average(corners, lambda p: unfolded(p, orders, z))
    med, worst = errors(sol.illuminance[m], ref)
    assert med <= MEDIAN and worst <= WORST, (med, worst)
    caustic = element_average(corners, lambda p: unfolded(p, [k for k in orders if k], z))
    med, worst = errors(sol.caustic[m], caustic, ref)
    assert med <= MEDIAN and worst <= WORST, (med, worst)
    if depth == 2:
        first = element_average(corners, lambda p: unfolded(p, [-1, 0, 1], z))
        assert errors(first, ref)[1] > WORST


def test_panel_above_a_pane(write_scene):
    """A horizontal clear pane between the panel and the floor: every direction weighted by the
    slab's Fresnel T(theta), all of it caustic (none reaches the floor without the glass)."""
    _, _, sol = solve(write_scene, FLOOR + PANE + PANEL_SURFACE, "pane.toml", element=0.02)
    assert sol.summary["emitters"]["through_panes"]
    m, corners = floor_of(sol)
    ref = element_average(corners, through_pane)
    med, worst = errors(sol.illuminance[m], ref)
    assert med <= MEDIAN and worst <= WORST, (med, worst)
    med, worst = errors(sol.caustic[m], ref)
    assert med <= MEDIAN and worst <= WORST, (med, worst)
    # T(theta) is not a constant: the flat T of normal incidence, 2 n / (n^2 + 1), misses the
    # floor's far corners (seen at 60 degrees and more) by up to 10 %
    flat = element_average(corners, lambda p: unfolded(p, [0])) * 2 * 1.52 / (1.52**2 + 1)
    assert errors(flat, ref)[1] > WORST
