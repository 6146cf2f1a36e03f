"""Photon maps (`raytrace.photons`) and the two-pass render modes (``indirect="gather"|"photons"``),
checked against closed forms and against the radiosity solution.

Tolerances are stated where they are used: a few standard errors of the Monte Carlo estimate
at the counts used here, plus the draft solve's tolerance where a solution is read.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from radiosity.scene.errors import InputError
from radiosity.pipeline import scene_settings, solve_scene
from radiosity.results.render import element_triangles, render_views, scene_arrays
from radiosity.scene.load import load_scene
from radiosity.scene.photons import photon_settings
from raytrace.camera import Camera, camera_ray
from raytrace.emitters import Isotropic, PointEmitter
from raytrace.integrator import RenderSettings, render
from raytrace.intersect import Intersector
from raytrace.medium import Medium
from raytrace.optics.fresnel import reflectance_scalar
from raytrace.photons import PhotonScene, PhotonSettings, build_maps, trace
from raytrace.photons.maps import PhotonMap
from raytrace.photons.projection import ProjectionMap
from raytrace.scene_arrays import RenderScene

from conftest import ROOT, run_cli

LUMINOUS = np.array([0.2126, 0.7152, 0.0722])
MODES = ("solution", "gather", "photons")


def Y(img):
    return np.asarray(img) @ LUMINOUS


def triangle_scene(tri, material, *, diffuse, transmittance=0.0, specular=0.0, ior=1.5, emitted=None,
                   thin=False, point_lights=()) -> RenderScene:
    """A RenderScene of nt triangles (nt, 3, 3), one element each, nm materials (per-material
    rows (nm, 3) or scalars broadcast), no solution (zeros)."""
    tri = np.asarray(tri, dtype=np.float64)
    nt = len(tri)
    nm = int(np.max(material)) + 1

    def rows(v):
        return np.broadcast_to(np.asarray(v, dtype=np.float64).reshape(-1, 1) if np.ndim(v) == 1
                               else np.asarray(v, dtype=np.float64), (nm, 3)).copy()

    return RenderScene(
        triangles=tri, material=np.asarray(material), corners=np.c_[np.arange(3 * nt).reshape(nt, 3), -np.ones(nt, int)],
        half=np.zeros(nt, np.int8), vertex_radiance=np.zeros((3 * nt, 3)), element_radiance=np.zeros((nt, 3)),
        emitted=np.zeros((nt, 3)) if emitted is None else emitted, diffuse=rows(diffuse),
        specular=rows(specular), transmittance=rows(transmittance), ior=np.full(nm, ior),
        roughness=np.zeros(nm), thin=np.full(nt, thin), motion=np.zeros((nt, 3)), point_lights=point_lights)


def cube_faces(lo, hi, *, inward: bool) -> np.ndarray:
    """(12, 3, 3) triangles of an axis-aligned box, right-hand normals inward or outward."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    c = np.array([[lo[0] if i & 1 == 0 else hi[0], lo[1] if i & 2 == 0 else hi[1], lo[2] if i & 4 == 0 else hi[2]]
                  for i in range(8)])
    quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]  # outward
    out = []
    for a, b, cc, d in quads:
        q = [a, b, cc, d] if not inward else [a, d, cc, b]
        out += [c[[q[0], q[1], q[2]]], c[[q[0], q[2], q[3]]]]
    return np.array(out)


# ---------------------------------------------------------------------------------------------
# photon tracing: flux conservation and equal powers


