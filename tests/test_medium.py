"""Participating media: `raytrace.medium` (Beer-Lambert, free flights, Henyey-Greenstein),
`raytrace.volume_photons`, `raytrace.volume` through the integrator, and the `[medium]` table.

Each test checks a closed form or an independent quadrature; tolerances are stated where they
are used (a few standard errors of the Monte Carlo estimate at the counts used here).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from radiosity.scene.errors import InputError
from radiosity.pipeline import scene_settings, solve_scene
from radiosity.scene.load import load_scene
from raytrace.camera import Camera
from raytrace.emitters import Isotropic, PointEmitter
from raytrace.integrator import RenderSettings, render
from raytrace.medium import Medium
from raytrace.volume import VolumeSettings
from raytrace.volume_photons import VolumePhotonMap
from test_render import Y, quads_scene, rect


def pixel_rays(cam: Camera, sub: int = 1):
    """Rays through a sub x sub grid of points in every pixel: (o, d) of shape (h, w, sub^2, 3)."""
    w, h = cam.resolution
    f = (np.arange(sub) + 0.5) / sub
    fx, fy = np.meshgrid(f, f)
    px, py = np.meshgrid(np.arange(w), np.arange(h))
    xy = np.stack([px[..., None] + fx.ravel(), py[..., None] + fy.ravel()], axis=-1)
    o, d = cam.rays(xy.reshape(-1, 2))
    return o.reshape(h, w, sub * sub, 3), d.reshape(h, w, sub * sub, 3)


def room(lo, hi):
    """The six inward-facing quads of the box [lo, hi] (counter-clockwise seen from inside)."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    return [
        rect(x0, x1, y0, y1, z0),                     # floor, normal +z
        rect(x0, x1, y0, y1, z1, facing=-1),          # ceiling, normal -z
        np.array([[x0, y0, z0], [x0, y0, z1], [x1, y0, z1], [x1, y0, z0]], float),  # y0, +y
        np.array([[x0, y1, z0], [x1, y1, z0], [x1, y1, z1], [x0, y1, z1]], float),  # y1, -y
        np.array([[x0, y0, z0], [x0, y1, z0], [x0, y1, z1], [x0, y0, z1]], float),  # x0, +x
        np.array([[x1, y0, z0], [x1, y0, z1], [x1, y1, z1], [x1, y1, z0]], float),  # x1, -x
    ]


# ---------------------------------------------------------------------------------------------
# the medium's laws


def test_transmittance_counts_only_the_part_inside_the_box():
    m = Medium(sigma_a=[0.2, 0.4, 0.8], sigma_s=0.1, box=([0, 0, 1], [4, 4, 2]))
    o = np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [1.0, 1.0, 1.5], [-1.0, 1.0, 1.5], [1.0, 1.0, 3.0]])
    d = np.array([[0, 0, 1.0], [0, 0.6, 0.8], [0, 0, 1.0], [1.0, 0, 0], [1.0, 0, 0]])
    t = np.array([1.5, 10.0, 10.0, 2.0, 5.0])
    inside = np.array([0.5, 1.0 / 0.8, 0.5, 1.0, 0.0])  # lengths inside the box, by hand
    np.testing.assert_allclose(m.transmittance(o, d, t), np.exp(-inside[:, None] * m.sigma_t[None]), rtol=1e-12)
    np.testing.assert_allclose(Medium(sigma_a=0.3, sigma_s=0.0).transmittance(o, d, t)[:, 0], np.exp(-0.3 * t))


def test_free_flights_are_unbiased_per_channel():
    """P(scatter before L) = 1 - exp(-sigma_t L) for a grey medium; for a coloured one the weights
    make E[w 1(scatter)] = albedo (1 - exp(-sigma_t L)) and E[w 1(pass)] = exp(-sigma_t L) per
    channel (n = 200000: standard errors below 0.3 %)."""
    rng = np.random.default_rng(3)
    n, L = 200_000, 2.0
    o = np.zeros((n, 3))
    d = np.tile([1.0, 0, 0], (n, 1))
    grey = Medium(sigma_a=0.2, sigma_s=0.3)
    t, sc = grey.sample_distance(o, d, np.full(n, L), rng)
    assert abs(sc.mean() - (1 - math.exp(-0.5 * L))) < 4 * math.sqrt(0.25 / n)
    assert np.all(t[sc] < L) and np.all(t[~sc] == L)
    # the distances are exponential: mean of t given t < L
    lam = 0.5
    mean_trunc = 1 / lam - L * math.exp(-lam * L) / (1 - math.exp(-lam * L))
    assert abs(t[sc].mean() / mean_trunc - 1) < 0.01
    colour = Medium(sigma_a=[0.05, 0.2, 0.6], sigma_s=[0.4, 0.3, 0.1])
    t, sc, w = colour.sample_flight(o, d, np.full(n, L), rng)
    st = colour.sigma_t
    np.testing.assert_allclose((w * sc[:, None]).mean(axis=0), colour.albedo * (1 - np.exp(-st * L)), rtol=0.01)
    np.testing.assert_allclose((w * ~sc[:, None]).mean(axis=0), np.exp(-st * L), rtol=0.01)


