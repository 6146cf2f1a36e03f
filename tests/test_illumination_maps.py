"""Illumination maps (Arvo 1986): light by way of glass solids and faceted mirrors.

Each map is checked against a reference written here, independently of the code under test:
a glass ball under a point light against a brute-force Monte Carlo light tracer through the same
facets (its own ray-triangle test, Snell's law, unpolarised Fresnel at each face, total
internal reflection, both branches followed); a reflector of a few thousand flat facets around a
point source against the sum of the facets' image sources (I cos / d^2 per facet image, clipped
to the facet).
"""

import math
from pathlib import Path

import numpy as np
import pytest
import trimesh

from radiosity.mesh.build import build_mesh
from radiosity.pipeline import scene_settings
from radiosity.scene.load import load_scene
from radiosity.transport import illumination_maps as im
from radiosity.transport.luminaires import make_sources

#: ring irradiance of the map against the reference (rings RING_WIDTH wide)
RING_TOLERANCE = 0.10
#: the caustic flux on the plane against the reference
FLUX_TOLERANCE = 0.03
#: faceted reflector: ring irradiance of the map against the facets' image sources
FACET_TOLERANCE = 0.03
RING_WIDTH = 0.02

INTENSITY = 100.0  # cd
BALL = dict(centre=np.array([0.0, 0.0, 0.25]), radius=0.05, ior=1.5)
LIGHT = np.array([0.0, 0.0, 1.25])


def _scene(folder: Path, mesh_name: str, material: str, extra_solve: str = "") -> object:
    (folder / "scene.toml").write_text(f"""
[materials.floor]
reflectance = 0.5
[materials.glass]
reflectance = 0.0
transmittance = 1.0
ior = {BALL['ior']}
[materials.mirror]
reflectance = 0.0
specular = 0.9
[[surfaces]]
polygon = [[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]]
material = "floor"
[[surfaces]]
mesh = "{mesh_name}"
material = "{material}"
[[luminaires]]
name = "bulb"
position = {LIGHT.tolist()}
intensity = {INTENSITY}
[solve]
max_patch_area = 0.01
{extra_solve}
""")
    return load_scene(folder / "scene.toml")


def _floor_map(scene):
    st = scene_settings(scene)
    mesh = build_mesh(scene, st.max_patch_area, st.max_element_area)
    res = im.first_shot(scene, mesh, make_sources(scene), st)
    floor_poly = int(mesh.patch_polygon[np.flatnonzero(mesh.patch_surface == 0)[0]])
    return res, res.maps.maps[floor_poly], mesh


def _ring_points(r_max: float, step: float = 0.001):
    g = np.arange(-r_max, r_max + step / 2, step)
    x, y = np.meshgrid(g, g, indexing="ij")
    pts = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    return pts, np.hypot(pts[:, 0], pts[:, 1])


def _map_rings(m, edges):
    pts, r = _ring_points(edges[-1])
    e = m.sample(pts)[:, 1]
    return np.array([e[(r >= a) & (r < b)].mean() for a, b in zip(edges[:-1], edges[1:])])


# --------------------------------------------------------------------------------------------
# the independent light tracer


def _fresnel(cos_i, n1, n2):
    """Unpolarised reflectance and cos of the refracted ray (R = 1 and cos_t = 0 under TIR)."""
    sin_t2 = (n1 / n2) ** 2 * (1.0 - cos_i**2)
    tir = sin_t2 >= 1.0
    cos_t = np.sqrt(np.clip(1.0 - sin_t2, 0.0, 1.0))
    rs = ((n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t)) ** 2
    rp = ((n1 * cos_t - n2 * cos_i) / (n1 * cos_t + n2 * cos_i)) ** 2
    return np.where(tir, 1.0, 0.5 * (rs + rp)), cos_t


def _reference_ball(tri, n_rays, max_events, rng, chunk=16_384):
    """`_reference_ball_chunk` over chunks of rays (the plane tests are (rays, facets) arrays)."""
    parts = [_reference_ball_chunk(tri, min(chunk, n_rays - s), max_events, rng, n_rays)
             for s in range(0, n_rays, chunk)]
    return np.concatenate([p for p, _ in parts]), np.concatenate([w for _, w in parts])