def test_furnace_photons_conserve_flux_with_equal_powers():
    """A closed box whose walls emit M and reflect rho: photons bounce until Russian roulette ends
    them, so the stored flux per unit wall area is the irradiance B = M / (1 - rho) exactly in
    expectation; every stored photon carries the same luminous power (grey walls: the same RGB
    power). 100 000 photons, mean 2 bounces: the total's standard error is 0.4 %; 1.5 %
    tolerance. The k-nearest estimate at wall centres agrees within 15 % (k = 50: the cone
    filter's noise is ~ 1.5 / sqrt(50) ~ 20 % per point, averaged over 8 points)."""
    rho, M = 0.5, 100.0
    tri = cube_faces([0, 0, 0], [1, 1, 1], inward=True)
    sc = triangle_scene(tri, np.zeros(12, int), diffuse=rho, emitted=np.full((12, 3), M / np.pi))
    res = trace(PhotonScene(sc), 100_000, mode="global", seed=3)
    h = res.hits
    B = M / (1 - rho)
    assert h.power[:, 1].sum() / 6.0 == pytest.approx(B, rel=0.015)
    assert np.ptp(h.power, axis=0).max() < 1e-12 * h.power.max()  # equal powers
    assert h.power[0, 1] == pytest.approx(M * 6.0 / 100_000, rel=1e-9)
    pmap = PhotonMap(h, k=50, max_radius=0.2)
    pts = np.array([[0.5, 0.5, 0], [0.5, 0.5, 1], [0, 0.5, 0.5], [1, 0.5, 0.5], [0.5, 0, 0.5], [0.5, 1, 0.5],
                    [0.3, 0.3, 0], [0.7, 0.6, 1]])
    nrm = np.array([[0, 0, 1], [0, 0, -1], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1.]])
    E = pmap.irradiance(pts, nrm)[:, 1]
    assert E.mean() == pytest.approx(B, rel=0.15)


class CosineDownlight:
    """I(d) = I0 max(-z, 0) in the luminaire frame: flux pi I0 (a Lambertian downlight)."""

    def __init__(self, i0):
        self.i0 = i0

    def intensity_dir(self, d):
        return self.i0 * np.maximum(-np.asarray(d)[:, 2], 0.0)

    def flux(self):
        return math.pi * self.i0


def test_point_emitter_photometric_sampling_is_unbiased_with_nearly_equal_powers():
    """`PointEmitter.sample_photometric`: the mean weight is the flux pi I0 (200 000 samples of a
    weight whose relative spread is ~ 0.25: 0.2 % tolerance), no photon leaves where the
    intensity is 0 with a weight, and the powers' spread is a fifth of uniform sampling's
    (4 pi I(d) over the sphere: relative spread sqrt(16 / 6 - 1) ~ 1.29)."""
    e = PointEmitter(position=np.zeros(3), table=CosineDownlight(100.0), color=np.array([1.0, 0.5, 0.25]))
    rng = np.random.default_rng(0)
    _, d, w = e.sample_photometric(rng.random((200_000, 2)))
    np.testing.assert_allclose(w.mean(axis=0), e.flux(), rtol=2e-3)
    assert np.all(w[d[:, 2] > 0] == 0)
    _, _, wu = e.sample(rng.random((200_000, 2)))
    spread = w[:, 0].std() / w[:, 0].mean()
    assert spread < 0.2 * (wu[:, 0].std() / wu[:, 0].mean())


def test_cone_filter_estimate_is_unbiased_for_a_uniform_density():
    """Photons of power P spread uniformly (stratified: one per cell of a 400 x 400 grid) over a
    unit square: the cone-filtered k-nearest estimate is the density times P, E = n P / A, at
    interior points (0.5 %: the stratified density has no Poisson noise, only the disc's
    discreteness); photons arriving from behind the surface or lying on a surface at 90 degrees
    do not count; beyond the maximum radius of every photon the estimate is 0."""
    from raytrace.photons.tracing import PhotonHits

    rng = np.random.default_rng(2)
    g = 400
    i, j = np.meshgrid(np.arange(g), np.arange(g))
    pos = np.c_[(i.ravel() + rng.random(g * g)) / g, (j.ravel() + rng.random(g * g)) / g, np.zeros(g * g)]
    m = len(pos)
    down = np.tile([0, 0, -1.0], (m, 1))
    up = np.tile([0, 0, 1.0], (m, 1))
    hits = PhotonHits(pos, down, np.full((m, 3), 2.0), up, np.zeros(m, int), np.ones(m, int), np.zeros(m, bool))
    pmap = PhotonMap(hits, k=100, max_radius=0.1)
    q = np.c_[rng.uniform(0.2, 0.8, (200, 2)), np.zeros(200)]
    E = pmap.irradiance(q, np.tile([0, 0, 1.0], (200, 1)))[:, 1]
    assert E.mean() == pytest.approx(2.0 * m, rel=0.005)
    assert np.all(pmap.irradiance(q, np.tile([0, 0, -1.0], (200, 1))) == 0)  # the back side
    assert np.all(pmap.irradiance(q, np.tile([1.0, 0, 0], (200, 1))) == 0)  # a wall at 90 degrees
    assert np.all(pmap.irradiance(q + [0, 0, 0.5], np.tile([0, 0, 1.0], (200, 1))) == 0)  # out of reach