@pytest.mark.parametrize("g", [0.0, 0.6, -0.4])
def test_henyey_greenstein_normalised_mean_cosine_g_and_sampled_by_its_pdf(g):
    m = Medium(sigma_a=0.0, sigma_s=1.0, g=g)
    total, _ = integrate.quad(lambda c: 2 * math.pi * float(m.phase(c)), -1, 1)
    assert abs(total - 1) < 1e-8
    mean_cos, _ = integrate.quad(lambda c: 2 * math.pi * c * float(m.phase(c)), -1, 1)
    assert abs(mean_cos - g) < 1e-8
    rng = np.random.default_rng(5)
    d = np.tile([0.0, 0.6, 0.8], (100_000, 1))
    w = m.sample_phase(d, rng)
    np.testing.assert_allclose(np.linalg.norm(w, axis=1), 1, atol=1e-12)
    cos = w @ np.array([0.0, 0.6, 0.8])
    assert abs(cos.mean() - g) < 0.01  # standard error < 0.0035
    # histogram against 2 pi p(cos) per unit cos
    hist, edges = np.histogram(cos, bins=10, range=(-1, 1))
    expect = [2 * math.pi * integrate.quad(lambda c: float(m.phase(c)), a, b)[0] for a, b in zip(edges[:-1], edges[1:])]
    np.testing.assert_allclose(hist / len(cos), expect, atol=0.004)


