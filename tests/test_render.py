"""The distributed ray-tracing pass: `raytrace.camera`, `raytrace.integrator` (with its kernels), `raytrace.image` and
the adapter `radiosity.results.render`, checked against closed forms.

Tolerances are stated where they are used; each is a few standard errors of the Monte Carlo
estimate at the sample counts used here, or the solver tolerance of the draft preset (1e-3).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from radiosity.scene.errors import InputError
from radiosity.pipeline import scene_settings, solve_scene
from radiosity.scene.load import load_scene
from raytrace.camera import Camera, shutter_times
from raytrace.integrator import RenderSettings, render
from raytrace.lights import triangle_direct_irradiance
from raytrace.emitters import Isotropic, PointEmitter
from raytrace.scene_arrays import RenderScene
from raytrace.tables import SampleTables, grid_shape

LUMINOUS = np.array([0.2126, 0.7152, 0.0722])


# ---------------------------------------------------------------------------------------------
# helpers


def quads_scene(quads, radiance=0.0, *, emitted=0.0, diffuse=0.0, specular=0.0, transmittance=0.0,
                ior=1.5, roughness=0.0, thin=False, motion=None, point_lights=()) -> RenderScene:
    """A RenderScene of nq quads (nq, 4, 3), counter-clockwise seen from the lit side, one element
    and one material each; per-quad parameters broadcast (scalars, (nq,) or (nq, 3))."""
    q = np.asarray(quads, dtype=np.float64).reshape(-1, 4, 3)
    nq = len(q)

    def rgb(v):
        v = np.asarray(v, dtype=np.float64)
        if v.ndim == 0:
            return np.full((nq, 3), float(v))
        if v.ndim == 1 and v.shape[0] == nq:
            return np.repeat(v[:, None], 3, axis=1)
        return np.broadcast_to(v, (nq, 3)).copy()

    def per(v, dtype=np.float64):
        return np.broadcast_to(np.asarray(v, dtype=dtype), (nq,)).copy()

    verts = q.reshape(-1, 3)
    corners = np.arange(4 * nq).reshape(nq, 4)
    tri_idx = np.concatenate([corners[:, [0, 1, 2]], corners[:, [0, 2, 3]]])
    elem = np.concatenate([np.arange(nq), np.arange(nq)])
    half = np.concatenate([np.zeros(nq, np.int8), np.ones(nq, np.int8)])
    L = rgb(radiance)
    return RenderScene(
        triangles=verts[tri_idx], material=elem, corners=corners[elem], half=half,
        vertex_radiance=np.repeat(L, 4, axis=0), element_radiance=L[elem], emitted=rgb(emitted)[elem],
        diffuse=rgb(diffuse), specular=rgb(specular), transmittance=rgb(transmittance),
        ior=per(ior), roughness=per(roughness), thin=per(thin, bool)[elem],
        motion=(np.zeros((2 * nq, 3)) if motion is None else rgb(motion)[elem]),
        point_lights=point_lights)


def rect(x0, x1, y0, y1, z, *, facing=+1):
    """An axis-aligned rectangle in the plane z, normal +z (facing=+1) or -z."""
    q = np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]], dtype=np.float64)
    return q if facing > 0 else q[::-1].copy()


def Y(img):
    return np.asarray(img) @ LUMINOUS


def solve(write_scene, text, name="scene.toml"):
    scene = load_scene(write_scene(text, name))
    return scene, solve_scene(scene, scene_settings(scene, preset="draft"), workers=1)


ROOM_WITH_PANEL = """
[materials.wall]
reflectance = 0.5
[materials.panel]
reflectance = 0.0
emittance = 2000

[[surfaces]]
box = {{ min = [0, 0, 0], max = [3, 3, 2.5] }}
material = "wall"
[[surfaces]]
polygon = [[1.0, 1.0, 2.49], [1.0, 2.0, 2.49], [2.0, 2.0, 2.49], [2.0, 1.0, 2.49]]
material = "panel"
{extra}
[solve]
max_patch_area = 0.1
max_element_area = 0.025

[[views]]
name = "floor"
eye = [1.5, 0.2, 2.0]
look_at = [1.5, 1.6, 0.0]
up = [0, 0, 1]
fov = 70
resolution = [48, 36]
samples = 16
"""


# ---------------------------------------------------------------------------------------------
# furnace room: every pixel = B / pi = E / (1 - rho) / pi

FURNACE = """
[materials.w]
reflectance = 0.5
emittance = 100