# ---------------------------------------------------------------------------------------------
# a furnace room renders at E / (1 - rho) / pi in every mode

FURNACE = """
[materials.w]
reflectance = 0.5
emittance = 100

[[surfaces]]
box = { min = [0, 0, 0], max = [2, 2, 2] }
material = "w"

[photons]
global = 60000
gather = 4
k = 40

[[views]]
name = "inside"
eye = [1.0, 0.4, 1.1]
look_at = [1.3, 1.8, 0.7]
fov = 100
resolution = [24, 18]
samples = 16
"""


def test_chunked_nearest_query_is_the_brute_force_neighbours(monkeypatch):
    """`raytrace.photons.maps.nearest`, the maps' one kd-tree query, against a brute-force sort
    of all distances: the same k neighbours (distances to 1e-12 m) within the radius, inf and
    the tree's size beyond it, for k = 1 and k = 7, over chunk boundaries (a chunk of 37 points)."""
    from scipy.spatial import cKDTree

    from raytrace.photons import maps

    monkeypatch.setattr(maps, "QUERY_CHUNK", 37)
    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 1, (400, 3))
    q = rng.uniform(-0.1, 1.1, (150, 3))
    tree = cKDTree(pts)
    full = np.linalg.norm(q[:, None] - pts[None], axis=2)
    for k in (1, 7):
        got_d, got_i, rows_seen = [], [], []
        for rows, d, i in maps.nearest(tree, q, k, 0.15):
            assert d.shape == i.shape == (rows.stop - rows.start, k)
            rows_seen.append((rows.start, rows.stop))
            got_d.append(d)
            got_i.append(i)
        assert rows_seen[0][0] == 0 and rows_seen[-1][1] == len(q) and len(rows_seen) == 5
        d, i = np.concatenate(got_d), np.concatenate(got_i)
        order = np.argsort(full, axis=1)[:, :k]
        ref = np.take_along_axis(full, order, axis=1)
        inside = ref <= 0.15
        np.testing.assert_allclose(d[inside], ref[inside], atol=1e-12)
        assert np.array_equal(i[inside], order[inside])
        assert np.all(np.isinf(d[~inside])) and np.all(i[~inside] == len(pts))


@pytest.mark.parametrize("mode", MODES)
def test_furnace_room_renders_B_over_pi_in_every_mode(write_scene, mode):
    """Every pixel sees B / pi = E / (1 - rho) / pi. solution: exact (the solve's 1e-3);
    gather: direct by one shadow ray per sample (an unbiased estimate, ~8 % per pixel at 16
    samples, ~0.5 % on the mean of 432 pixels) plus rho times the gathered solution, 1.5 %;
    photons: the same with the global map read where the gather rays land (its edge bias
    near the room's corners enters with weight rho^2 / (1 + rho + rho^2)), 2 %."""
    scene = load_scene(write_scene(FURNACE))
    sol = solve_scene(scene, scene_settings(scene, preset="draft"), workers=1)
    arrays = scene_arrays(scene, sol)
    v = scene.views[0]
    cam = Camera(eye=v.eye, look_at=v.look_at, up=v.up, fov=v.fov, resolution=v.resolution)
    ps = photon_settings(scene)
    assert (ps.global_photons, ps.gather, ps.k) == (60000, 4, 40)  # the [photons] table reached it
    img = render(arrays, cam, RenderSettings(samples=v.samples, indirect=mode, photons=ps)).image
    expect = 100.0 / (1 - 0.5) / math.pi
    tol = {"solution": 2e-3, "gather": 0.015, "photons": 0.02}[mode]
    assert Y(img).mean() == pytest.approx(expect, rel=tol)


# ---------------------------------------------------------------------------------------------
# the Cornell box: gather and photons agree with the solution; gather shows contact shadows

RES = 32