def test_volume_map_estimate_of_uniform_photons():
    """Photons of power P spread uniformly (n per m3), isotropic phase: S = n P / (4 pi)."""
    rng = np.random.default_rng(7)
    n = 200_000
    pos = rng.random((n, 3)) * 2.0  # a 2 m cube: n / 8 per m3
    dirs = rng.normal(size=(n, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    m = Medium(sigma_a=0.0, sigma_s=1.0)
    vm = VolumePhotonMap(pos, dirs, np.full((n, 3), 0.01), m, k=100, max_radius=0.5)
    pts = 0.5 + rng.random((2000, 3))  # well inside: no boundary bias
    S = vm.in_scattered(pts, np.tile([1.0, 0, 0], (2000, 1)))
    expected = n / 8.0 * 0.01 / (4 * math.pi)
    assert abs(S[:, 0].mean() / expected - 1) < 0.02


# ---------------------------------------------------------------------------------------------
# through the renderer


def test_emitting_wall_through_an_absorbing_medium():
    """An emitting wall (10 cd/m2) seen through pure absorption: L = 10 exp(-sigma_a d), d the
    path length (in the box only, when the medium has a box); pixel-average vs centre ray < 0.1 %."""
    scene = quads_scene([rect(-3, 3, -3, 3, 0.0)], emitted=10.0)
    cam = Camera(eye=[0, 0, 3], look_at=[0, 0, 0], up=[0, 1, 0], fov=30, resolution=(10, 8))
    _, d = pixel_rays(cam)
    dist = 3.0 / np.abs(d[..., 0, 2])
    for medium, length in ((Medium(sigma_a=0.4, sigma_s=0.0), dist),
                           (Medium(sigma_a=0.4, sigma_s=0.0, box=([-9, -9, 1.0], [9, 9, 2.5])), 1.5 / np.abs(d[..., 0, 2]))):
        img = Y(render(scene, cam, RenderSettings(samples=4, medium=medium)).image)
        np.testing.assert_allclose(img, 10 * np.exp(-0.4 * length), rtol=0.01)
        assert img.max() < 10 * math.exp(-0.4 * 1.5 * 0.99)  # the medium really absorbed


def test_absorbing_medium_from_the_scene_file_in_centimetres(write_scene, tmp_path):
    """The user's path: `[medium]` in a scene with length_unit = "cm", solved and rendered with
    render_views; the emitting end wall of a black corridor 400 cm away, sigma_a = 0.003 per cm
    (0.3 per m): the centre pixels show E / pi exp(-1.2)."""
    from radiosity.results.render import render_views
    from raytrace.image import read_exr

    text = """
    [scene]
    length_unit = "cm"
    [materials.black]
    reflectance = 0.0
    [materials.glow]
    reflectance = 0.0
    emittance = 300
    [[surfaces]]
    box = { min = [0, 0, 0], max = [100, 100, 400] }
    material = "black"
    [[surfaces]]
    polygon = [[0, 0, 399], [0, 100, 399], [100, 100, 399], [100, 0, 399]]
    material = "glow"
    [medium]
    sigma_a = 0.003
    [[views]]
    name = "v"
    eye = [50, 50, 0.5]
    look_at = [50, 50, 400]
    up = [0, 1, 0]
    fov = 4
    resolution = [6, 6]
    samples = 4
    """
    scene = load_scene(write_scene(text))
    assert scene.medium is not None and np.allclose(scene.medium.sigma_a, 0.3)
    sol = solve_scene(scene, scene_settings(scene, preset="draft"), workers=1)
    assert "medium" in sol.summary["stages"]["skipped"]
    lines = []
    img = read_exr(render_views(scene, sol, tmp_path / "out", log=lines.append)[0])
    d = 3.985  # metres from the eye to the emitting polygon
    np.testing.assert_allclose(Y(img), 300 / math.pi * math.exp(-0.3 * d), rtol=0.01)
    assert any(line.startswith("medium:") for line in lines)


def test_shadow_rays_of_direct_rays_are_attenuated_too():
    """direct="rays": a floor (rho 0.5) under a 100 cd point source 1 m up, in pure absorption
    (sigma_a 0.2 per m): L = rho / pi I cos / r^2 exp(-sigma_a (r + d)), r the light's distance,
    d the eye's, at the regular sampler's 16 rays of each pixel (a point source: no noise)."""
    light = PointEmitter(position=np.array([0, 0, 1.0]), table=Isotropic(100.0))
    scene = quads_scene([rect(-2, 2, -2, 2, 0.0)], diffuse=0.5, point_lights=(light,))
    cam = Camera(eye=[0, 0, 3], look_at=[0, 0, 0], up=[0, 1, 0], fov=60, resolution=(12, 12))
    o, d = pixel_rays(cam, sub=4)  # the regular sampler's 16 rays per pixel
    t = 3.0 / -d[..., 2]
    x = o + t[..., None] * d
    r = np.linalg.norm(x - light.position, axis=-1)
    expected = (0.5 / math.pi * 100 * (1.0 / r) / r**2 * np.exp(-0.2 * (r + t))).mean(axis=-1)
    img = Y(render(scene, cam, RenderSettings(samples=16, direct="rays", sampler="regular",
                                              medium=Medium(sigma_a=0.2, sigma_s=0.0))).image)
    np.testing.assert_allclose(img, expected, rtol=1e-3)  # ray offsets, float32 hits: 1e-4


FURNACE = """
[materials.w]
reflectance = 0.5
emittance = 100

[[surfaces]]
box = { min = [0, 0, 0], max = [2, 2, 2] }
material = "w"

[medium]
sigma_s = 0.5
g = 0.5

[[views]]
name = "inside"
eye = [1.0, 0.4, 1.1]
look_at = [1.3, 1.8, 0.7]
fov = 100
resolution = [40, 30]
samples = 8
"""


def test_furnace_filled_with_a_scattering_medium_keeps_E_over_1_minus_rho(write_scene):
    """A closed furnace (every wall emits 100 lm/m2, rho 0.5) filled with a purely scattering
    medium (albedo 1, g = 0.5): the uniform field L = E / (1 - rho) / pi solves the transport
    equation with or without the medium, so every pixel shows it. Single scattering alone falls
    short by about 40 % here (the walls' reflected light and the medium's own light enter by
    the volume map), so the check fails without the map. Mean within 3 % (the map's noise is
    shared by all pixels: about 1 % at 50000 photons); per pixel (one map read per pixel, the
    default `map_rays`) a median deviation below 15 %."""
    from radiosity.results.render import camera_from_view, scene_arrays

    scene = load_scene(write_scene(FURNACE))
    sol = solve_scene(scene, scene_settings(scene, preset="draft"), workers=1)
    arrays = scene_arrays(scene, sol)
    cam = camera_from_view(scene, scene.views[0])
    expected = 100 / 0.5 / math.pi
    full = Y(render(arrays, cam, RenderSettings(samples=8, medium=scene.medium,
                                                volume=VolumeSettings(photons=50_000))).image)
    assert abs(full.mean() / expected - 1) < 0.03
    assert np.median(np.abs(full / expected - 1)) < 0.15
    single = Y(render(arrays, cam, RenderSettings(samples=2, medium=scene.medium,
                                                  volume=VolumeSettings(multiple=0))).image)
    assert single.mean() / expected < 0.8


def cone_cd(cos_nadir):
    """400 cd within 15 degrees of the nadir (-z), a linear fade to 0 at 30 degrees."""
    gamma = math.degrees(math.acos(min(1.0, max(-1.0, cos_nadir))))
    return 400.0 * min(1.0, max(0.0, (30.0 - gamma) / 15.0))


class Cone:
    """`cone_cd` as a luminaire's intensity table."""

    def intensity_dir(self, d):
        gamma = np.degrees(np.arccos(np.clip(-np.asarray(d, float)[..., 2], -1, 1)))
        return 400.0 * np.clip((30.0 - gamma) / 15.0, 0.0, 1.0)

    def flux(self):
        return integrate.quad(lambda g: 2 * math.pi * math.sin(g) * float(
            self.intensity_dir(np.array([0, math.sin(g), -math.cos(g)]))), 0, math.radians(30))[0]


def box_exit(o, d, lo, hi):
    with np.errstate(divide="ignore"):
        return np.min(np.where(d > 0, (hi - o) / d, np.where(d < 0, (lo - o) / d, np.inf)))


def single_scattering_quadrature(o, d, t_hit, light, I, medium):
    """sigma_s int_0^t exp(-sigma_t s) p(cos) I / r^2 exp(-sigma_t r) ds (luminous), scipy.quad;
    I in cd, or a callable of the cosine from the nadir (-z) at the light -> cd."""
    ss, st = float(medium.sigma_s[0]), float(medium.sigma_t[0])

    def f(s):
        x = o + s * d
        w = light - x
        r = math.sqrt(w @ w)
        cos = float((w / r) @ d)  # light travels along -w, leaves toward the eye along -d
        cd = I(w[2] / r) if callable(I) else I  # the light-to-x direction is -w / r
        return ss * math.exp(-st * s) * float(medium.phase(cos)) * cd / r**2 * math.exp(-st * r)

    near = float((light - o) @ d)
    pts = [near] if 0 < near < t_hit else None
    return integrate.quad(f, 0.0, t_hit, points=pts, limit=400)[0]


def test_point_light_in_a_black_room_matches_the_single_scattering_integral():
    """A 100 cd point source in a black 4 m room filled with a thin medium (sigma_s 0.02,
    sigma_a 0.01 per m, g 0.4): each pixel matches the single-scattering integral along its eye
    rays (scipy's quadrature of the integrand along the pixel's 16 rays, the regular sampler's
    cell centres) within 3 % (the render's noise here: below 1.2 %, equiangular distances
    stratified per ray and per pixel); multiple scattering (volume map) adds a few per cent:
    the map's second and higher orders carry about albedo x optical depth (0.67 x 0.1) of the
    first order's flux, and this view, turned away from the light, sees the first order at about
    half its room average: 6.6 % measured at 50000 photons (the unified tracer; the map holds
    only about 110 photons then, so the figure moves with the seed), 4.8 % at 200000 (2 to 12 %
    accepted;
    0 would mean no map). A cone spotlight at the same place (distances drawn by its intensity
    along the ray): the image mean within 2 % of the quadrature's, the median lit pixel within
    3 %, and no light outside the beam."""
    lo, hi = np.zeros(3), np.full(3, 4.0)
    light_pos = np.array([2.0, 2.5, 3.0])
    light = PointEmitter(position=light_pos, table=Isotropic(100.0))
    scene = quads_scene(room(lo, hi), point_lights=(light,))
    medium = Medium(sigma_a=0.01, sigma_s=0.02, g=0.4)
    cam = Camera(eye=[0.5, 0.6, 1.0], look_at=[3.5, 3.0, 0.5], up=[0, 0, 1], fov=70, resolution=(12, 9))
    o, d = pixel_rays(cam, sub=4)  # the 16 cell-centre rays of the "regular" sampler
    expected = np.zeros(o.shape[:2])
    for iy in range(o.shape[0]):
        for ix in range(o.shape[1]):
            expected[iy, ix] = np.mean([single_scattering_quadrature(oo, dd, box_exit(oo, dd, lo, hi), light_pos, 100.0,
                                                                     medium) for oo, dd in zip(o[iy, ix], d[iy, ix])])
    single = Y(render(scene, cam, RenderSettings(samples=16, sampler="regular", medium=medium,
                                                 volume=VolumeSettings(single=4, multiple=0))).image)
    np.testing.assert_allclose(single, expected, rtol=0.03)
    # the same with a spotlight (the distance drawn by its intensity along the ray): the cone
    # I = 400 cd within 15 degrees of the nadir, fading linearly to 0 at 30
    spot = PointEmitter(position=light_pos, table=Cone())
    sp_scene = quads_scene(room(lo, hi), point_lights=(spot,))
    small = Camera(eye=[0.5, 0.6, 1.0], look_at=[2.0, 2.5, 0.8], up=[0, 0, 1], fov=70, resolution=(8, 6))
    o, d = pixel_rays(small, sub=4)
    expected = np.zeros(o.shape[:2])
    for iy in range(o.shape[0]):
        for ix in range(o.shape[1]):
            expected[iy, ix] = np.mean([single_scattering_quadrature(oo, dd, box_exit(oo, dd, lo, hi), light_pos, cone_cd,
                                                                     medium) for oo, dd in zip(o[iy, ix], d[iy, ix])])
    beam = Y(render(sp_scene, small, RenderSettings(samples=16, sampler="regular", medium=medium,
                                                    volume=VolumeSettings(single=4, multiple=0))).image)
    assert abs(beam.mean() / expected.mean() - 1) < 0.02
    lit = expected > 0.1 * expected.max()  # the pixels that see the beam (0 elsewhere, as rendered)
    assert lit.sum() >= 16 and np.median(np.abs(beam[lit] / expected[lit] - 1)) < 0.03
    assert np.all(beam[expected == 0] == 0)
    full = Y(render(scene, cam, RenderSettings(samples=4, medium=medium,
                                               volume=VolumeSettings(photons=50_000))).image)
    extra = full.mean() / single.mean() - 1
    assert 0.02 < extra < 0.12


# ---------------------------------------------------------------------------------------------
# the [medium] table


BASE = """
[materials.w]
reflectance = 0.5
emittance = 10
[[surfaces]]
box = { min = [0, 0, 0], max = [2, 2, 2] }
material = "w"
"""


@pytest.mark.parametrize("table, key, words", [
    ("g = 1.0\nsigma_s = 0.1", "medium.g", "out of range"),
    ("sigma_a = -0.1", "medium.sigma_a", "out of range"),
    ("sigma_s = [0.1, 0.2]", "medium.sigma_s", "list of 3"),
    ("g = 0.2", "medium", "needs sigma_a or sigma_s"),
    ("sigma_s = 0.0", "medium.sigma_s", "both 0"),
    ("sigma_s = 0.1\ndensity = 2", "medium.density", "unknown key"),
    ("sigma_s = 0.1\nbox = { min = [0, 0, 0] }", "medium.box.max", "required"),
    ("sigma_s = 0.1\nbox = { min = [0, 0, 0], max = [1, 0, 1] }", "medium.box.max", "exceed min"),
    ("sigma_s = 0.1\nbox = 3", "medium.box", "expected a table"),
])
def test_bad_medium_tables_are_one_line_errors(write_scene, table, key, words):
    with pytest.raises(InputError) as err:
        load_scene(write_scene(BASE + "[medium]\n" + table + "\n"))
    msg = str(err.value)
    assert f": {key}:" in msg and words in msg and "\n" not in msg


def test_scene_without_a_medium_renders_as_before(write_scene):
    scene = load_scene(write_scene(BASE))
    assert scene.medium is None
    from radiosity.results.render import volume_settings

    assert volume_settings(scene) is None



def test_volume_photon_count_comes_from_the_photons_table(write_scene):
    """`[photons] volume`, `k` and `max_radius` (read by the photon-map module, ``volume`` stored
    as ``volume_photons``) set the volume map's; without them the photon preset's apply."""
    from radiosity.results.render import volume_settings
    from radiosity.scene.settings import PHOTON_PRESETS

    scene = load_scene(write_scene(BASE + "[medium]\nsigma_s = 0.1\n"))
    assert volume_settings(scene).photons == PHOTON_PRESETS["balanced"]["volume_photons"]
    assert volume_settings(scene, "draft").photons == PHOTON_PRESETS["draft"]["volume_photons"]
    assert volume_settings(scene, "draft").k == PHOTON_PRESETS["draft"]["k"]
    scene = load_scene(write_scene(BASE + "[medium]\nsigma_s = 0.1\n\n[photons]\nvolume = 1234\nk = 7\nmax_radius = 0.25\n"))
    assert volume_settings(scene).photons == 1234 and volume_settings(scene, "fine").photons == 1234
    assert volume_settings(scene).k == 7 and volume_settings(scene).max_radius == pytest.approx(0.25)