[[surfaces]]
box = { min = [0, 0, 0], max = [2, 2, 2] }
material = "w"

[[views]]
name = "inside"
eye = [1.0, 0.4, 1.1]
look_at = [1.3, 1.8, 0.7]
fov = 100
resolution = [40, 30]
samples = 4
"""


def test_furnace_room_every_pixel_is_B_over_pi(write_scene, tmp_path):
    from radiosity.results.render import render_views
    from raytrace.image import read_exr

    scene, sol = solve(write_scene, FURNACE)
    expected = 100.0 / (1.0 - 0.5) / math.pi  # cd/m2
    paths = render_views(scene, sol, tmp_path / "out")
    assert [p.name for p in paths] == ["inside.exr", "inside.png"]
    img = read_exr(paths[0])
    assert img.dtype == np.float32 and img.shape == (30, 40, 3)
    # draft tolerance 1e-3 on B; interpolation of a uniform field is exact
    np.testing.assert_allclose(Y(img), expected, rtol=3e-3)


def test_furnace_room_direct_rays_keep_the_total(write_scene):
    """--direct rays in a furnace: H_direct = E exactly (every wall emits), so the solution
    supplies E rho^2 / (1 - rho) and the shadow rays rho E; the sum is B / pi again. (A furnace
    is the hardest case for the emitter sampling -- every receiver touches emitters -- so the
    per-pixel noise is large; the mean is what must hold.)"""
    from radiosity.results.render import camera_from_view, scene_arrays

    scene, sol = solve(write_scene, FURNACE)
    expected = 100.0 / (1.0 - 0.5) / math.pi
    arrays = scene_arrays(scene, sol, direct="rays")
    indirect = 100.0 * 0.25 / 0.5 / math.pi
    walls = arrays.element_radiance @ LUMINOUS
    tri = arrays.triangles
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    assert abs(np.average(walls, weights=area) / indirect - 1) < 0.02  # 256 shadow rays/triangle
    res = render(arrays, camera_from_view(scene, scene.views[0]),
                 RenderSettings(samples=16, direct="rays"))
    y = Y(res.image)
    assert abs(y.mean() / expected - 1) < 0.03
    assert np.median(np.abs(y / expected - 1)) < 0.1


# ---------------------------------------------------------------------------------------------
# --direct rays must not count the direct light twice


def test_direct_rays_and_solution_agree_in_mean(write_scene):
    from radiosity.results.render import camera_from_view, scene_arrays

    scene, sol = solve(write_scene, ROOM_WITH_PANEL.format(extra=""))
    cam = camera_from_view(scene, scene.views[0])
    settings = dict(samples=16, seed=3)
    means = {}
    for mode in ("solution", "rays"):
        arrays = scene_arrays(scene, sol, direct=mode)
        means[mode] = Y(render(arrays, cam, RenderSettings(direct=mode, **settings)).image).mean()
    # counting the direct light twice: the solution's full B plus the shadow rays
    doubled = Y(render(scene_arrays(scene, sol, direct="solution"), cam,
                       RenderSettings(direct="rays", **settings)).image).mean()
    # both backends agree to 0.1 % here (mesh elements 0.025 m2); the noise is 0.3 %
    assert abs(means["rays"] / means["solution"] - 1) < 0.015
    assert doubled / means["solution"] - 1 > 0.3  # the test would see double counting


def test_direct_rays_with_a_point_luminaire(write_scene):
    from radiosity.results.render import camera_from_view, scene_arrays

    extra = """