@pytest.fixture(scope="module")
def cornell():
    scene = load_scene(ROOT / "sample_rooms" / "cornell_box" / "scene.toml")
    sol = solve_scene(scene, scene_settings(scene, preset="balanced"), workers=1)
    arrays = scene_arrays(scene, sol)
    v = scene.views[0]
    cam = Camera(eye=v.eye, look_at=v.look_at, up=v.up, fov=v.fov, resolution=[RES, RES])
    ps = PhotonSettings(global_photons=200_000, caustic_photons=0, gather=8, k=50)
    maps = build_maps(arrays, ps)
    imgs = {m: Y(render(arrays, cam, RenderSettings(samples=16, indirect=m, photons=ps), photon_maps=maps).image)
            for m in MODES}
    # per pixel: the surface its centre and four corners see (-2 where they differ), and the
    # centre's hit point
    tri, elem, _ = element_triangles(sol)
    isect = Intersector(tri)
    ids, hit_points = [], None
    for fx, fy in [(0.5, 0.5), (0.05, 0.05), (0.95, 0.05), (0.05, 0.95), (0.95, 0.95)]:
        xs, ys = np.meshgrid(np.arange(RES) + fx, np.arange(RES) + fy)
        rays = np.array([camera_ray(cam.params, x, y, 0.5, 0.5) for x, y in zip(xs.ravel(), ys.ravel())])
        h = isect.intersect(rays[:, :3], rays[:, 3:])
        ids.append(np.where(h.triangle >= 0, sol.surface_id[elem[np.maximum(h.triangle, 0)]], -1))
        if hit_points is None:
            hit_points = rays[:, :3] + h.t[:, None] * rays[:, 3:]
    ids = np.array(ids)
    sid = np.where((ids == ids[0]).all(axis=0), ids[0], -2)
    return scene, imgs, sid, hit_points, ids[0]


@pytest.mark.parametrize("mode", ["gather", "photons"])
def test_cornell_box_two_pass_modes_agree_with_the_solution_per_wall(cornell, mode):
    """Mean luminance of each wall (the pixels wholly on it) within 2 % of the solution mode's
    (the balanced solve's mesh error and the noise of 16 samples x 8 gather rays, ~0.7 % on a
    wall's mean, both included)."""
    scene, imgs, sid, _, _ = cornell
    names = ["floor", "ceiling", "back wall", "right wall (green)", "left wall (red) b"]
    for name in names:
        i = next(k for k, s in enumerate(scene.surfaces) if s.label == name)
        m = sid.ravel() == i
        assert m.sum() > 50
        ratio = imgs[mode].ravel()[m].mean() / imgs["solution"].ravel()[m].mean()
        assert ratio == pytest.approx(1.0, abs=0.02), (name, ratio)


def test_cornell_box_gather_shows_contact_shadows(cornell):
    """On the floor within 25 mm of a block's foot the gather mode (direct light by shadow rays,
    indirect by the final gather) is darker than the solution's interpolated mesh, by more than
    5 % on average, while on the floor far from the blocks (over 80 mm) the two agree within 3 %."""
    scene, imgs, sid, hit, centre = cornell
    floor = next(k for k, s in enumerate(scene.surfaces) if s.label == "floor")
    on_floor = centre == floor  # the pixel's centre ray lands on the floor
    # the blocks' footprints: their top faces projected onto the floor (x, z in metres)
    feet = [s.polygons[0][:, [0, 2]] for s in scene.surfaces if s.label.endswith("block top")]
    assert len(feet) == 2
    xz = np.where(np.isfinite(hit[:, [0, 2]]), hit[:, [0, 2]], 1e3)
    dist = np.full(len(xz), np.inf)
    for poly in feet:
        for a, b in zip(poly, np.roll(poly, -1, axis=0)):
            t = np.clip(((xz - a) @ (b - a)) / ((b - a) @ (b - a)), 0, 1)
            dist = np.minimum(dist, np.linalg.norm(xz - (a + t[:, None] * (b - a)), axis=1))
    near = on_floor & (dist < 0.025)
    far = on_floor & (dist > 0.08)
    assert near.sum() >= 8 and far.sum() >= 30
    g, s = imgs["gather"].ravel(), imgs["solution"].ravel()
    assert g[near].mean() < 0.95 * s[near].mean()
    assert g[far].mean() == pytest.approx(s[far].mean(), rel=0.03)


# ---------------------------------------------------------------------------------------------
# a glass sphere on a floor under a point light: the caustic's flux