def _reference_ball_chunk(tri, n_rays, max_events, rng, n_total):
    """Flux (lm) landing on the plane z = 0 inside the floor square by way of the faceted ball.

    The ball is convex, so a ray is clipped against its facets' planes (Cyrus-Beck) instead of
    intersecting triangles: an outside ray enters where the last entering plane is crossed, an
    inside ray leaves through the first exiting plane, and a ray that has left never comes back.
    Rays uniform (not stratified) in the cone toward the ball; at every face both branches go on,
    weighted R and 1 - R (unpolarised Fresnel, TIR inside), down to 1e-3 of the ray's flux.
    Returns (points (h, 2), flux (h,))."""
    c = BALL["centre"]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    normal *= np.sign(np.einsum("ij,ij->i", normal, tri[:, 0] - c))[:, None]  # outward
    offset = np.einsum("ij,ij->i", normal, tri[:, 0])
    rad = np.linalg.norm(tri.reshape(-1, 3) - c, axis=1).max()
    cos_max = math.sqrt(1.0 - (rad / np.linalg.norm(c - LIGHT)) ** 2)
    z = 1.0 - rng.random(n_rays) * (1.0 - cos_max)
    phi = 2 * math.pi * rng.random(n_rays)
    s = np.sqrt(1 - z * z)
    d = np.stack([s * np.cos(phi), s * np.sin(phi), -z], axis=1)  # the cone about -z
    w0 = INTENSITY * 2 * math.pi * (1 - cos_max) / n_total
    # entry: the largest t among the planes the ray enters, before the smallest it leaves
    dn = d @ normal.T
    t = (offset[None] - LIGHT @ normal.T) / dn
    t_in = np.where(dn < 0, t, -np.inf).max(axis=1)
    t_out = np.where(dn > 0, t, np.inf).min(axis=1)
    hit = t_in < t_out
    d, face = d[hit], np.where(dn < 0, t, -np.inf).argmax(axis=1)[hit]
    p = LIGHT + t_in[hit, None] * d
    w = np.full(len(d), w0)
    inside = np.zeros(len(d), dtype=bool)
    land_p, land_w = [], []

    def land(pp, dd, ww):
        down = dd[:, 2] < 0
        q = pp[down] - (pp[down, 2] / dd[down, 2])[:, None] * dd[down]
        on = (np.abs(q[:, 0]) <= 0.5) & (np.abs(q[:, 1]) <= 0.5)
        land_p.append(q[on, :2])
        land_w.append(ww[down][on])

    for _ in range(max_events):
        if len(d) == 0:
            break
        n = normal[face]
        cos_i = np.abs(np.einsum("ij,ij->i", d, n))
        nf = np.where(inside[:, None], -n, n)  # the normal toward the arriving ray
        n1 = np.where(inside, BALL["ior"], 1.0)
        n2 = np.where(inside, 1.0, BALL["ior"])
        R, cos_t = _fresnel(cos_i, n1, n2)
        refl = d + 2 * cos_i[:, None] * nf
        eta = (n1 / n2)[:, None]
        refr = eta * d + (eta[:, 0] * cos_i - cos_t)[:, None] * nf
        refr /= np.linalg.norm(refr, axis=1)[:, None]
        # the branches that leave the ball land (or escape); those inside go on to a face
        out_r, out_t = ~inside, inside & (R < 1)
        land(p[out_r], refl[out_r], (R * w)[out_r])
        land(p[out_t], refr[out_t], ((1 - R) * w)[out_t])
        in_r = inside & (R * w > 1e-3 * w0)
        in_t = ~inside & ((1 - R) * w > 1e-3 * w0)
        p = np.concatenate([p[in_r], p[in_t]])
        d = np.concatenate([refl[in_r], refr[in_t]])
        w = np.concatenate([(R * w)[in_r], ((1 - R) * w)[in_t]])
        inside = np.ones(len(d), dtype=bool)
        dn = d @ normal.T
        t = np.where(dn > 1e-12, (offset[None] - p @ normal.T) / np.where(dn > 1e-12, dn, 1.0), np.inf)
        face = t.argmin(axis=1)
        p = p + t[np.arange(len(d)), face][:, None] * d
    return np.concatenate(land_p), np.concatenate(land_w)


