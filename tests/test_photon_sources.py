"""Photon sources at infinity (`raytrace.photons.sources`: the sun through its portal, the sky and
the ground from a disc), the pane rule for photons (straight paths through clear panes are the
shadow rays' light: direct, not caustic, not in the volume map) and the one tracer's volume map
(`raytrace.volume_photons.trace_volume_photons` over `raytrace.photons.tracing.trace`).

Every check is a closed form; tolerances are a few standard errors of the Monte Carlo estimate
at the counts used here (stated where used).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from raytrace.emitters import Isotropic, PointEmitter
from raytrace.environment import Environment
from raytrace.medium import Medium
from raytrace.optics import fresnel
from raytrace.photons import PhotonScene, PhotonSettings, build_maps, trace
from raytrace.photons.maps import PhotonMap
from raytrace.sun import SunLight
from raytrace.volume_photons import trace_volume_photons
from test_photons import cube_faces, triangle_scene

E_SUN = 80_000.0  # lux, direct normal


def quad(x0, x1, y0, y1, z, up=True):
    """(2, 3, 3) triangles of a horizontal rectangle, normal +z (up) or -z."""
    a, b, c, d = [x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]
    t = [[a, b, c], [a, c, d]] if up else [[a, c, b], [a, d, c]]
    return np.array(t, dtype=np.float64)


def sun_travel(elevation_deg, azimuth_deg=0.0):
    el, az = math.radians(elevation_deg), math.radians(azimuth_deg)
    return -np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


def floor_estimate(hits, pts, k=100, radius=0.3):
    """(m,) lux (green) of the cone-filtered k-nearest estimate at floor points (m, 3), facing up."""
    return PhotonMap(hits, k=k, max_radius=radius).irradiance(pts, np.tile([0, 0, 1.0], (len(pts), 1)))[:, 1]


def grid_points(x0, x1, y0, y1, n=15):
    g = np.linspace(0, 1, n)
    X, Y = np.meshgrid(x0 + g * (x1 - x0), y0 + g * (y1 - y0))
    return np.c_[X.ravel(), Y.ravel(), np.zeros(X.size)]


# ---------------------------------------------------------------------------------------------
# the sun


def test_sun_photons_on_an_open_floor_and_under_a_half_roof():
    """A 2 m x 2 m floor under the sun at 40 degrees elevation: E = E_dn sin(40 deg). The
    photons that land on it carry E times its area (60 000 photons, all aimed at the floor by
    the portal: the sum's noise is the portal's open-cell count only, 0.5 % tolerance) and the
    k-nearest estimate averaged over 225 interior points is E within 3 % (k = 100: ~14 % per
    point, the points' discs overlapping: about the Poisson noise of the photons under them,
    ~1 %). Under a roof over x < 0 (opaque, 1 m up, the sun's
    azimuth along the roof's edge): no light farther than the search radius into the shadow,
    E beside it (3 %; the lit half's photon sum 2 %); the sun's photons stay out of the shadow map (its sources are the
    luminaires: n_sources = 1 here, the empty area group)."""
    floor = quad(-1, 1, -1, 1, 0.0)
    sun = SunLight(sun_travel(40.0, 90.0), E_SUN, angular_radius=0.0)
    E = E_SUN * math.sin(math.radians(40.0))
    sc = replace(triangle_scene(floor, np.zeros(2, int), diffuse=0.5), sun=sun)
    ps = PhotonScene(sc)
    assert ps.sun_index == ps.n_lights == 1
    res = trace(ps, 60_000, mode="global", seed=1)
    h = res.hits
    assert h.direct.all() and not h.caustic.any() and (h.source == 1).all()
    assert h.power[:, 1].sum() / 4.0 == pytest.approx(E, rel=0.005)
    assert floor_estimate(h, grid_points(-0.7, 0.7, -0.7, 0.7)).mean() == pytest.approx(E, rel=0.03)
    # half roof: x in [-1.5, 0], 1 m up, long enough along y to shade the floor's half (the sun
    # comes from +y: the shadow's edge is x = 0 on the floor)
    roof = quad(-1.5, 0.0, -0.2, 2.6, 1.0)
    sc2 = replace(triangle_scene(np.concatenate([floor, roof]), np.array([0, 0, 1, 1]), diffuse=[0.5, 0.3]),
                  sun=sun)
    maps = build_maps(sc2, PhotonSettings(global_photons=80_000, caustic_photons=0, shadow_photons=True, k=100,
                                          max_radius=0.3))
    on_floor = maps.global_map.hits.position[:, 2] < 1e-9
    hf = maps.global_map.hits.subset(on_floor)
    assert np.all(hf.position[:, 0] > -1e-6)  # nothing in the shadow
    shade = floor_estimate(hf, grid_points(-0.9, -0.35, -0.7, 0.7))
    assert np.all(shade == 0)
    lit = floor_estimate(hf, grid_points(0.35, 0.8, -0.7, 0.7))
    assert lit.mean() == pytest.approx(E, rel=0.03)
    assert hf.power[:, 1].sum() / 2.0 == pytest.approx(E, rel=0.02)  # a third of 80 000: 0.6 %
    assert maps.n_sources == 1 and len(maps.shadow_map.source) == 0  # no luminaire: nothing in it


def test_sun_through_a_clear_pane_is_direct_and_off_a_mirror_is_caustic():
    """Pane: a clear pane (thin, tau 0.9, ior 1.5) over a floor: the photons that reach the floor
    straight through it are direct (not caustic) and carry E T_slab(cos) per unit area (the
    Fresnel slab law of the shadow rays; 1 %), the caustic trace stores none of them. Mirror: a
    vertical mirror (specular 0.9, 1 m2) facing the sun at 45 degrees sends E cos(45) 0.9 A onto
    the floor in front of it as caustic photons (not direct): the caustic trace through the
    sun's specular portal carries that flux within 1 % (40 000 photons all aimed at the mirror)
    and so do the global trace's caustic photons (2 %)."""
    floor = quad(-1, 1, -1, 1, 0.0)
    pane = quad(-1.5, 1.5, -1.5, 1.5, 0.5)
    el = 50.0
    sun = SunLight(sun_travel(el, 30.0), E_SUN, angular_radius=0.0)
    sc = replace(triangle_scene(np.concatenate([floor, pane]), np.array([0, 0, 1, 1]), diffuse=[0.4, 0.0],
                                transmittance=[0.0, 0.9], thin=np.array([False, False, True, True])), sun=sun)
    cos = math.sin(math.radians(el))
    _, T = fresnel.slab(np.array([cos]), np.array([1.5]), np.array([0.9]))
    ps = PhotonScene(sc)
    assert ps.pane.tolist() == [False, False, True, True]
    h = trace(ps, 60_000, mode="global", seed=2).hits
    on = h.position[:, 2] < 1e-9
    straight = on & h.direct
    assert not h.caustic[straight].any()
    assert h.power[straight, 1].sum() / 4.0 == pytest.approx(E_SUN * cos * float(T[0]), rel=0.01)
    assert h.bounces[straight].min() == 1  # they did pass the pane
    caustic = trace(ps, 40_000, mode="caustic", seed=3).hits
    assert len(caustic) == 0
    # a mirror wall at x = 0 facing +x; the sun comes from +x at 45 degrees
    mirror = np.array([[[0, -0.5, 0], [0, 0.5, 0], [0, 0.5, 1]], [[0, -0.5, 0], [0, 0.5, 1], [0, -0.5, 1]]], float)
    ground = quad(0.0, 3.0, -1.5, 1.5, 0.0)
    sun2 = SunLight(sun_travel(45.0, 0.0), E_SUN, angular_radius=0.0)
    sc2 = replace(triangle_scene(np.concatenate([ground, mirror]), np.array([0, 0, 1, 1]), diffuse=[0.5, 0.0],
                                 specular=[0.0, 0.9]), sun=sun2)
    ps2 = PhotonScene(sc2)
    expect = E_SUN * math.cos(math.radians(45.0)) * 0.9 * 1.0
    ch = trace(ps2, 40_000, mode="caustic", seed=4).hits
    assert len(ch) and ch.caustic.all() and not ch.direct.any()
    assert ch.power[:, 1].sum() == pytest.approx(expect, rel=0.01)
    gh = trace(ps2, 80_000, mode="global", seed=5).hits
    assert gh.power[gh.caustic, 1].sum() == pytest.approx(expect, rel=0.02)
    assert not (gh.caustic & gh.direct).any()


# ---------------------------------------------------------------------------------------------
# the sky


@pytest.mark.parametrize("sky", ["uniform", "overcast"])
def test_floor_under_a_sky(sky):
    """A 2 m x 2 m floor (no walls) under a sky: a uniform sky of luminance L gives E = pi L;
    the CIE overcast sky L(Z) = L_z (1 + 2 cos Z) / 3 (tabulated with `Environment.tabulate`)
    gives E = 7 pi L_z / 9. The sum of the photons on the floor over its area within 2.5 %
    (120 000 photons, two thirds from the sky, a third of those land: 0.75 % noise), the
    k-nearest estimate averaged over 225 interior points within 3 %. The ground (2000 cd/m2) lights a square
    facing down under the floor with pi x 2000 (2.5 %, 0.9 % noise; its photons that meet the
    floor's back are absorbed there)."""
    Lz, Lg = 4000.0, 2000.0
    if sky == "uniform":
        env = Environment.tabulate(lambda d: np.full(len(d), Lz), [0, 0, 1], ground=Lg)
        E = math.pi * Lz
    else:
        env = Environment.tabulate(lambda d: Lz * (1 + 2 * d[:, 2]) / 3, [0, 0, 1], ground=Lg)
        E = 7 * math.pi * Lz / 9
    assert env.horizontal_illuminance() == pytest.approx(E, rel=1e-3)
    tri = np.concatenate([quad(-1, 1, -1, 1, 0.0), quad(-1, 1, -1, 1, -0.5, up=False)])
    sc = replace(triangle_scene(tri, np.zeros(4, int), diffuse=0.5), environment=env)
    ps = PhotonScene(sc)
    assert ps.sky_index == 1
    h = trace(ps, 120_000, mode="global", seed=6).hits
    up = h.normal[:, 2] > 0
    assert h.direct.all() and (h.source == 1).all()
    assert h.power[up, 1].sum() / 4.0 == pytest.approx(E, rel=0.025)
    assert h.power[~up, 1].sum() / 4.0 == pytest.approx(math.pi * Lg, rel=0.025)
    assert floor_estimate(h.subset(up), grid_points(-0.7, 0.7, -0.7, 0.7)).mean() == pytest.approx(E, rel=0.03)


def test_environment_sampling_density_matches_its_pdf():
    """`Environment.sample` draws directions with the density `pdf` reports (1/sr): the mean of
    L / pdf is the environment's int L dw (`flux` per unit area, 0.3 %: the weights vary only
    with L over its cell mean), and the fraction of samples below the horizon is the ground's
    share 2 pi L_g / int L dw (0.5 % absolute)."""
    env = Environment.tabulate(lambda d: 1000 * (1 + 2 * d[:, 2]) / 3 + 300 * np.maximum(d[:, 0], 0), [0, 0, 1],
                               ground=200.0)
    rng = np.random.default_rng(0)
    d, pdf = env.sample(rng.random((200_000, 3)))
    np.testing.assert_allclose(env.pdf(d), pdf, rtol=1e-12)
    assert (env.luminance(d) / pdf).mean() == pytest.approx(env.flux(), rel=0.003)
    assert (d[:, 2] < 0).mean() == pytest.approx(2 * math.pi * 200 / env.flux(), abs=0.005)


# ---------------------------------------------------------------------------------------------
# the one volume map


@pytest.mark.parametrize("pane", [False, True])
def test_volume_map_of_a_point_source_in_an_infinite_coloured_medium(pane):
    """An isotropic point source (flux Phi) in an unbounded homogeneous medium, coloured (albedo
    0.75, 0.5, 0.17 per channel) and nothing to escape to (bounds 1000 optical depths away):
    after scattering event j the photon's expected power is Phi albedo^j per channel, and the map
    holds every event after the first (the first is straight: single scattering, the shadow
    rays'), so its total is Phi albedo^2 / (1 - albedo) per channel (150 000 photons; 2 %:
    the spread over seeds is 0.65 % on red, whose power the luminous roulette leaves noisiest). The old loop stored the incoming power at every
    collision, first included. With an invisible clear pane (thin, ior 1, tau 1: T = 1, R = 0)
    0.3 m from the source the total is the same: a photon that crosses it is still straight, so
    its first event there is not stored (counting it would add Phi albedo x ~0.3)."""
    light = PointEmitter(position=np.zeros(3), table=Isotropic(10.0))
    speck = np.array([[[500.0, 500, 500], [500.1, 500, 500], [500, 500.1, 500]]])  # out of reach
    tri, thin = speck, np.array([False])
    if pane:
        tri = np.concatenate([speck, quad(-900, 900, -900, 900, 0.3)])
        thin = np.array([False, True, True])
    sc = triangle_scene(tri, np.r_[0, np.ones(len(tri) - 1, int)], diffuse=[0.0, 0.0][:1 + pane],
                        transmittance=[0.0, 1.0][:1 + pane], ior=1.0, thin=thin, point_lights=(light,))
    medium = Medium(sigma_a=[0.2, 0.3, 0.5], sigma_s=[0.6, 0.3, 0.1])
    alb = medium.albedo
    vm = trace_volume_photons(sc, medium, 150_000, seed=3, bounds=(np.full(3, -1e3), np.full(3, 1e3)))
    got = vm.power.sum(axis=0) / light.flux()
    np.testing.assert_allclose(got, alb ** 2 / (1 - alb), rtol=0.02)
    assert vm.emitted == 150_000 and len(vm) == vm.stats["stored"]
    if pane:
        crossed = vm.positions[:, 2] > 0.3
        assert 0.2 < crossed.mean() < 0.8  # photons did cross the pane


def test_shadow_photons_start_behind_a_clear_pane():
    """A point light above a clear pane over a floor: the floor is lit through the pane (the
    shadow rays pass it), so the shadow map calls the floor under the light visible (1) and
    never hidden: the first-hit rays continue behind the floor, not behind the pane, and the
    floor's photons that came through the pane are direct."""
    light = PointEmitter(position=np.array([0.0, 0.0, 2.0]), table=Isotropic(100.0))
    tri = np.concatenate([quad(-2, 2, -2, 2, 0.0), quad(-3, 3, -3, 3, 1.0)])
    sc = triangle_scene(tri, np.array([0, 0, 1, 1]), diffuse=[0.5, 0.0], transmittance=[0.0, 0.9],
                        thin=np.array([False, False, True, True]), point_lights=(light,))
    maps = build_maps(sc, PhotonSettings(global_photons=60_000, caustic_photons=0, shadow_photons=True, k=20))
    pts = grid_points(-1.0, 1.0, -1.0, 1.0, 9)
    vis = maps.shadow_map.visibility(pts, np.tile([0, 0, 1.0], (len(pts), 1)), maps.n_sources)[:, 1]
    assert (vis == 1).mean() > 0.9 and not (vis == 0).any()


def test_photons_leaving_an_unbounded_medium_end_at_the_scene_bounds():
    """A point light in an unbounded purely scattering medium (albedo 1: without an end a photon
    scatters until the event limit) with nothing around it: photons that leave the bounds (a 2 m
    box) end there, so every stored event lies inside it, and few photons come back to scatter
    twice (optical depth 0.1 to the wall: about 10 % scatter once, ~1 % twice; 20 % allowed)."""
    light = PointEmitter(position=np.zeros(3), table=Isotropic(10.0))
    speck = np.array([[[50.0, 50, 50], [50.1, 50, 50], [50, 50.1, 50]]])
    sc = triangle_scene(speck, np.zeros(1, int), diffuse=0.0, point_lights=(light,))
    vm = trace_volume_photons(sc, Medium(sigma_a=0.0, sigma_s=0.1), 20_000, seed=1,
                              bounds=(np.full(3, -1.0), np.full(3, 1.0)))
    assert 0 < len(vm) < 0.2 * 20_000
    assert np.all(np.abs(vm.positions) <= 1.0 + 1e-9)


def test_volume_map_of_a_scattering_furnace_holds_all_but_the_straight_light():
    """A closed unit cube whose walls emit M = 100 lm/m2 and reflect rho = 0.5, filled with a
    purely scattering isotropic medium (sigma_s = 1 per m): the radiance is B / pi everywhere
    (B = M / (1 - rho)), so S = sigma_s L_i = B / pi; the map leaves out the straight part, the
    walls' emission M / pi arriving unscattered, sigma_s (M / pi) <exp(-sigma_s r)> over the
    directions (r the distance to the wall; a quadrature of 4000 directions per point). Over
    125 points in the cube's inner half (beyond the boundary bias's reach) the map's mean S is
    that difference within 3 % (200 000 photons, k = 200: ~1 % noise); storing the straight
    events too would give B / pi, 35 % more."""
    rho, M = 0.5, 100.0
    tri = cube_faces([0, 0, 0], [1, 1, 1], inward=True)
    sc = triangle_scene(tri, np.zeros(12, int), diffuse=rho, emitted=np.full((12, 3), M / math.pi))
    maps = build_maps(sc, PhotonSettings(global_photons=0, caustic_photons=0, volume_photons=200_000, k=200,
                                         max_radius=0.2), medium=Medium(sigma_a=0.0, sigma_s=1.0))
    g = np.linspace(0.25, 0.75, 5)
    pts = np.stack(np.meshgrid(g, g, g), axis=-1).reshape(-1, 3)
    S = maps.volume_map.in_scattered(pts, np.tile([1.0, 0, 0], (len(pts), 1)))[:, 1]
    rng = np.random.default_rng(0)
    w = rng.normal(size=(4000, 3))
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    with np.errstate(divide="ignore"):
        r = np.min(np.where(w[None] > 0, (1 - pts[:, None]) / w[None], np.where(w[None] < 0, -pts[:, None] / w[None],
                                                                                  np.inf)), axis=2)
    straight = M / math.pi * np.exp(-r).mean(axis=1)
    expect = M / (1 - rho) / math.pi - straight
    assert S.mean() == pytest.approx(expect.mean(), rel=0.03)


# ---------------------------------------------------------------------------------------------
# the sky is seen by the render's rays, not sampled by shadow rays


def _floor_to_wall_factor(a, y0, y1, h, n=400):
    """The view factor from a floor point (its normal +z) at distance a from a vertical wall
    (normal toward the point) spanning y0..y1 (the point at y = 0) and 0..h in height, by the
    midpoint rule over the wall: F = int cos1 cos2 / (pi r^2) dA."""
    y = y0 + (np.arange(n) + 0.5) / n * (y1 - y0)
    z = (np.arange(n) + 0.5) / n * h
    Y, Z = np.meshgrid(y, z)
    r2 = a * a + Y * Y + Z * Z
    return float(np.sum(Z * a / (math.pi * r2 * r2)) * (y1 - y0) * h / n ** 2)


def test_gather_sees_the_sky_in_a_mirror_once():
    """A floor (rho 0.5) before a tall mirror wall (specular 0.9) under a uniform sky of
    luminance L, rendered with ``indirect="gather"``: at a floor point a distance a from the
    mirror the irradiance is pi L (1 - (1 - s) F_m), F_m the view factor to the mirror (the
    mirror shows the sky, times s, where it hides it): the gather rays find the sky by way of
    the mirror. The sky's photons make no caustic map (it would count that light twice: about
    +40 % here). The floor's luminance rho / pi E within 3 % (16 spp x 16 gather rays on 64
    pixels: 0.5 % noise)."""
    from raytrace.camera import Camera
    from raytrace.integrator import RenderSettings, render

    L, s, rho, a = 1000.0, 0.9, 0.5, 0.5
    floor = quad(0.0, 4.0, -2.0, 2.0, 0.0)
    mirror = np.array([[[0, -2, 0], [0, 2, 0], [0, 2, 4]], [[0, -2, 0], [0, 2, 4], [0, -2, 4]]], float)
    env = Environment.tabulate(lambda d: np.full(len(d), L), [0, 0, 1], ground=0.0)
    sc = replace(triangle_scene(np.concatenate([floor, mirror]), np.array([0, 0, 1, 1]), diffuse=[rho, 0.0],
                                specular=[0.0, s]), environment=env)
    ps = PhotonScene(sc)
    assert ps.source_flux("caustic")[ps.sky_index] == 0.0 and ps.source_flux("global")[ps.sky_index] > 0
    cam = Camera(eye=[a, 0.0, 3.0], look_at=[a, 0.0, 0.0], up=[1, 0, 0], fov=1.0, resolution=(8, 8))
    st = RenderSettings(samples=16, indirect="gather",
                        photons=PhotonSettings(global_photons=0, caustic_photons=20_000, gather=16))
    img = render(sc, cam, st).image
    F = _floor_to_wall_factor(a, -2.0, 2.0, 4.0)
    assert 0.3 < F < 0.5
    expect = rho / math.pi * math.pi * L * (1 - (1 - s) * F)
    assert img[..., 1].mean() == pytest.approx(expect, rel=0.03)


def test_the_sky_single_scattering_is_in_the_volume_map():
    """A thin purely scattering medium (sigma_s 0.05 /m) in a 2 x 2 x 1 m box on a black floor,
    open to a uniform sky of luminance L (no shadow ray brings the sky's light into a medium, so
    the sky's first scattering events belong to the volume map, unlike the luminaires' and the
    sun's): the first events' scattered power is sigma_s L int_V int_(upper hemisphere)
    exp(-sigma_s s(x, w)) dw dV, s the path inside the box before x (the reference by 1e6
    independent random points and directions, 0.1 %). 300 000 photons, about 7000 first events:
    4 % (3 standard errors)."""
    L, sig = 1000.0, 0.05
    lo, hi = np.array([-1.0, -1.0, 0.0]), np.array([1.0, 1.0, 1.0])
    floor = quad(-1.1, 1.1, -1.1, 1.1, 0.0)
    marker = np.array([[[1.1, 1.1, 1.0], [1.1, 1.1 - 1e-4, 1.0], [1.1 - 1e-4, 1.1, 1.0]]])  # lifts the bounds
    env = Environment.tabulate(lambda d: np.full(len(d), L), [0, 0, 1], ground=0.0)
    sc = replace(triangle_scene(np.concatenate([floor, marker]), np.zeros(3, int), diffuse=0.0), environment=env)
    medium = Medium(sigma_a=0.0, sigma_s=sig, box=(lo, hi))
    res = trace(PhotonScene(sc), 300_000, mode="volume", seed=11, medium=medium)
    # the reference: x uniform in the box, w uniform on the upper hemisphere (pdf 1 / 2 pi)
    rng = np.random.default_rng(5)
    m = 1_000_000
    x = lo + rng.random((m, 3)) * (hi - lo)
    cz = rng.random(m)
    ph = 2 * math.pi * rng.random(m)
    sz = np.sqrt(1 - cz * cz)
    w = np.c_[sz * np.cos(ph), sz * np.sin(ph), cz]  # toward the sky: s is the path along w to the box's wall
    with np.errstate(divide="ignore"):
        t = np.where(w > 0, (hi - x) / w, np.where(w < 0, (lo - x) / w, np.inf)).min(axis=1)
    expect = sig * L * 2 * math.pi * np.prod(hi - lo) * np.exp(-sig * t).mean()
    v = res.volume
    first = v.bounces == 0
    assert (v.source[first] == 1).all() and first.sum() > 5000
    assert v.power[first, 1].sum() == pytest.approx(expect, rel=0.04)