def sphere_scene(R=0.1, gap=0.01, D=1.0, I=100.0, tau=0.9):
    import trimesh

    sph = trimesh.creation.icosphere(subdivisions=4, radius=R)
    zc = R + gap
    st = sph.vertices[sph.faces] + np.array([0, 0, zc])
    floor = np.array([[[-2, -2, 0], [2, -2, 0], [2, 2, 0]], [[-2, -2, 0], [2, 2, 0], [-2, 2, 0]]], float)
    tri = np.concatenate([floor, st])
    mat = np.r_[np.zeros(2, int), np.ones(len(st), int)]
    light = PointEmitter(position=np.array([0, 0, zc + D]), table=Isotropic(I))
    return triangle_scene(tri, mat, diffuse=[0.5, 0.0], transmittance=[0.0, tau], point_lights=(light,))


def test_glass_sphere_caustic_flux_is_the_intercepted_light_times_its_transmittance():
    """Light from an isotropic point source of I cd at distance D above a glass sphere of radius
    R (ior 1.5, internal transmittance tau): the flux that enters and leaves once (two
    refractions) is I int_0^psi_max 2 pi sin(psi) (1 - F(theta_i))^2 tau dpsi with
    sin(theta_i) = (D / R) sin(psi) and F Fresnel's reflectance (the exit sees the same angle),
    the intercepted flux I 2 pi (1 - cos psi_max) times the transmittance. The caustic photons
    that land on the floor after exactly those two events carry it: 2 % (the icosphere's
    facets and 200 000 photons aimed by the projection map, ~0.6 % noise). The caustic map's
    irradiance integrated over the floor gives the flux of all caustic photons within 6 % (the
    cone filter smears the sharp focus). The render shows it: with indirect="gather" the floor
    pixel under the sphere is brighter than the direct light there alone."""
    R, D, I, tau = 0.1, 1.0, 100.0, 0.9
    sc = sphere_scene(R=R, D=D, I=I, tau=tau)
    ps = PhotonScene(sc)
    proj = ProjectionMap(ps)
    assert 0 < proj.fraction[1] < 0.1  # aimed: a small part of the sphere of directions
    res = trace(ps, 200_000, mode="caustic", projection=proj, seed=1)
    h = res.hits
    assert len(h) and h.caustic.all() and (h.position[:, 2] < 1e-6).all()  # only on the floor
    n = 4000
    psi_max = math.asin(R / D)
    psi = (np.arange(n) + 0.5) / n * psi_max
    cos_i = np.sqrt(1 - np.minimum(D / R * np.sin(psi), 1.0) ** 2)
    F = np.array([reflectance_scalar(c, 1.5)[0] for c in cos_i])
    expect = I * np.sum(2 * np.pi * np.sin(psi) * (1 - F) ** 2 * tau) * psi_max / n
    assert expect < I * 2 * np.pi * (1 - math.cos(psi_max)) * tau  # Fresnel losses on top of tau
    two = h.bounces == 2
    assert h.power[two, 1].sum() == pytest.approx(expect, rel=0.02)
    pmap = PhotonMap(h, k=50, max_radius=0.05)
    g = np.linspace(-0.4, 0.4, 161)
    X, Yg = np.meshgrid(g, g)
    pts = np.c_[X.ravel(), Yg.ravel(), np.zeros(X.size)]
    E = pmap.irradiance(pts, np.tile([0, 0, 1.0], (len(pts), 1)))[:, 1]
    assert E.sum() * (g[1] - g[0]) ** 2 == pytest.approx(h.power[:, 1].sum(), rel=0.06)
    # the render: a camera low at the side, looking under the sphere
    cam = Camera(eye=[0.0, -0.5, 0.12], look_at=[0.0, 0.0, 0.0], up=[0, 0, 1], fov=40, resolution=[24, 24])
    maps = build_maps(sc, PhotonSettings(global_photons=0, caustic_photons=100_000, k=50, max_radius=0.05, gather=1),
                      need_global=False)
    assert maps.caustic_map is not None and len(maps.caustic_map)
    img = Y(render(sc, cam, RenderSettings(samples=4, indirect="gather",
                                           photons=PhotonSettings(gather=1)), photon_maps=maps).image)
    no_caustic = Y(render(sc, cam, RenderSettings(samples=4, indirect="gather", photons=PhotonSettings(gather=1)),
                          photon_maps=type(maps)()).image)
    assert img.sum() > no_caustic.sum() * 1.03
    assert img.max() > 2.0 * no_caustic.max()