@pytest.fixture(scope="module")
def glass_ball(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ball")
    ball = trimesh.creation.icosphere(subdivisions=2, radius=BALL["radius"])
    ball.apply_translation(BALL["centre"])
    ball.export(folder / "ball.obj")
    scene = _scene(folder, "ball.obj", "glass", "specular_depth = 15\nmap_texel = 0.0025")
    res, floor, _ = _floor_map(scene)
    tri = np.asarray(ball.triangles)
    p, w = _reference_ball(tri, 100_000, 30, np.random.default_rng(7))
    return res, floor, p, w


def test_glass_ball_caustic_rings_match_independent_tracer(glass_ball):
    res, floor, p, w = glass_ball
    edges = np.arange(0.0, 0.16 + 1e-9, RING_WIDTH)
    r = np.hypot(p[:, 0], p[:, 1])
    ref = np.array([w[(r >= a) & (r < b)].sum() / (math.pi * (b * b - a * a))
                    for a, b in zip(edges[:-1], edges[1:])])
    got = _map_rings(floor, edges)
    err = np.abs(got / ref - 1)
    assert np.all(err < RING_TOLERANCE), (got, ref, err)


def test_glass_ball_caustic_flux_matches_independent_tracer(glass_ball):
    res, floor, p, w = glass_ball
    got = float(floor.flux[..., 1].sum())
    assert abs(got / w.sum() - 1) < FLUX_TOLERANCE, (got, w.sum())
    # the solve's elements carry exactly the flux splatted into the maps
    assert res.record["elements_lm"] == pytest.approx(res.record["caustic_lm"], rel=1e-9)
    # the rays are aimed at the ball's cone, not the sphere: nearly all of them reach it (the
    # faceted ball's silhouette against its bounding sphere's), and they carry I x the cone
    d = np.linalg.norm(BALL["centre"] - LIGHT)
    cone = INTENSITY * 2 * math.pi * (1 - math.sqrt(1 - (BALL["radius"] / d) ** 2))
    assert 0.95 < res.record["aimed_lm"] / cone < 1.0


# --------------------------------------------------------------------------------------------
# faceted reflector

FOCUS = np.array([0.0, 0.0, 1.0])  # the point source, at the paraboloid's focus
FOCAL = 0.04
SPECULAR = 0.9


REFLECTOR_SCENE = f"""
[materials.floor]
reflectance = 0.5
[materials.mirror]
reflectance = 0.0
specular = {SPECULAR}
[[surfaces]]
polygon = [[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]]
material = "floor"
[[surfaces]]
mesh = "reflector.obj"
material = "mirror"
[[luminaires]]
name = "bulb"
position = {FOCUS.tolist()}
intensity = {INTENSITY}
[solve]
max_patch_area = 0.01
map_texel = 0.005
"""


def _reflector(n_phi=64, n_r=20, r_max=0.15):
    """A paraboloid z = focus + f - r^2 / (4 f) opening downward, cut into flat triangles
    (n_phi x n_r quads, each two facets; a fan at the vertex), normals toward the focus."""
    r = np.linspace(0.0, r_max, n_r + 1)
    phi = np.linspace(0.0, 2 * math.pi, n_phi, endpoint=False)
    ring = lambda k: np.stack([r[k] * np.cos(phi), r[k] * np.sin(phi),  # noqa: E731
                               np.full(n_phi, FOCUS[2] + FOCAL - r[k] ** 2 / (4 * FOCAL))], axis=1)
    tris = []
    for k in range(n_r):
        a, b = ring(k), ring(k + 1)
        a1, b1 = np.roll(a, -1, axis=0), np.roll(b, -1, axis=0)
        if k > 0:
            tris.append(np.stack([a, b, b1], axis=1))
            tris.append(np.stack([a, b1, a1], axis=1))
        else:
            tris.append(np.stack([a, b, b1], axis=1))
    tri = np.concatenate(tris)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    toward = np.einsum("ij,ij->i", n, FOCUS - tri.mean(axis=1)) > 0
    tri[~toward] = tri[~toward][:, ::-1]
    return tri


def _image_sources(tri, points):
    """Irradiance (m,) lux at floor points (normal +z) by way of each flat facet: the source's
    image in the facet's plane, I s cos / d^2, where the line to the image crosses the facet."""
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1)[:, None]
    h = np.einsum("kj,kj->k", FOCUS - tri[:, 0], n)  # the source's height over each facet
    image = FOCUS - 2 * h[:, None] * n  # (k, 3)
    e = np.zeros(len(points))
    for s in range(0, len(points), 512):
        x = points[s:s + 512]
        v = image[None] - x[:, None]  # (m, k, 3) toward the image
        d2 = np.einsum("mkj,mkj->mk", v, v)
        # where x -> image crosses the facet's plane: barycentric inside test
        hx = np.einsum("mkj,kj->mk", x[:, None] - tri[None, :, 0], n)
        t = hx / (hx + h[None])
        y = x[:, None] + t[..., None] * v
        e0, e1 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        q = y - tri[None, :, 0]
        d00, d01, d11 = (e0 * e0).sum(1), (e0 * e1).sum(1), (e1 * e1).sum(1)
        q0, q1 = np.einsum("mkj,kj->mk", q, e0), np.einsum("mkj,kj->mk", q, e1)
        den = d00 * d11 - d01 * d01
        b1 = (d11 * q0 - d01 * q1) / den
        b2 = (d00 * q1 - d01 * q0) / den
        ok = (hx > 0) & (h[None] > 0) & (b1 >= 0) & (b2 >= 0) & (b1 + b2 <= 1)
        cos = np.maximum(v[..., 2], 0) / np.sqrt(d2)
        e[s:s + 512] = np.where(ok, INTENSITY * SPECULAR * cos / d2, 0.0).sum(axis=1)
    return e


