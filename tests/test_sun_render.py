"""The sun in the render: its shadow rays through clear panes (`raytrace.lights`), the bridge
from a ``[sun]`` table (`radiosity.results.render`), and its single scattering in a medium
(`raytrace.volume`: sun shafts).

Each test checks a closed form (the Fresnel slab law of `raytrace.optics.fresnel.slab`, the
single-scattering integral along an eye ray) or the radiosity solution's own light; tolerances
are stated where they are used.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from radiosity.pipeline import scene_settings, solve_scene
from radiosity.results.render import camera_from_view, scene_arrays
from radiosity.scene.load import load_scene
from raytrace.camera import Camera
from raytrace.integrator import RenderSettings, render
from raytrace.lights import Lights, triangle_direct_irradiance
from raytrace.medium import Medium
from raytrace.optics.fresnel import slab
from raytrace.sun import SunLight
from raytrace.volume import VolumeSettings
from test_medium import pixel_rays, room
from test_render import Y, quads_scene, rect

THETA = math.radians(30.0)  # the sun's zenith angle in the closed-form tests
E_DN = 50000.0  # lux, direct normal
TAU, IOR = 0.9, 1.52  # the pane: internal transmittance, index


def t_slab(cos):
    return float(slab(np.array([cos]), np.array([IOR]), np.array([TAU]))[1][0])


def sun_light(theta=THETA, radius=None):
    """The sun at zenith angle theta in the xz plane, its light travelling toward +x and down."""
    travel = np.array([math.sin(theta), 0.0, -math.cos(theta)])
    return SunLight(travel=travel, illuminance=E_DN) if radius is None else \
        SunLight(travel=travel, illuminance=E_DN, angular_radius=radius)


# ---------------------------------------------------------------------------------------------
# shadow rays: the sun through a clear pane


@pytest.mark.parametrize("sampling", ["all", "one"])
def test_floor_under_the_sun_through_a_clear_pane(sampling):
    """A floor (rho 0.5) at z = 0 under a horizontal plane at z = 1: a clear pane for x < -tan
    theta, an opaque black sheet beyond. direct="rays": where the sun's ray crosses the pane the
    floor shows rho / pi E_dn cos theta T_slab(cos theta) (1 %: the disc's spread of cos is
    1e-5, and the solution's part is zero here); behind the sheet it is 0. Fails if the shadow
    rays stop at the pane (0) or ignore its Fresnel slab transmittance (+22 %). The sun is
    sampled by its own ray whichever the light sampling (not in the "one" choice)."""
    x0 = -math.tan(THETA)  # the floor's shadow edge is then at x = 0 (the sun toward -x)
    quads = [rect(-3, 3, -3, 3, 0.0), rect(-6, x0, -6, 6, 1.0, facing=-1), rect(x0, 6, -6, 6, 1.0, facing=-1)]
    scene = quads_scene(quads, diffuse=[0.5, 0.0, 0.0], transmittance=[0.0, TAU, 0.0], ior=IOR,
                        thin=[False, True, False])
    scene = replace(scene, sun=sun_light())
    cam = Camera(eye=[0, 0, 0.9], look_at=[0, 0, 0], up=[0, 1, 0], fov=90, resolution=(20, 20))
    img = Y(render(scene, cam, RenderSettings(samples=4, direct="rays", light_sampling=sampling)).image)
    o, d = pixel_rays(cam)
    x = (o + (0.9 / -d[..., 2])[..., None] * d)[:, :, 0, 0]  # the floor point at each pixel's centre
    lit, dark = x < -0.15, x > 0.15  # a pixel is 0.09 m wide on the floor
    expected = 0.5 / math.pi * E_DN * math.cos(THETA) * t_slab(math.cos(THETA))
    assert lit.sum() > 50 and dark.sum() > 50
    np.testing.assert_allclose(img[lit], expected, rtol=0.01)
    assert np.abs(img[dark]).max() < 1e-6 * expected
    # the same estimator averaged over the floor's triangles (what direct="rays" subtracts):
    # half the floor lit, the other half in the sheet's shadow
    H = triangle_direct_irradiance(scene, np.array([0, 3]), points=256, light_samples=1) @ np.array(
        [0.2126, 0.7152, 0.0722])
    assert H.mean() == pytest.approx(0.5 * E_DN * math.cos(THETA) * t_slab(math.cos(THETA)), rel=0.01)


def test_the_suns_shadow_rays_cross_an_unbounded_medium_to_the_scene_bounds():
    """The pane-and-floor scene of the test above in an absorbing medium without a box
    (sigma_a 0.2 per m): the sun's shadow ray is attenuated over its path inside the scene's
    bounds (up to the plane z = 1: 1 / cos theta), the eye ray over its length t, so
    L = rho / pi E_dn cos theta T_slab exp(-sigma_a (1 / cos theta + t)) (1 %). Fails if the
    sun's ray runs to infinity in the medium (0) or is not attenuated."""
    x0 = -math.tan(THETA)
    quads = [rect(-3, 3, -3, 3, 0.0), rect(-6, x0, -6, 6, 1.0, facing=-1), rect(x0, 6, -6, 6, 1.0, facing=-1)]
    scene = replace(quads_scene(quads, diffuse=[0.5, 0.0, 0.0], transmittance=[0.0, TAU, 0.0], ior=IOR,
                                thin=[False, True, False]), sun=sun_light())
    cam = Camera(eye=[-0.6, 0, 0.9], look_at=[-0.6, 0, 0], up=[0, 1, 0], fov=20, resolution=(6, 6))
    img = Y(render(scene, cam, RenderSettings(samples=16, direct="rays", sampler="regular",
                                              medium=Medium(sigma_a=0.2, sigma_s=0.0))).image)
    o, d = pixel_rays(cam, sub=4)
    t = 0.9 / -d[..., 2]
    cos = math.cos(THETA)
    expected = (0.5 / math.pi * E_DN * cos * t_slab(cos) * np.exp(-0.2 * (1 / cos + t))).mean(axis=-1)
    np.testing.assert_allclose(img, expected, rtol=0.01)


def test_sun_only_scene_has_lights():
    """A scene lit by the sun alone has shadow-ray sources (Lights.any), none of the choice."""
    scene = replace(quads_scene([rect(-1, 1, -1, 1, 0.0)], diffuse=0.5), sun=sun_light())
    lights = Lights(scene)
    assert lights.any and not lights.chosen
    assert not Lights(quads_scene([rect(-1, 1, -1, 1, 0.0)], diffuse=0.5)).any


# ---------------------------------------------------------------------------------------------
# the medium: a sun shaft through a window


SLOT = (0.6, 1.4)  # the window's x range in the ceiling of the box [0, 2]^3
SIGMA_S, G = 0.05, 0.3


def shaft_scene():
    """A black closed box [0, 2]^3 whose ceiling has a clear pane slot x in SLOT, the sun at
    THETA through it."""
    walls = room([0, 0, 0], [2, 2, 2])
    ceiling = [rect(0, SLOT[0], 0, 2, 2.0, facing=-1), rect(SLOT[0], SLOT[1], 0, 2, 2.0, facing=-1),
               rect(SLOT[1], 2, 0, 2, 2.0, facing=-1)]
    quads = [walls[0]] + walls[2:] + ceiling
    nq = len(quads)
    pane = np.zeros(nq, bool)
    pane[nq - 2] = True
    scene = quads_scene(quads, diffuse=0.0, transmittance=np.where(pane, TAU, 0.0), ior=IOR, thin=pane)
    return replace(scene, sun=sun_light())


def shaft_radiance(o, d):
    """The single-scattering integral along eye rays (o, d) (..., 3) in the box: the sun's
    light through the slot, sigma_s p(cos) E_dn T_slab over the chord inside the lit prism,
    with the medium's exp(-sigma_s ...) to the eye and to the pane (closed form in t)."""
    tan, cos = math.tan(THETA), math.cos(THETA)
    toward = np.array([-math.sin(THETA), 0.0, cos])
    # where the ray leaves the box [0, 2]^3 (the far wall, the floor or the ceiling)
    with np.errstate(divide="ignore", invalid="ignore"):
        exits = np.where(d > 0, (2 - o) / d, np.where(d < 0, -o / d, np.inf))
    t_end = exits.min(axis=-1)
    # the window-plane x of the sun ray from o + t d: a + b t
    a = o[..., 0] - (2 - o[..., 2]) * tan
    b = d[..., 0] + d[..., 2] * tan
    with np.errstate(divide="ignore", invalid="ignore"):
        ta = (SLOT[0] - a) / b
        tb = (SLOT[1] - a) / b
    lo = np.clip(np.minimum(ta, tb), 0, t_end)
    hi = np.clip(np.maximum(ta, tb), 0, t_end)
    # exp(-sigma (t + (2 - z(t)) / cos)) = exp(-sigma (2 - o_z) / cos) exp(-k t)
    k = SIGMA_S * (1 - d[..., 2] / cos)
    integral = np.exp(-SIGMA_S * (2 - o[..., 2]) / cos) * (np.exp(-k * lo) - np.exp(-k * hi)) / k
    c = d @ toward  # the cosine between the travel -toward and the leaving direction -d
    phase = (1 - G * G) / (4 * math.pi * (1 + G * G - 2 * G * c) ** 1.5)
    return SIGMA_S * phase * E_DN * t_slab(cos) * integral


@pytest.mark.parametrize("look, lit", [([2.0, 1.0, 1.1], True), ([0.3, 2.0, 1.0], False)])
def test_sun_shaft_through_a_window_matches_the_single_scattering_integral(look, lit):
    """A thin purely scattering medium (sigma_s 0.05 per m, g 0.3) in the black box, single
    scattering only: an eye ray across the sun's shaft sees the closed form of `shaft_radiance`
    (3 % on the mean of the image, 8 % per pixel: 4 x 16 stratified distance samples per
    pixel over a chord of about 40 % of the ray); a ray beside the shaft sees 0. Fails if the
    medium's sun rays stop at the pane, skip its slab transmittance or the phase function."""
    scene = shaft_scene()
    medium = Medium(sigma_a=0.0, sigma_s=SIGMA_S, g=G, box=([0, 0, 0], [2, 2, 2]))
    eye = [0.05, 1.0, 1.0] if lit else [0.3, 0.05, 1.0]
    cam = Camera(eye=eye, look_at=look, up=[0, 0, 1], fov=10, resolution=(6, 6))
    img = Y(render(scene, cam, RenderSettings(samples=16, medium=medium, volume=VolumeSettings(single=4, multiple=0),
                                              max_depth=0)).image)
    o, d = pixel_rays(cam, sub=4)
    expected = shaft_radiance(o, d).mean(axis=-1)
    if lit:
        assert expected.min() > 0
        assert img.mean() == pytest.approx(expected.mean(), rel=0.03)
        np.testing.assert_allclose(img, expected, rtol=0.08)
    else:
        assert expected.max() == 0
        ref = SIGMA_S / (4 * math.pi) * E_DN * 0.4  # the order of the lit rays' radiance
        assert np.abs(img).max() < 1e-3 * ref


def test_single_scattering_from_an_emitter_behind_a_lossless_pane_is_unchanged():
    """An emitting panel (z = 2, facing down) over haze, with and without a horizontal pane at
    z = 1.5 of index 1 and internal transmittance 1 (T_slab = 1 at every angle): both MIS
    strategies of the medium's single scattering (the light-sampled shadow ray and the
    phase-sampled ray) must cross the pane, so the images agree (0.5 %; the same random
    numbers). Fails if the phase-sampled rays stop at the pane (its share, about 10 % here, lost)."""
    quads = [rect(-1, 1, -1, 1, 2.0, facing=-1), rect(-3, 3, -3, 3, 0.0), rect(-3, 3, -3, 3, 1.5, facing=-1)]
    medium = Medium(sigma_a=0.0, sigma_s=0.1, g=0.0)
    cam = Camera(eye=[-1.5, 0, 1.0], look_at=[1.0, 0, 0.0], up=[0, 0, 1], fov=30, resolution=(8, 8))  # to the floor
    settings = RenderSettings(samples=16, medium=medium, volume=VolumeSettings(single=2, multiple=0), max_depth=0)
    imgs = []
    for with_pane in (False, True):
        q = quads if with_pane else quads[:2]
        scene = quads_scene(q, emitted=np.array([100.0, 0, 0][:len(q)]), transmittance=np.array([0, 0, 1.0][:len(q)]),
                            ior=1.0, thin=np.array([False, False, True][:len(q)]))
        imgs.append(Y(render(scene, cam, settings).image))
    assert imgs[1].mean() == pytest.approx(imgs[0].mean(), rel=0.005)


# ---------------------------------------------------------------------------------------------
# a sunny room through the pipeline: --direct rays and --indirect gather against the solution

SUNNY_ROOM = """
[scene]
up = [0, 0, 1]

[site]
sun_direction = [0.3, -0.6, 0.74]
ground_reflectance = 0.0

[sun]
direct_normal_illuminance = 60000

[materials.floor]
reflectance = 0.3
[materials.wall]
reflectance = 0.5
[materials.glass]
transmittance = 0.9
ior = 1.52

[[surfaces]]
name = "floor"
material = "floor"
polygon = [[0, 0, 0], [3, 0, 0], [3, 3, 0], [0, 3, 0]]
[[surfaces]]
name = "ceiling"
material = "wall"
polygon = [[0, 0, 2.5], [0, 3, 2.5], [3, 3, 2.5], [3, 0, 2.5]]
[[surfaces]]
name = "wall y=3"
material = "wall"
polygon = [[0, 3, 0], [3, 3, 0], [3, 3, 2.5], [0, 3, 2.5]]
[[surfaces]]
name = "wall x=0"
material = "wall"
polygon = [[0, 0, 0], [0, 3, 0], [0, 3, 2.5], [0, 0, 2.5]]
[[surfaces]]
name = "wall x=3"
material = "wall"
polygon = [[3, 0, 0], [3, 0, 2.5], [3, 3, 2.5], [3, 3, 0]]
[[surfaces]]
name = "facade west"
material = "wall"
polygon = [[0, 0, 0], [0, 0, 2.5], [0.75, 0, 2.5], [0.75, 0, 0]]
[[surfaces]]
name = "facade east"
material = "wall"
polygon = [[2.25, 0, 0], [2.25, 0, 2.5], [3, 0, 2.5], [3, 0, 0]]
[[surfaces]]
name = "facade sill"
material = "wall"
polygon = [[0.75, 0, 0], [0.75, 0, 0.8], [2.25, 0, 0.8], [2.25, 0, 0]]
[[surfaces]]
name = "facade head"
material = "wall"
polygon = [[0.75, 0, 2.0], [0.75, 0, 2.5], [2.25, 0, 2.5], [2.25, 0, 2.0]]
[[surfaces]]
name = "glazing"
material = "glass"
polygon = [[0.75, 0, 0.8], [0.75, 0, 2.0], [2.25, 0, 2.0], [2.25, 0, 0.8]]

[solve]
max_patch_area = 0.25
max_element_area = 0.06

[[views]]
name = "patch"
eye = [1.6, 2.9, 2.4]
look_at = [1.6, 1.1, 0.0]
up = [0, 0, 1]
fov = 70
resolution = [48, 36]
samples = 16
"""


@pytest.fixture(scope="module")
def sunny_room(tmp_path_factory):
    path = tmp_path_factory.mktemp("sunny") / "scene.toml"
    path.write_text(SUNNY_ROOM)
    scene = load_scene(path)
    return scene, solve_scene(scene, scene_settings(scene, preset="draft"), workers=1)


def edge_width(row):
    """Pixels of a profile between 10 % and 90 % of the way from its dark to its lit level."""
    lo, hi = np.percentile(row, 5), np.percentile(row, 95)
    f = (row - lo) / (hi - lo)
    return int(np.count_nonzero((f > 0.1) & (f < 0.9)))


def test_bridge_fills_the_sun_and_the_environment(sunny_room):
    """RenderScene.sun is the [sun] (travel = -direction, E_dn) and the environment the sky's."""
    scene, sol = sunny_room
    arrays = scene_arrays(scene, sol)
    s = np.array([0.3, -0.6, 0.74]) / np.linalg.norm([0.3, -0.6, 0.74])
    np.testing.assert_allclose(arrays.sun.travel, -s, atol=1e-12)
    np.testing.assert_allclose(arrays.sun.illuminance, 60000.0)
    assert arrays.environment is not None


def test_direct_rays_of_a_sunny_room_agree_with_the_solution_and_are_sharper(sunny_room):
    """--direct rays: the solution keeps only the indirect part (the sun's straight and
    through-pane light is the shadow rays'), so the mean image equals the solution mode's
    (2 %: the mesh's exact caustic element averages against stratified shadow rays; both read
    the elements' constant values here -- the smooth interpolation of the patch's step in the
    solution mode is not flux-conserving, +7 % on this view), and the sun patch's edges are
    sharper (fewer pixels in the 10-90 % rise across the brightest rows, both interpolated).
    Counting the sun twice (the solution whole plus the rays) or stopping the rays at the pane
    (the patch missing) fails it by far more than the tolerance."""
    scene, sol = sunny_room
    cam = camera_from_view(scene, scene.views[0])
    arrays = {mode: scene_arrays(scene, sol, direct=mode) for mode in ("solution", "rays")}
    imgs = {(mode, interp): Y(render(arrays[mode], cam, RenderSettings(direct=mode, samples=16, seed=1,
                                                                        interpolate=interp)).image)
            for mode in ("solution", "rays") for interp in (False, True)}
    ratio = imgs["rays", False].mean() / imgs["solution", False].mean()
    assert ratio == pytest.approx(1.0, abs=0.02)
    sol_img, ray_img = imgs["solution", True], imgs["rays", True]
    rows = np.argsort(sol_img.max(axis=1))[-5:]  # the brightest rows cross the patch
    w_sol = sum(edge_width(sol_img[r]) for r in rows)
    w_ray = sum(edge_width(ray_img[r]) for r in rows)
    assert w_ray < 0.6 * w_sol, (w_ray, w_sol)


def test_indirect_gather_of_a_sunny_room_shows_the_sun_patch(sunny_room):
    """--indirect gather never reads the solution at the first diffuse hit: the sun patch must
    come from the sun's shadow rays through the pane. The floor's mean agrees with the solution
    mode (3 %: final-gather noise at 16 samples x 4 gather rays; the elements' constant values,
    as in the test above)."""
    from raytrace.photons import PhotonSettings

    scene, sol = sunny_room
    arrays = scene_arrays(scene, sol)
    cam = Camera(eye=[1.5, 1.6, 2.4], look_at=[1.5, 1.6, 0.0], up=[0, 1, 0], fov=60, resolution=(32, 32))  # floor only
    sol_img = Y(render(arrays, cam, RenderSettings(samples=16, seed=2, interpolate=False)).image)
    ph = PhotonSettings(global_photons=0, caustic_photons=2000, gather=4)
    gat_img = Y(render(arrays, cam, RenderSettings(samples=16, seed=2, indirect="gather", photons=ph,
                                                   interpolate=False)).image)
    assert gat_img.mean() == pytest.approx(sol_img.mean(), rel=0.03)
    assert gat_img.max() > 0.5 * sol_img.max()  # the patch is there


def test_render_views_builds_the_volume_map_once_for_all_views(sunny_room, tmp_path, monkeypatch):
    """Two views of the sunny room in a scattering haze: `render_views` traces the volume
    photon map once and hands the same map to both renders."""
    import radiosity.results.render as bridge
    import raytrace.integrator as integrator
    import raytrace.volume as volume

    scene, sol = sunny_room
    small = replace(scene.views[0], resolution=(8, 6), samples=1)
    scene = replace(scene, views=[small, replace(small, name="second", eye=[1.0, 2.5, 2.0])],
                    medium=Medium(sigma_a=0.0, sigma_s=0.05))
    calls, maps = [], []
    real_trace, real_render = volume.trace_volume_photons, integrator.render

    def trace(*a, **k):
        calls.append(1)
        return real_trace(*a, **k)

    def spy(*a, **k):
        maps.append(k.get("volume_map"))
        return real_render(*a, **k)

    monkeypatch.setattr(volume, "trace_volume_photons", trace)
    monkeypatch.setattr(integrator, "render", spy)
    monkeypatch.setattr(bridge, "volume_settings", lambda s, preset=None: VolumeSettings(photons=2000))
    bridge.render_views(scene, sol, tmp_path / "img")
    assert len(calls) == 1 and len(maps) == 2
    assert maps[0] is not None and maps[0] is maps[1]