# ---------------------------------------------------------------------------------------------
# shadow photons


def test_shadow_photons_skip_shadow_rays_without_changing_the_image():
    """A floor under a point light with a square blocker: where the shadow map says a point is
    wholly lit or wholly hidden it agrees with a traced shadow ray at >= 99 % of those points, the
    render with shadow photons traces fewer shadow rays, and its mean differs from the one
    without by less than 1 % (the penumbra of a point light is a line)."""
    floor = np.array([[[-2, -2, 0], [2, -2, 0], [2, 2, 0]], [[-2, -2, 0], [2, 2, 0], [-2, 2, 0]]], float)
    blocker = np.array([[[-0.3, -0.3, 0.5], [-0.3, 0.3, 0.5], [0.3, 0.3, 0.5]],
                        [[-0.3, -0.3, 0.5], [0.3, 0.3, 0.5], [0.3, -0.3, 0.5]]], float)  # faces down
    tri = np.concatenate([floor, blocker])
    light = PointEmitter(position=np.array([0.0, 0.0, 1.5]), table=Isotropic(100.0))
    sc = triangle_scene(tri, np.array([0, 0, 1, 1]), diffuse=[0.5, 0.3], point_lights=(light,))
    ps = PhotonSettings(global_photons=200_000, caustic_photons=0, shadow_photons=True, k=20, gather=1)
    maps = build_maps(sc, ps)
    rng = np.random.default_rng(0)
    pts = np.c_[rng.uniform(-1.5, 1.5, (4000, 2)), np.zeros(4000)]
    nrm = np.tile([0, 0, 1.0], (4000, 1))
    known = maps.shadow_map.visibility(pts, nrm, maps.n_sources)[:, 1]
    v = light.position - pts
    dist = np.linalg.norm(v, axis=1)
    blocked = Intersector(tri).occluded(pts + 1e-6 * nrm, v / dist[:, None], dist - 1e-6)
    k = known >= 0
    assert k.mean() > 0.8  # most points are decided without a ray
    assert np.mean((known[k] == 1) == ~blocked[k]) >= 0.99
    cam = Camera(eye=[0.0, -2.0, 2.0], look_at=[0.0, 0.0, 0.0], up=[0, 0, 1], fov=60, resolution=[32, 32])
    with_sp = render(sc, cam, RenderSettings(samples=4, indirect="gather", photons=ps), photon_maps=maps)
    ps_off = PhotonSettings(global_photons=200_000, caustic_photons=0, shadow_photons=False, k=20, gather=1)
    without = render(sc, cam, RenderSettings(samples=4, indirect="gather", photons=ps_off), photon_maps=maps)
    assert with_sp.stats["rays"]["shadow"] < 0.5 * without.stats["rays"]["shadow"]
    assert Y(with_sp.image).mean() == pytest.approx(Y(without.image).mean(), rel=0.01)


# ---------------------------------------------------------------------------------------------
# the medium hook (the Medium class itself is the media module's)


def test_purely_scattering_medium_keeps_the_furnace_flux_and_stores_volume_photons():
    """A closed furnace filled with a scattering medium of albedo 1: scattering only turns the
    photons, so the flux reaching the walls per unit area is still B = M / (1 - rho) (1.5 %),
    and the volume photons (one per interaction) number about sigma_s times the mean path
    length; with albedo 0.5 the walls receive less."""
    rho, M = 0.5, 100.0
    tri = cube_faces([0, 0, 0], [1, 1, 1], inward=True)
    sc = triangle_scene(tri, np.zeros(12, int), diffuse=rho, emitted=np.full((12, 3), M / np.pi))
    ps = PhotonScene(sc)
    res = trace(ps, 60_000, mode="global", seed=5, medium=Medium(sigma_a=0.0, sigma_s=1.0))
    assert res.hits.power[:, 1].sum() / 6.0 == pytest.approx(M / (1 - rho), rel=0.015)
    assert len(res.volume) > 0.3 * 60_000
    absorbing = trace(ps, 60_000, mode="global", seed=5, medium=Medium(sigma_a=0.5, sigma_s=0.5))
    assert absorbing.hits.power[:, 1].sum() < 0.8 * res.hits.power[:, 1].sum()