def _polar_rings(edges, n_r=4, n_phi=128):
    """Points stratified over each ring (equal areas): list of (m, 3) arrays at z = 0."""
    out = []
    for a, b in zip(edges[:-1], edges[1:]):
        u = (np.arange(n_r) + 0.5) / n_r
        r = np.sqrt(a * a + u * (b * b - a * a))
        phi = (np.arange(n_phi) + 0.5) / n_phi * 2 * math.pi + 0.013
        rr, pp = np.meshgrid(r, phi, indexing="ij")
        out.append(np.stack([(rr * np.cos(pp)).ravel(), (rr * np.sin(pp)).ravel(),
                             np.zeros(rr.size)], axis=1))
    return out


def test_faceted_reflector_map_matches_facet_image_sources(tmp_path):
    tri = _reflector()
    assert len(tri) > 2000
    trimesh.Trimesh(vertices=tri.reshape(-1, 3), faces=np.arange(len(tri) * 3).reshape(-1, 3),
                    process=False).export(tmp_path / "reflector.obj")
    (tmp_path / "scene.toml").write_text(REFLECTOR_SCENE)
    scene = load_scene(tmp_path / "scene.toml")
    objects = im.map_objects(scene)
    assert [o.kind for o in objects] == ["facets"]
    # its facets are the maps': the beam tracer takes them as occluders, casting no caustic
    from radiosity.transport.beams import plan_beams

    trace, _ = plan_beams(scene, make_sources(scene), 4, 1e-3, absorbing={o.surface for o in objects})
    assert trace.caustics == [] and trace.beams == []
    # the floor is a rectangle: its map's node areas are exact (no mesh needed)
    tris, mat, surf = im.scene_triangles(scene)
    paths, _ = im.trace_scene(scene, tris, mat, surf, objects, make_sources(scene), scene_settings(scene))
    floor = im.grid_map([-0.5, -0.5, 0.0], [1.0, 0, 0], [0, 1.0, 0], 0.005)
    on_floor = surf[paths.triangle] == 0
    floor.splat(paths.points[on_floor], paths.flux[on_floor])
    edges = np.arange(0.0, 0.16 + 1e-9, RING_WIDTH)
    rings = _polar_rings(edges)
    ref = np.array([_image_sources(tri, p).mean() for p in rings])
    got = np.array([floor.sample(p)[:, 1].mean() for p in rings])
    err = np.abs(got / ref - 1)
    assert np.all(err < FACET_TOLERANCE), (got, ref, err)