[[luminaires]]
name = "bulb"
position = [1.5, 1.5, 1.5]
intensity = 200
"""
    scene, sol = solve(write_scene, ROOM_WITH_PANEL.format(extra=extra))
    assert np.any(sol.direct > 0)
    cam = camera_from_view(scene, scene.views[0])
    means = {}
    for mode in ("solution", "rays"):
        arrays = scene_arrays(scene, sol, direct=mode)
        assert len(arrays.point_lights) == 1
        means[mode] = Y(render(arrays, cam, RenderSettings(direct=mode, samples=16)).image).mean()
    assert abs(means["rays"] / means["solution"] - 1) < 0.015


def test_direct_rays_keep_light_by_way_of_a_mirror(write_scene):
    """A luminaire over a floor mirror: the ceiling gets light straight and by way of the mirror
    (the solve's specular transfer). Shadow rays replace only the straight part; the mirrored
    part stays in the solution's share, so both modes agree."""
    from radiosity.results.render import scene_arrays

    extra = '\n[[luminaires]]\nname = "bulb"\nposition = [1.0, 1.0, 1.0]\nintensity = 300\n'
    scene, sol = solve(write_scene, MIRROR_ROOM + extra)
    cam = Camera(eye=[0.2, 0.2, 1.0], look_at=[1.8, 1.8, 1.5], up=[0, 0, 1], fov=80, resolution=(48, 36))
    means = {mode: Y(render(scene_arrays(scene, sol, direct=mode), cam,
                            RenderSettings(direct=mode, samples=16)).image).mean()
             for mode in ("solution", "rays")}
    assert abs(means["rays"] / means["solution"] - 1) < 0.015


def test_point_light_irradiance_on_a_floor():
    """A floor of reflectance 0.5 under an isotropic 100 cd source at 1 m: L = rho / pi I cos / r^2;
    with a photometric (callable) cosine source, I = I0 cos(gamma) about the aim (straight down)."""
    floor = rect(-2, 2, -2, 2, 0.0)
    cam = Camera(eye=[0, 0, 3], look_at=[0, 0, 0], up=[0, 1, 0], fov=60, resolution=(24, 24))
    xy = (np.arange(24) + 0.5) / 24 * 2 - 1
    t = math.tan(math.radians(30)) * 3
    X, Yc = np.meshgrid(xy * t, -xy * t)
    r2 = X**2 + Yc**2 + 1.0
    cos = 1.0 / np.sqrt(r2)
    class Cosine:  # I = 100 cos(gamma) over the lower hemisphere: 100 pi lm
        def intensity_dir(self, d):
            return 100 * np.maximum(-d[:, 2], 0)

        def flux(self):
            return 100 * math.pi

    for light, I in ((PointEmitter(position=np.array([0, 0, 1.0]), table=Isotropic(100.0)), 100 * np.ones_like(cos)),
                     (PointEmitter(position=np.array([0, 0, 1.0]), table=Cosine()), 100 * cos)):
        scene = quads_scene([floor], diffuse=0.5, point_lights=(light,))
        for sampling in ("all", "one"):
            img = Y(render(scene, cam, RenderSettings(samples=16, direct="rays", light_sampling=sampling)).image)
            expected = 0.5 / math.pi * I * cos / r2
            # the pixel average of a smooth field vs its centre value: < 1 % here
            np.testing.assert_allclose(img, expected, rtol=0.02)


def test_area_light_irradiance_matches_the_form_factor():
    """Irradiance under the centre of a square emitter (side a, height h, radiance Le):
    E = pi Le F, F from the closed form for a differential area below a rectangle's corner."""
    a, h, Le = 1.0, 0.5, 100.0
    emitter = rect(-a / 2, a / 2, -a / 2, a / 2, h, facing=-1)
    tiny = rect(-1e-3, 1e-3, -1e-3, 1e-3, 0.0)
    scene = quads_scene([emitter, tiny], emitted=np.array([Le, 0.0]))
    E = triangle_direct_irradiance(scene, np.array([1, 3]), points=16, light_samples=64)  # tiny quad

    def corner(x, y):  # Howell C-11: differential area to a parallel rectangle over its corner
        X, Yr = x / h, y / h
        return (X / math.sqrt(1 + X**2) * math.atan(Yr / math.sqrt(1 + X**2))
                + Yr / math.sqrt(1 + Yr**2) * math.atan(X / math.sqrt(1 + Yr**2))) / (2 * math.pi)

    expected = math.pi * Le * 4 * corner(a / 2, a / 2)
    np.testing.assert_allclose(Y(E), expected, rtol=0.01)  # 1024 stratified samples


# ---------------------------------------------------------------------------------------------
# jittered vs regular grid on a checkerboard above the grid's Nyquist frequency


def _square_wave_integral(x, s):
    """Integral from 0 to x of the square wave +1 on [2ks, (2k+1)s), -1 on the rest."""
    k = np.floor(x / s)
    r = x - k * s
    return np.where(k % 2 == 0, r, s - r)


def test_jittered_grid_beats_regular_grid_on_a_checkerboard():
    W = H = 24
    s = 0.13  # checker square, pixels: 3.8 cycles per pixel, above the 4 x 4 grid's Nyquist (2)
    depth = 2.0
    cam = Camera(eye=[0, 0, 0], look_at=[0, 0, -1], up=[0, 1, 0], fov=30, resolution=(W, H))
    px = cam.pixel_size_at(depth)
    x0 = -W / 2 * px  # image left edge on the plane; image top edge y = +H/2 px
    n = int(math.ceil(W / s)) + 1
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    xa = x0 + i.ravel() * s * px
    yb = H / 2 * px - j.ravel() * s * px  # row j spans pixels-y [j s, (j + 1) s) downwards
    quads = np.stack([np.stack([xa, yb - s * px, np.full_like(xa, -depth)], 1),
                      np.stack([xa + s * px, yb - s * px, np.full_like(xa, -depth)], 1),
                      np.stack([xa + s * px, yb, np.full_like(xa, -depth)], 1),
                      np.stack([xa, yb, np.full_like(xa, -depth)], 1)], axis=1)
    value = ((i.ravel() + j.ravel()) % 2).astype(float)  # 1 where floor(u/s) + floor(v/s) is odd
    scene = quads_scene(quads, value)
    # analytic pixel averages: checker = 1/2 - 1/2 sq(u) sq(v), separable over the pixel box
    edges = np.arange(W + 1, dtype=float)
    avg = np.diff(_square_wave_integral(edges, s))
    truth = 0.5 - 0.5 * avg[None, :H] * avg[:W, None].T
    err = {}
    for sampler in ("regular", "jittered", "random"):
        img = render(scene, cam, RenderSettings(samples=16, sampler=sampler, seed=1)).image[..., 0]
        err[sampler] = float(np.sqrt(np.mean((img - truth) ** 2)))
    assert err["jittered"] < 0.5 * err["regular"], err  # regular aliases (Moire), jitter is noise
    assert err["jittered"] < err["random"], err
    # the jittered error is the stratified estimator's: about 0.12 at 16 samples
    assert err["jittered"] < 0.16, err


# ---------------------------------------------------------------------------------------------
# a mirror reflects the solution


MIRROR_ROOM = """
[materials.wall]
reflectance = [0.6, 0.5, 0.4]
[materials.panel]
reflectance = 0.0
emittance = 3000
[materials.mirror]
reflectance = 0.0
specular = 0.9

[[surfaces]]
box = { min = [0, 0, 0], max = [2, 2, 2] }
material = "wall"
[[surfaces]]
polygon = [[0.6, 0.6, 1.99], [0.6, 1.4, 1.99], [1.4, 1.4, 1.99], [1.4, 0.6, 1.99]]
material = "panel"
[[surfaces]]
polygon = [[0.1, 0.1, 0.001], [1.9, 0.1, 0.001], [1.9, 1.9, 0.001], [0.1, 1.9, 0.001]]
material = "mirror"
[solve]
max_patch_area = 0.1
max_element_area = 0.025
"""


def test_mirror_reflects_the_solution(write_scene):
    """A camera looking down at a floor mirror sees the walls at 0.9 times what a camera at the
    mirror image of its position sees of them directly (the image flipped left to right)."""
    from radiosity.results.render import scene_arrays

    scene, sol = solve(write_scene, MIRROR_ROOM)
    arrays = scene_arrays(scene, sol)
    zm = 0.001
    eye, look = np.array([1.0, 0.4, 1.2]), np.array([1.0, 1.0, 0.0])
    cam = Camera(eye=eye, look_at=look, up=[0, 0, 1], fov=30, resolution=(32, 24))
    flip = np.array([1.0, 1.0, -1.0])
    mirrored = Camera(eye=eye * flip + [0, 0, 2 * zm], look_at=look * flip + [0, 0, 2 * zm],
                      up=[0, 0, -1], fov=30, resolution=(32, 24))
    # the regular grid is symmetric under the left-right flip: both cameras trace the same lines
    seen = render(arrays, cam, RenderSettings(samples=16, sampler="regular")).image
    # without the floor and the mirror, the mirrored camera looks up into the room from below
    keep = arrays.triangles[:, :, 2].max(axis=1) > 0.01
    open_below = RenderScene(**{f: (getattr(arrays, f)[keep] if f in PER_TRIANGLE else getattr(arrays, f))
                                for f in RenderScene.__dataclass_fields__})
    direct = render(open_below, mirrored, RenderSettings(samples=16, sampler="regular")).image
    assert Y(seen).min() > 0  # every pixel sees the room in the mirror
    assert Y(direct).max() > 10 * np.median(Y(direct))  # the panel is in view: an edge case
    np.testing.assert_allclose(seen[:, ::-1], 0.9 * direct, rtol=1e-3)  # ray offsets: 1e-4


PER_TRIANGLE = {"triangles", "material", "corners", "half", "element_radiance", "emitted", "thin", "motion"}


def test_specular_paths_in_a_mirror_box_sum_the_series():
    """Inside a closed box of mirrors (specular s) whose walls also show a diffuse radiance L0,
    a path collects L0 (1 + s + ... + s^D) with D = max_depth; a glossy lobe never gains: the
    reciprocal lobe (`raytrace.optics.bsdf`) weighs a bounce s cos_i / max(cos_i, cos_o) <= s and
    loses what falls under the horizon (at r = 0.2 over these paths about 6 %, bound 10 %)."""
    lo, hi = -1.0, 1.0
    faces = [rect(lo, hi, lo, hi, lo), rect(lo, hi, lo, hi, hi, facing=-1)]
    faces += [np.roll(f, 1, axis=1) for f in faces] + [np.roll(f, 2, axis=1) for f in faces]
    s, L0, depth = 0.5, 10.0, 6
    cam = Camera(eye=[0.1, -0.2, 0.05], look_at=[0.5, 1, 0.3], up=[0, 0, 1], fov=80, resolution=(16, 12))
    mirror = Y(render(quads_scene(faces, L0, specular=s), cam,
                      RenderSettings(samples=4, max_depth=depth, min_weight=1e-6)).image)
    np.testing.assert_allclose(mirror, L0 * (1 - s ** (depth + 1)) / (1 - s), rtol=1e-9)
    glossy = Y(render(quads_scene(faces, L0, specular=s, roughness=0.2), cam,
                      RenderSettings(samples=16, max_depth=depth, min_weight=1e-6)).image)
    assert np.all(glossy <= mirror * (1 + 1e-9)) and glossy.mean() > 0.90 * mirror.mean()


def test_pane_and_glass_block_transmit_by_fresnel():
    """Through a pane (thin slab, internal transmittance tau) at normal incidence: T = tau (1-R)^2 /
    (1 - tau^2 R^2); through a solid block, tau (1-R)^2 / (1 - R^2) (R = ((n-1)/(n+1))^2)."""
    n, tau, Lw = 1.5, 0.9, 50.0
    R = ((n - 1) / (n + 1)) ** 2
    wall = rect(-5, 5, -5, 5, -3.0)
    pane = rect(-1, 1, -1, 1, -1.0)
    cam = Camera(eye=[0, 0, 0], look_at=[0, 0, -1], up=[0, 1, 0], fov=2, resolution=(4, 4))
    img = Y(render(quads_scene([wall, pane], np.array([Lw, 0.0]), transmittance=np.array([0.0, tau]),
                               ior=n, thin=np.array([False, True])), cam,
                   RenderSettings(samples=256)).image)
    # the reflected part sees the black background behind the camera; the choice between
    # reflection and transmission is stratified over 256 samples, so the mean is near exact
    np.testing.assert_allclose(img.mean(), Lw * tau * (1 - R) ** 2 / (1 - tau**2 * R**2), rtol=0.01)
    # a glass block 0.5 m thick (outward faces), between the camera and the wall
    lo, hi = np.array([-1, -1, -1.5]), np.array([1, 1, -1.0])
    block = [rect(lo[0], hi[0], lo[1], hi[1], hi[2]), rect(lo[0], hi[0], lo[1], hi[1], lo[2], facing=-1)]
    img = Y(render(quads_scene([wall] + block, np.array([Lw, 0, 0]), transmittance=np.array([0, tau, tau]),
                               ior=n), cam, RenderSettings(samples=256, max_depth=12, min_weight=1e-6)).image)
    np.testing.assert_allclose(img.mean(), Lw * tau * (1 - R) ** 2 / (1 - R**2), rtol=0.01)


# ---------------------------------------------------------------------------------------------
# depth of field and motion blur


def _disk_edge_fraction(t):
    """Fraction of a unit disk on the far side of a line at signed distance -t from its centre."""
    t = np.clip(t, -1.0, 1.0)
    return (np.arccos(-t) + t * np.sqrt(1.0 - t * t)) / np.pi


def _pixel_average(f, cols, k=64):
    sub = (np.arange(k) + 0.5) / k
    return np.array([f(c + sub).mean() for c in cols])


def test_depth_of_field_sharp_focal_plane_and_thin_lens_blur():
    W, H = 96, 48
    f, d, A = 4.0, 2.0, 0.2  # focus distance, near card depth, lens radius (m)
    cam = Camera(eye=[0, 0, 0], look_at=[0, 0, -1], up=[0, 1, 0], fov=40, resolution=(W, H),
                 aperture=A, focus_distance=f)
    big = 20.0
    background = [rect(-big, 0, -big, big, -f), rect(0, big, -big, big, -f)]  # edge at column 48
    col_edge = 72.0
    x_card = (2 * col_edge / W - 1) * cam.tan_half_fov[0] * d  # the card's edge at column 72
    card = rect(x_card, big, -big, 0.0, -d)  # bottom half of the image only
    scene = quads_scene(background + [card], np.array([0.0, 1.0, 3.0]))
    img = render(scene, cam, RenderSettings(samples=64, seed=2)).image[..., 0]
    cols = np.arange(W)
    # focal plane (top rows, away from the card's blurred top edge): as sharp as a pinhole
    top = img[: H // 2 - 8].mean(axis=0)
    np.testing.assert_allclose(top, (cols >= 48).astype(float), atol=0.02)
    # near card: the edge spread of a disk of radius c = A |d - f| / d on the focal plane
    R = A * abs(d - f) / d / cam.pixel_size_at(f)  # pixels (4.4)
    bottom = img[H // 2 + 8:].mean(axis=0)
    behind = (cols >= 48).astype(float)  # the background (sharp), 1 around the card's edge
    expected = behind + (3.0 - behind) * _pixel_average(
        lambda x: _disk_edge_fraction((x - col_edge) / R), cols)
    np.testing.assert_allclose(bottom, expected, atol=0.05)
    # the blur width (5 % to 95 % of the step) is the circle of confusion's: 2 R times 0.80
    frac = (bottom - 1.0) / 2.0
    width = np.interp(0.95, frac[60:90], cols[60:90]) - np.interp(0.05, frac[60:90], cols[60:90])
    assert abs(width - 2 * R * 0.8) < 1.0, (width, R)


@pytest.mark.parametrize("function", ["box", "gaussian"])
def test_motion_blur_width_equals_the_motion(function):
    W, H = 64, 16
    depth, motion_px = 3.0, 20.0
    cam = Camera(eye=[0, 0, 0], look_at=[0, 0, -1], up=[0, 1, 0], fov=40, resolution=(W, H),
                 shutter_open=0.0, shutter_close=1.0, shutter_function=function)
    px = cam.pixel_size_at(depth)
    x0_col = 22.0  # the card's edge at time 0
    x0 = (x0_col - W / 2) * px
    card = rect(-20, x0, -5, 5, -depth)
    scene = quads_scene([card], 1.0, motion=np.array([[motion_px * px, 0, 0]]))
    img = render(scene, cam, RenderSettings(samples=64, seed=5)).image[..., 0].mean(axis=0)
    if function == "box":
        covered = lambda x: 1.0 - np.clip((x - x0_col) / motion_px, 0, 1)  # noqa: E731
    else:
        k = 3.0  # sigma = interval / 6, truncated at +-3 sigma
        tn = stats.truncnorm(-k, k, loc=0.5, scale=1 / 6)
        covered = lambda x: tn.sf(np.clip((x - x0_col) / motion_px, 0, 1))  # noqa: E731
    expected = _pixel_average(covered, np.arange(W))
    np.testing.assert_allclose(img, expected, atol=0.03)
    if function == "box":
        ramp = np.flatnonzero((img > 0.01) & (img < 0.99))
        assert abs(len(ramp) - motion_px) <= 2  # the blur is as wide as the motion


def test_shutter_times_are_stratified_and_inside_the_interval():
    u = (np.arange(1000) + 0.5) / 1000
    box = shutter_times(u, 0.25, 0.75, "box")
    np.testing.assert_allclose(box, 0.25 + 0.5 * u)
    g = shutter_times(u, 0.0, 1.0, "gaussian")
    assert np.all(np.diff(g) > 0) and g.min() >= 0 and g.max() <= 1
    assert abs(g.mean() - 0.5) < 1e-9 and abs(g.std() - 1 / 6) < 0.01


# ---------------------------------------------------------------------------------------------
# samplers and camera


def test_sample_tables_are_stratified_per_pixel():
    n = 16
    tables = SampleTables(n, dims2=3, dims1=3, sampler="jittered", rng=np.random.default_rng(0))
    nx, ny = grid_shape(n)
    for d in range(3):
        for k in range(tables.t2.shape[1]):
            cells = np.floor(tables.t2[d, k, :, 0] * nx) * ny + np.floor(tables.t2[d, k, :, 1] * ny)
            assert sorted(cells.tolist()) == list(range(n))
            assert sorted(np.floor(tables.t1[d, k] * n).tolist()) == list(range(n))
    assert grid_shape(16) == (4, 4) and grid_shape(8) == (2, 4) and grid_shape(7) == (1, 7)


def test_camera_frame_and_pixel_footprint():
    cam = Camera(eye=[0, 0, 0], look_at=[0, 0, -1], up=[0, 1, 0], fov=90, resolution=(4, 2))
    o, d = cam.rays(np.array([[2.0, 1.0], [0.0, 0.0], [4.0, 2.0]]))
    np.testing.assert_allclose(d[0], [0, 0, -1], atol=1e-15)
    np.testing.assert_allclose(d[1] * 1.5, [-1, 0.5, -1])  # top left: x left, y up
    np.testing.assert_allclose(d[2] * 1.5, [1, -0.5, -1])
    assert cam.pixel_size_at(2.0) == pytest.approx(1.0)


# ---------------------------------------------------------------------------------------------
# outputs and bad input


def test_render_views_writes_photometric_exr_and_png(write_scene, tmp_path):
    import OpenEXR
    from PIL import Image

    from radiosity.results.render import render_views
    from raytrace.image import read_exr

    scene, sol = solve(write_scene, ROOM_WITH_PANEL.format(extra=""))
    out = tmp_path / "out"
    paths = render_views(scene, sol, out, view="floor", samples=4, exposure=0.01)
    assert paths == [out / "floor.exr", out / "floor.png"]
    assert sorted(p.name for p in out.iterdir()) == ["floor.exr", "floor.png"]  # no temp files
    img = read_exr(paths[0])
    assert img.dtype == np.float32 and img.shape == (36, 48, 3)
    with OpenEXR.File(str(paths[0])) as f:
        assert f.header()["whiteLuminance"] == 1.0
    # luminance (Y) in cd/m2: the floor's own solution, B / pi
    floor = (sol.normal[:, 2] > 0.9) & (sol.centroid[:, 2] < 0.01)
    L_floor = (sol.radiosity[floor] @ LUMINOUS) / np.pi
    y = Y(img)
    assert L_floor.min() * 0.95 < np.median(y[-6:]) < L_floor.max() * 1.05
    png = Image.open(paths[1])
    assert png.mode == "RGB" and png.size == (48, 36)


def test_tone_map_auto_exposure_and_atomic_png(tmp_path):
    from raytrace.image import auto_exposure, tone_map, write_png

    rgb = np.full((4, 4, 3), 50.0)
    assert auto_exposure(rgb) == pytest.approx(0.18 / 50.0)
    out = tone_map(rgb)
    assert out.dtype == np.uint8 and 0 < out[0, 0, 0] < 255
    assert np.all(tone_map(rgb, exposure=1.0) == 255)
    write_png(tmp_path / "a.png", out)
    assert [p.name for p in tmp_path.iterdir()] == ["a.png"]


def test_render_views_bad_options(write_scene, tmp_path):
    from radiosity.results.render import render_views

    scene, sol = solve(write_scene, FURNACE)
    with pytest.raises(InputError, match="no view named 'nope'"):
        render_views(scene, sol, tmp_path, view="nope")
    with pytest.raises(InputError, match="--samples"):
        render_views(scene, sol, tmp_path, samples=0)
    with pytest.raises(InputError, match="--direct"):
        render_views(scene, sol, tmp_path, direct="both")
    with pytest.raises(InputError, match="--exposure"):
        render_views(scene, sol, tmp_path, exposure=-1.0)
    assert not any(tmp_path.glob("*.exr"))
    no_views = load_scene(write_scene(FURNACE.split("[[views]]")[0], "noviews.toml"))
    with pytest.raises(InputError, match="no \\[\\[views\\]\\]"):
        render_views(no_views, sol, tmp_path)


def test_motion_and_shutter_reach_the_renderer(write_scene):
    from radiosity.results.render import camera_from_view, scene_arrays

    text = FURNACE.replace('material = "w"\n', 'material = "w"\nmotion = [0.1, 0, 0]\n', 1).replace(
        "samples = 4\n", 'samples = 4\nshutter = { open = 0.25, close = 0.5, function = "gaussian" }\n')
    scene, sol = solve(write_scene, text)
    arrays = scene_arrays(scene, sol)
    np.testing.assert_allclose(arrays.motion, np.tile([0.1, 0, 0], (len(arrays.motion), 1)))
    cam = camera_from_view(scene, scene.views[0])
    assert (cam.shutter_open, cam.shutter_close, cam.shutter_function) == (0.25, 0.5, "gaussian")


BAD_BASE = """
[materials.w]
reflectance = 0.5
emittance = 1
[[surfaces]]
box = { min = [0, 0, 0], max = [1, 1, 1] }
material = "w"
SURFACE_EXTRA
[[views]]
eye = [0.5, 0.5, 0.5]
look_at = [1, 0.5, 0.5]
VIEW_EXTRA
"""


@pytest.mark.parametrize("surface, view, key, words", [
    ("", "shutter = 3", "views[0].shutter", "expected a table"),
    ("", "shutter = { open = 1.0, close = 0.5 }", "views[0].shutter.close", "before open"),
    ("", 'shutter = { function = "triangle" }', "views[0].shutter.function", "not one of"),
    ("", "shutter = { opne = 0.0 }", "views[0].shutter.opne", "unknown key"),
    ("", 'shutter = { open = "now" }', "views[0].shutter.open", "expected a number"),
    ("motion = [1, 2]", "", "surfaces[0].motion", "list of 3"),
    ('motion = "fast"', "", "surfaces[0].motion", "list of 3"),
    ("motion = [0, 0, nan]", "", "surfaces[0].motion", "finite"),
])
def test_bad_shutter_and_motion_keys(write_scene, surface, view, key, words):
    path = write_scene(BAD_BASE.replace("SURFACE_EXTRA", surface).replace("VIEW_EXTRA", view), "bad.toml")
    with pytest.raises(InputError) as info:
        load_scene(path)
    msg = info.value.one_line()
    assert "bad.toml" in msg and key in msg and words in msg, msg


def test_closed_transmitting_surfaces_are_solids_the_rest_panes(write_scene, tmp_path):
    from radiosity.scene.geometry import closed_surfaces

    (tmp_path / "cube.obj").write_text(
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
        "f 1 4 3\nf 1 3 2\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\n"
        "f 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n")
    (tmp_path / "sheet.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n")
    scene = load_scene(write_scene("""
[materials.glass]
reflectance = 0.0
transmittance = 0.9
[materials.w]
reflectance = 0.5
emittance = 1
[[surfaces]]
box = { min = [0, 0, 0], max = [1, 1, 1] }
material = "glass"
[[surfaces]]
polygon = [[0, 0, 2], [1, 0, 2], [1, 1, 2], [0, 1, 2]]
material = "glass"
[[surfaces]]
mesh = "cube.obj"
material = "glass"
[[surfaces]]
mesh = "sheet.obj"
material = "w"
"""))
    assert closed_surfaces(scene).tolist() == [True, False, True, False]