# ---------------------------------------------------------------------------------------------
# input: the [photons] table and --indirect


@pytest.mark.parametrize("table, key, words", [
    ("global = -5", "photons.global", "below the minimum"),
    ("k = 2.5", "photons.k", "integer"),
    ("gather = 0", "photons.gather", "below the minimum"),
    ("max_radius = -1", "photons.max_radius", "positive"),
    ("shadow_photons = 1", "photons.shadow_photons", "true or false"),
    ("photons = 10", "photons.photons", "unknown key"),
])
def test_bad_photons_table(write_scene, table, key, words):
    text = FURNACE.replace("[photons]\nglobal = 60000\ngather = 4\nk = 40", "[photons]\n" + table)
    with pytest.raises(InputError) as err:
        load_scene(write_scene(text))
    msg = str(err.value)
    assert key in msg and words in msg and "\n" not in msg


def test_photons_table_lengths_and_presets(write_scene):
    text = FURNACE.replace("k = 40", "k = 40\nmax_radius = 10").replace("[[surfaces]]", "[scene]\nlength_unit = \"cm\"\n\n[[surfaces]]", 1)
    scene = load_scene(write_scene(text))
    assert scene.photons["max_radius"] == pytest.approx(0.1)
    draft = photon_settings(load_scene(write_scene(FURNACE.replace("[photons]\nglobal = 60000\ngather = 4\nk = 40\n", ""))),
                            "draft")
    assert (draft.global_photons, draft.k, draft.gather) == (50_000, 30, 4)


def test_render_indirect_option_bad_combinations(write_scene, tmp_path):
    scene = load_scene(write_scene(FURNACE))
    sol = solve_scene(scene, scene_settings(scene, preset="draft"), workers=1)
    with pytest.raises(InputError, match="--indirect"):
        render_views(scene, sol, tmp_path / "o", indirect="maps")
    with pytest.raises(InputError, match="--direct"):
        render_views(scene, sol, tmp_path / "o", indirect="gather", direct="rays")


def test_cli_render_indirect_gather(write_scene, tmp_path):
    path = write_scene(FURNACE.replace("resolution = [24, 18]", "resolution = [8, 6]").replace("samples = 16", "samples = 1"))
    out = tmp_path / "out"
    r = run_cli("render", path, "-o", out, "--indirect", "gather", "--preset", "draft")
    assert r.returncode == 0, r.stderr
    assert (out / "inside.exr").is_file() and (out / "inside.png").is_file()
    assert "photon maps: none needed" in r.stderr  # no specular material: no caustic map


def test_photon_maps_beyond_memory_are_refused_before_the_solve(write_scene, tmp_path, capsys):
    """50 million global photons in a furnace of reflectance 0.95 would store about 20 photons
    each (survival 0.95: 1 / (1 - 0.95)), ~300 GB: `radiosity render --indirect photons` exits 2
    with one line naming the file and the key, before anything is solved or written; the
    estimate itself follows the module's law (bytes = n (emitted + stored x 1 / (1 - q)))."""
    from cli.main import main
    from radiosity.scene.photons import BYTES_PER_EMITTED, BYTES_PER_STORED, check_photon_memory

    text = FURNACE.replace("reflectance = 0.5", "reflectance = 0.95").replace("global = 60000", "global = 50000000")
    path = write_scene(text)
    rc = main(["render", str(path), "-o", str(tmp_path / "out"), "--indirect", "photons", "-q"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1, err
    assert "scene.toml" in err and "photons" in err and "GB for the photon maps" in err and "at most about" in err
    assert not (tmp_path / "out").exists()
    scene = load_scene(path)
    need = check_photon_memory(scene, {"global": 1000}, memory=1 << 40)
    assert need == pytest.approx(1000 * (BYTES_PER_EMITTED + BYTES_PER_STORED / (1 - 0.95)), rel=1e-6)
    with pytest.raises(InputError, match="at most about"):
        check_photon_memory(scene, {"global": 1000}, memory=int(need / 0.75) - 1)
    check_photon_memory(scene, {"global": 1000}, memory=int(need / 0.75) + 16)  # fits