# --------------------------------------------------------------------------------------------
# the pipeline: a first-shot stage, the solution's caustic, the grids, the summary

BALL_SCENE = """
[materials.floor]
reflectance = 0.5
[materials.glass]
reflectance = 0.0
transmittance = 1.0
ior = 1.5
[[surfaces]]
polygon = [[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]]
material = "floor"
[[luminaires]]
name = "bulb"
position = [0, 0, 1.25]
intensity = 100
[[grids]]
name = "low"
origin = [-0.3, -0.3, 0.02]
u = [0.6, 0, 0]
v = [0, 0.6, 0]
spacing = 0.005
[solve]
max_patch_area = 0.01
map_texel = 0.005
backend = "raycast"
rays = 64
"""


def test_pipeline_adds_the_maps_to_direct_caustic_and_grids(tmp_path):
    from radiosity.pipeline import analyze_scene
    from radiosity.results.solution import Solution

    ball = trimesh.creation.icosphere(subdivisions=1, radius=BALL["radius"])
    ball.apply_translation(BALL["centre"])
    ball.export(tmp_path / "ball.obj")
    (tmp_path / "scene.toml").write_text(BALL_SCENE + '[[surfaces]]\nmesh = "ball.obj"\nmaterial = "glass"\n')
    report = analyze_scene(load_scene(tmp_path / "scene.toml"), tmp_path / "out", use_cache=False)
    sol = Solution.load(tmp_path / "out")
    assert "illumination_maps" in sol.summary["stages"]["ran"]
    rec = sol.summary["illumination_maps"]
    floor = sol.surface_id == 0
    # the solution carries the maps' flux on the floor as caustic (direct is straight light only)
    assert float(sol.caustic[floor] @ sol.area[floor]) == pytest.approx(rec["caustic_lm"], rel=1e-6)
    # under the ball the straight shadow rays are blocked: what lights it is the caustic alone
    below = floor & (np.hypot(sol.centroid[:, 0], sol.centroid[:, 1]) < 0.04)
    assert below.sum() == 4
    assert np.all(np.abs(sol.direct[below, 1]) < 1e-6 * sol.caustic[below].max())
    assert sol.caustic[below].min() > 0
    assert sol.maps is not None and len(sol.maps.maps) == 1  # kept at texel resolution
    # ... and shown: the point cloud of the nodes carries the same flux, the glTF a texture
    import pygltflib
    import pyvista as pv

    from radiosity.results.export import export

    cloud = pv.read(tmp_path / "out" / "illumination_maps.vtp")
    assert float(cloud.point_data["illuminance"] @ cloud.point_data["area"]) == pytest.approx(
        rec["caustic_lm"], rel=1e-6)
    export(sol, tmp_path / "lit.glb")
    assert len(pygltflib.GLTF2().load(str(tmp_path / "lit.glb")).images) == 1
    # the render pass reads the map's detail: the floor's elements split to about texel size,
    # each element keeping its mean radiosity
    from radiosity.results.map_display import display_solution

    shown = display_solution(sol)
    assert len(shown.area) > len(sol.area)
    assert shown.radiosity[:, 1].max() > 1.5 * sol.radiosity[:, 1].max()  # the caustic's peaks
    np.testing.assert_allclose(shown.radiosity.T @ shown.area, sol.radiosity.T @ sol.area, rtol=1e-9)
    # the grid 2 cm above the floor takes the rays crossing it: the same flux as the floor map's
    # within its rectangle (what misses the rectangle lands beyond 0.3 m, a fraction of a percent)
    g = report["grids"]["low"]
    grid_flux = g["caustic_avg"] * 0.36
    assert grid_flux == pytest.approx(rec["caustic_lm"], rel=FLUX_TOLERANCE)


def test_scene_without_glass_or_facets_skips_the_maps(tmp_path):
    from radiosity.pipeline import solve_scene

    (tmp_path / "scene.toml").write_text(BALL_SCENE.replace("[[grids]]", "[[x]]").split("[[x]]")[0]
                                         + "[solve]\nmax_patch_area = 0.1\nbackend = \"raycast\"\nrays = 16\n")
    sol = solve_scene(load_scene(tmp_path / "scene.toml"), use_cache=False)
    assert "illumination_maps" not in sol.summary["stages"]["ran"]
    assert "glass" in sol.summary["stages"]["skipped"]["illumination_maps"]
    assert not np.any(sol.caustic)


def test_single_planar_mirror_handed_to_the_maps_matches_its_image_source(tmp_path):
    """A mirror square 0.2 x 0.2 m at z = 1 facing down, a 100 cd source 0.5 m under it: the
    floor's map against the image source at z = 1.5, I s cos / d^2, on rings inside the patch
    of reflected light (|x|, |y| < 0.3 m), and against the beam tracer's caustic polygon on the
    same rings (the same mirror handed to either method): within 2 %."""
    (tmp_path / "scene.toml").write_text(f"""
[materials.floor]
reflectance = 0.5
[materials.mirror]
reflectance = 0.0
specular = {SPECULAR}
[[surfaces]]
polygon = [[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]]
material = "floor"
[[surfaces]]
polygon = [[-0.1, -0.1, 1], [-0.1, 0.1, 1], [0.1, 0.1, 1], [0.1, -0.1, 1]]
material = "mirror"
[[luminaires]]
name = "bulb"
position = [0, 0, 0.5]
intensity = {INTENSITY}
[solve]
map_texel = 0.005
""")
    scene = load_scene(tmp_path / "scene.toml")
    assert im.map_objects(scene) == []  # a planar mirror is the image sources' (and beams')
    objects = [im.MapObject(surface=1, kind="facets", centre=np.array([0, 0, 1.0]), radius=0.1415,
                            area=0.04)]
    tris, mat, surf = im.scene_triangles(scene)
    paths, _ = im.trace_scene(scene, tris, mat, surf, objects, make_sources(scene), scene_settings(scene))
    floor = im.grid_map([-0.5, -0.5, 0.0], [1.0, 0, 0], [0, 1.0, 0], 0.005)
    on = surf[paths.triangle] == 0
    floor.splat(paths.points[on], paths.flux[on])
    edges = np.arange(0.0, 0.28 + 1e-9, RING_WIDTH)
    rings = _polar_rings(edges)
    ref = []
    for p in rings:
        v = np.array([0, 0, 1.5]) - p
        d2 = np.einsum("ij,ij->i", v, v)
        ref.append((INTENSITY * SPECULAR * v[:, 2] / d2**1.5).mean())
    got = np.array([floor.sample(p)[:, 1].mean() for p in rings])
    err = np.abs(got / np.array(ref) - 1)
    assert np.all(err < 0.02), (got, ref, err)
    from radiosity import tolerances
    from radiosity.transport.beams import caustic_at_points, plan_beams
    from raytrace.intersect import Intersector

    trace, _ = plan_beams(scene, make_sources(scene), 1, 1e-3)
    engine = Intersector(tris)
    beams = np.array([caustic_at_points(trace, p, np.tile([0.0, 0.0, 1.0], (len(p), 1)), engine,
                                        tolerances.SURFACE_OFFSET)[0].mean() for p in rings])
    np.testing.assert_allclose(beams, ref, rtol=1e-6)  # the beams are exact here
    assert np.all(np.abs(got / beams - 1) < 0.02), (got, beams)


def test_a_texel_too_small_is_a_one_line_input_error(tmp_path):
    from radiosity.errors import InputError
    from radiosity.pipeline import solve_scene

    (tmp_path / "scene.toml").write_text(BALL_SCENE.split("[[grids]]")[0] + """
[[surfaces]]
box = { min = [-0.1, -0.1, 0.2], max = [0.1, 0.1, 0.4] }
facing = "outward"
material = "glass"
[solve]
map_texel = 0.00001
max_patch_area = 0.1
backend = "raycast"
rays = 16
""")
    with pytest.raises(InputError, match="map_texel") as err:
        solve_scene(load_scene(tmp_path / "scene.toml"), use_cache=False)
    assert "\n" not in str(err.value) and "scene.toml" in str(err.value)
