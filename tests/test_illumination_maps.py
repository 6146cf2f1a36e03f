"""Illumination maps (Arvo 1986): light by way of glass solids and faceted mirrors.

Each map is checked against a reference written here, independently of the code under test:
a glass ball under a point light against a brute-force Monte Carlo light tracer through the same
facets (its own ray-plane clipping, Snell's law, unpolarised Fresnel at each face, total
internal reflection, both branches followed); a reflector of a few thousand flat facets around a
point source against the sum of the facets' image sources (I cos / d^2 per facet image, clipped
to the facet), pointwise or integrated exactly over a region (each facet's footprint clipped to
it, its flux I s times the solid angle the clipped part subtends at the image).
"""

import math
from pathlib import Path

import numba
import numpy as np
import pytest
import shapely
import trimesh

from radiosity.mesh.build import build_mesh
from radiosity.pipeline import scene_settings
from radiosity.scene.load import load_scene
from radiosity.transport import illumination_maps as im
from radiosity.transport import sensor_maps as sm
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


@numba.njit(cache=False)
def _trace_convex(normal, offset, light, dirs, w0, ior, plane_z, max_events, w_min, out):
    """Flux landing on the plane z = plane_z by way of a convex dielectric solid (outward unit
    normals (k, 3), plane offsets (k,)): both branches at every face. Writes rows (x, y, w) of
    ``out`` and returns their count (-1 where ``out`` is too small)."""
    cap = out.shape[0]
    count = 0
    nk = normal.shape[0]
    st = np.empty((max_events + 2, 8))  # x, y, z, dx, dy, dz, w, face (inside the solid)
    for r in range(dirs.shape[0]):
        dx, dy, dz = dirs[r, 0], dirs[r, 1], dirs[r, 2]
        t_in, t_out, f_in = -np.inf, np.inf, -1
        for k in range(nk):
            dn = dx * normal[k, 0] + dy * normal[k, 1] + dz * normal[k, 2]
            if dn != 0.0:
                t = (offset[k] - (light[0] * normal[k, 0] + light[1] * normal[k, 1] + light[2] * normal[k, 2])) / dn
                if dn < 0.0:
                    if t > t_in:
                        t_in, f_in = t, k
                elif t < t_out:
                    t_out = t
        if f_in < 0 or t_in >= t_out or t_in <= 0.0:
            continue
        px, py, pz = light[0] + t_in * dx, light[1] + t_in * dy, light[2] + t_in * dz
        w, f, inside, ev, top = w0, f_in, False, 0, 0
        while True:
            nx, ny, nz = normal[f, 0], normal[f, 1], normal[f, 2]
            cos_i = abs(dx * nx + dy * ny + dz * nz)
            if inside:  # the normal toward the arriving ray
                nx, ny, nz = -nx, -ny, -nz
                n1, n2 = ior, 1.0
            else:
                n1, n2 = 1.0, ior
            sin_t2 = (n1 / n2) ** 2 * (1.0 - cos_i * cos_i)
            if sin_t2 >= 1.0:
                R, cos_t = 1.0, 0.0
            else:
                cos_t = math.sqrt(1.0 - sin_t2)
                rs = ((n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t)) ** 2
                rp = ((n1 * cos_t - n2 * cos_i) / (n1 * cos_t + n2 * cos_i)) ** 2
                R = 0.5 * (rs + rp)
            eta = n1 / n2
            for branch in range(2):  # 0: reflection (R), 1: refraction (1 - R)
                if branch == 0:
                    ww = w * R
                    ox, oy, oz = dx + 2.0 * cos_i * nx, dy + 2.0 * cos_i * ny, dz + 2.0 * cos_i * nz
                else:
                    ww = w * (1.0 - R)
                    k2 = eta * cos_i - cos_t
                    ox, oy, oz = eta * dx + k2 * nx, eta * dy + k2 * ny, eta * dz + k2 * nz
                if ww <= 0.0:
                    continue
                ln = math.sqrt(ox * ox + oy * oy + oz * oz)
                ox, oy, oz = ox / ln, oy / ln, oz / ln
                if (branch == 0) != inside:  # leaves the solid: lands or escapes
                    if oz < 0.0:
                        if count >= cap:
                            return -1
                        t = (plane_z - pz) / oz
                        out[count, 0] = px + t * ox
                        out[count, 1] = py + t * oy
                        out[count, 2] = ww
                        count += 1
                elif ww > w_min and ev + 1 < max_events:  # on to the next face inside
                    best, g = np.inf, -1
                    for k in range(nk):
                        dn = ox * normal[k, 0] + oy * normal[k, 1] + oz * normal[k, 2]
                        if dn > 1e-12:
                            t = (offset[k] - (px * normal[k, 0] + py * normal[k, 1] + pz * normal[k, 2])) / dn
                            if t < best:
                                best, g = t, k
                    if g >= 0:
                        st[top, 0] = px + best * ox; st[top, 1] = py + best * oy; st[top, 2] = pz + best * oz
                        st[top, 3] = ox; st[top, 4] = oy; st[top, 5] = oz
                        st[top, 6] = ww; st[top, 7] = g + 0.5 + ev * nk
                        top += 1
            if top == 0:
                break
            top -= 1
            px, py, pz, dx, dy, dz, w = st[top, 0], st[top, 1], st[top, 2], st[top, 3], st[top, 4], st[top, 5], st[top, 6]
            code = int(st[top, 7])
            ev, f = code // nk + 1, code % nk
            inside = True
    return count


def _reference_convex(tri, light, ior, plane_z, n_rays, rng, *, max_events=30, w_min=1e-3):
    """Landing points (h, 2) m and flux (h,) lm on the plane z = plane_z of an INTENSITY cd point
    source at ``light`` (3,) by way of the convex faceted dielectric solid ``tri`` (k, 3, 3) m.

    The solid is convex, so a ray is clipped against its facets' planes (Cyrus-Beck) instead of
    intersecting triangles: an outside ray enters where the last entering plane is crossed, an
    inside ray leaves through the first exiting plane, and a ray that has left never comes back.
    Rays uniform (not stratified) in the cone about the solid's circumsphere; at every face both
    branches go on, weighted R and 1 - R (unpolarised Fresnel, TIR inside), down to w_min of the
    ray's flux or ``max_events`` faces."""
    light = np.asarray(light, float)
    c = tri.reshape(-1, 3).mean(axis=0)
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    normal *= np.sign(np.einsum("ij,ij->i", normal, tri[:, 0] - c))[:, None]  # outward
    offset = np.einsum("ij,ij->i", normal, tri[:, 0])
    rad = np.linalg.norm(tri.reshape(-1, 3) - c, axis=1).max()
    dist = np.linalg.norm(c - light)
    cos_max = math.sqrt(1.0 - (rad / dist) ** 2)
    axis = (c - light) / dist
    helper = np.array([1.0, 0, 0]) if abs(axis[0]) < 0.9 else np.array([0, 1.0, 0])
    t1 = np.cross(axis, helper)
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(axis, t1)
    z = 1.0 - rng.random(n_rays) * (1.0 - cos_max)
    phi = 2 * math.pi * rng.random(n_rays)
    s = np.sqrt(1 - z * z)
    d = (s * np.cos(phi))[:, None] * t1 + (s * np.sin(phi))[:, None] * t2 + z[:, None] * axis
    w0 = INTENSITY * 2 * math.pi * (1 - cos_max) / n_rays
    cap = 4 * n_rays
    while True:
        out = np.empty((cap, 3))
        k = _trace_convex(normal, offset, light, d, w0, float(ior), float(plane_z), max_events,
                          w_min * w0, out)
        if k >= 0:
            return out[:k, :2], out[:k, 2]
        cap *= 2


def _reference_ball(tri, n_rays, max_events, rng):
    """`_reference_convex` for the ball of BALL under LIGHT: what lands on the floor square
    (|x|, |y| <= 0.5 m at z = 0). Returns (points (h, 2), flux (h,))."""
    p, w = _reference_convex(tri, LIGHT, BALL["ior"], 0.0, n_rays, rng, max_events=max_events)
    on = (np.abs(p[:, 0]) <= 0.5) & (np.abs(p[:, 1]) <= 0.5)
    return p[on], w[on]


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
    from radiosity.scene import tolerances
    from radiosity.transport.beams import caustic_at_points, plan_beams
    from raytrace.intersect import Intersector

    trace, _ = plan_beams(scene, make_sources(scene), 1, 1e-3)
    engine = Intersector(tris)
    beams = np.array([caustic_at_points(trace, p, np.tile([0.0, 0.0, 1.0], (len(p), 1)), engine,
                                        tolerances.SURFACE_OFFSET)[0].mean() for p in rings])
    np.testing.assert_allclose(beams, ref, rtol=1e-6)  # the beams are exact here
    assert np.all(np.abs(got / beams - 1) < 0.02), (got, beams)


def test_a_texel_too_small_is_a_one_line_input_error(tmp_path):
    from radiosity.scene.errors import InputError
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


# --------------------------------------------------------------------------------------------
# at the balanced preset (map_texel 2 cm): a sensor grid resolves at its own spacing


def _grid(half: float, spacing: float, z: float):
    """A square rectangle grid |x|, |y| <= half at height z: (points (n*n, 3) at the cells'
    centres, axes (origin, u, v), shape (n, n)) as `radiosity.results.grids` hands it on."""
    n = int(round(2 * half / spacing))
    g = (np.arange(n) + 0.5) * (2 * half / n) - half
    x, y = np.meshgrid(g, g, indexing="ij")
    pts = np.stack([x.ravel(), y.ravel(), np.full(x.size, z)], axis=1)
    return pts, (np.array([-half, -half, z]), np.array([2 * half, 0, 0.0]), np.array([0, 2 * half, 0.0])), (n, n)


def _ring_sets(points, edges):
    """(rings, points) bool: each ring's grid points (by their distance from the z axis)."""
    r = np.hypot(points[:, 0], points[:, 1])
    return np.array([(r >= a) & (r < b) for a, b in zip(edges[:-1], edges[1:])])


def _paraboloid(n_phi, n_r, r_max, focus, focal):
    """A paraboloid z = focus_z + f - r^2 / (4 f) about the vertical through ``focus``, opening
    downward, cut into flat triangles (n_phi x n_r quads, each two facets; a fan at the vertex),
    normals toward the focus: (k, 3, 3) m."""
    focus = np.asarray(focus, float)
    r = np.linspace(0.0, r_max, n_r + 1)
    phi = np.linspace(0.0, 2 * math.pi, n_phi, endpoint=False)
    ring = lambda k: np.stack([focus[0] + r[k] * np.cos(phi), focus[1] + r[k] * np.sin(phi),  # noqa: E731
                               np.full(n_phi, focus[2] + focal - r[k] ** 2 / (4 * focal))], axis=1)
    tris = []
    for k in range(n_r):
        a, b = ring(k), ring(k + 1)
        a1, b1 = np.roll(a, -1, axis=0), np.roll(b, -1, axis=0)
        tris.append(np.stack([a, b, b1], axis=1))
        if k > 0:
            tris.append(np.stack([a, b1, a1], axis=1))
    tri = np.concatenate(tris)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    toward = np.einsum("ij,ij->i", n, focus - tri.mean(axis=1)) > 0
    tri[~toward] = tri[~toward][:, ::-1]
    return tri


def _solid_angles(apex, a, b, c):
    """Signed solid angles (...,) of triangles a, b, c (..., 3) seen from ``apex`` (3,)
    (Van Oosterom and Strackee 1983)."""
    a, b, c = a - apex, b - apex, c - apex  # apex (3,) or (..., 3)
    la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
    dot = lambda x, y: np.einsum("...j,...j->...", x, y)  # noqa: E731
    num = dot(a, np.cross(b, c))
    return 2 * np.arctan2(num, la * lb * lc + dot(a, b) * lc + dot(a, c) * lb + dot(b, c) * la)


def _image_source_cells(tri, lamp, specular, points, kernel):
    """Flux (m,) lm by one reflection in each flat facet of ``tri`` (normals toward the lamp's
    side) landing in the squares of side ``kernel`` m centred on ``points`` (m, 3), all at one
    height: the lamp's image in the facet's plane lights the facet's footprint (its corners
    projected from the image) by I s cos / d^2, so the flux into a square is I s times the
    solid angle, seen from the image, of the part of the footprint inside it (the footprint
    clipped to the square, a convex polygon: a fan of exact triangle solid angles)."""
    lamp = np.asarray(lamp, float)
    z = float(points[0, 2])
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1)[:, None]
    h = np.einsum("kj,kj->k", lamp - tri[:, 0], n)
    tri, n, h = tri[h > 0], n[h > 0], h[h > 0]
    image = lamp - 2 * h[:, None] * n
    dz = tri[..., 2] - image[:, None, 2]
    assert np.all(dz < 0), "every facet reflects the lamp downward in these scenes"
    x = image[:, None, :2] + ((z - image[:, None, 2]) / dz)[..., None] * (tri[..., :2] - image[:, None, :2])
    prints = shapely.polygons(x)
    k = 0.5 * kernel
    squares = shapely.box(points[:, 0] - k, points[:, 1] - k, points[:, 0] + k, points[:, 1] + k)
    facet, square = shapely.STRtree(squares).query(prints, predicate="intersects")
    rings = shapely.get_exterior_ring(shapely.intersection(prints[facet], squares[square]))
    xy, piece = shapely.get_coordinates(rings, return_index=True)
    start = np.r_[0, np.flatnonzero(np.diff(piece)) + 1]
    first = np.repeat(start, np.diff(np.r_[start, len(piece)]))
    pos = np.arange(len(piece)) - first
    count = np.bincount(piece, minlength=len(rings))[piece]  # the closing vertex repeats the first
    fan = (pos >= 1) & (pos <= count - 3)
    v = np.column_stack([xy, np.full(len(xy), z)])
    idx = np.flatnonzero(fan)
    om = _solid_angles(image[facet[piece[idx]]], v[first[idx]], v[idx], v[idx + 1])
    per_piece = np.zeros(len(rings))
    np.add.at(per_piece, piece[idx], om)
    out = np.zeros(len(points))
    np.add.at(out, square, np.abs(per_piece))
    return INTENSITY * specular * out


REFLECTOR_F = 0.15  # the paraboloid: focal length 15 cm, opening downward
WORK_PLANE = 0.0
LAMP_HEIGHT = 0.5  # the work plane 50 cm below the lamp at the focus


def _balanced_reflector_scene(folder: Path, tri, lamp) -> object:
    trimesh.Trimesh(vertices=tri.reshape(-1, 3), faces=np.arange(len(tri) * 3).reshape(-1, 3),
                    process=False).export(folder / "reflector.obj")
    (folder / "scene.toml").write_text(f"""
[materials.floor]
reflectance = 0.5
[materials.mirror]
reflectance = 0.0
specular = {SPECULAR}
[[surfaces]]
polygon = [[-1, -1, -0.3], [1, -1, -0.3], [1, 1, -0.3], [-1, 1, -0.3]]
material = "floor"
[[surfaces]]
mesh = "reflector.obj"
material = "mirror"
[[luminaires]]
name = "lamp"
position = {list(map(float, lamp))}
intensity = {INTENSITY}
[solve]
preset = "balanced"
""")
    return load_scene(folder / "scene.toml")


@pytest.mark.parametrize("offset", [(0.0, 0.0, 0.0), (0.02, 0.0, 0.0), (0.0, 0.0, -0.03)],
                         ids=["at the focus", "2 cm off the axis", "3 cm below the focus"])
def test_faceted_reflector_rings_at_balanced_match_facet_image_sources(tmp_path, offset):
    """The issue's reflector: a paraboloid of 3008 flat facets (f = 15 cm, r <= 20 cm) opening
    downward over a lamp at its focus (and off it), a work plane 50 cm below the lamp read by a
    1 cm grid, at the balanced preset (map_texel 2 cm): every 5 cm ring of the grid within 3 %
    of the facets' image sources over the same kernels, the beam's flux within 2 %, and every
    ray the lamp sends at the bowl aimed (the rays' cone holds the bowl, the whole sphere of
    directions being its bounding sphere's)."""
    focus = np.array([0.0, 0.0, WORK_PLANE + LAMP_HEIGHT])
    lamp = focus + np.array(offset)
    tri = _paraboloid(64, 24, 0.2, focus, REFLECTOR_F)
    assert 2000 < len(tri) < 10_000
    scene = _balanced_reflector_scene(tmp_path, tri, lamp)
    st = scene_settings(scene)
    assert st.map_texel == pytest.approx(0.02)  # the balanced preset's texel
    pts, axes, shape = _grid(0.35, 0.01, WORK_PLANE)
    got = sm.grid_caustic(scene, [(pts, axes, shape)], st.map_texel, st.specular_depth)[0][:, 1]
    ref = _image_source_cells(tri, lamp, SPECULAR, pts, 0.01) / 0.01**2
    rings = _ring_sets(pts, np.arange(0.0, 0.30 + 1e-9, 0.05))
    g_ring = np.array([got[s].mean() for s in rings])
    r_ring = np.array([ref[s].mean() for s in rings])
    lit = r_ring > 0.05 * r_ring.max()  # the rings the beam lights (the last one its spill)
    err = np.abs(g_ring[lit] / r_ring[lit] - 1)
    assert np.all(err < 0.03), (g_ring, r_ring, err)
    # the beam's flux: every facet's image lights the grid, I s times the facet's solid angle
    omega = np.abs(_solid_angles(lamp, tri[:, 0], tri[:, 1], tri[:, 2])).sum()
    assert float(ref.sum()) * 1e-4 == pytest.approx(INTENSITY * SPECULAR * omega, rel=1e-9)
    assert float(got.sum()) * 1e-4 == pytest.approx(INTENSITY * SPECULAR * omega, rel=0.02)


def test_rays_toward_a_bowl_round_its_lamp_leave_the_other_side_of_the_sphere_alone(tmp_path):
    """A lamp inside the reflector's bounding sphere: the cone the rays are stratified over
    (`object_cone`) holds every point of every facet (the flux aimed at the bowl is I times its
    solid angle, the facets' closed-form sum, to 0.2 %) but not the whole sphere."""
    from radiosity.transport.illumination_maps import object_cone

    focus = np.array([0.0, 0.0, 0.5])
    tri = _paraboloid(64, 24, 0.2, focus, REFLECTOR_F)
    scene = _balanced_reflector_scene(tmp_path, tri, focus)
    (obj,) = im.map_objects(scene)
    assert np.linalg.norm(focus - obj.centre) < obj.radius  # inside its bounding sphere
    axis, cos_max = object_cone(focus, obj)
    assert cos_max > 0.3  # under 73 degrees about the axis: a third of the sphere
    rng = np.random.default_rng(0)
    u = rng.random((len(tri), 64, 2))
    u[u.sum(axis=2) > 1] = 1 - u[u.sum(axis=2) > 1]
    p = tri[:, None, 0] + u[..., :1] * (tri[:, None, 1] - tri[:, None, 0]) + u[..., 1:] * (tri[:, None, 2] - tri[:, None, 0])
    d = (p - focus) / np.linalg.norm(p - focus, axis=2)[..., None]
    assert (d @ axis).min() >= cos_max
    omega = np.abs(_solid_angles(focus, tri[:, 0], tri[:, 1], tri[:, 2])).sum()
    tris, mat, surf = im.scene_triangles(scene)
    paths, _ = im.trace_scene(scene, tris, mat, surf, [obj], make_sources(scene), scene_settings(scene))
    assert paths.aimed_flux[1] == pytest.approx(INTENSITY * omega, rel=2e-3)
    assert paths.flux[:, 1].sum() == pytest.approx(INTENSITY * SPECULAR * omega, rel=2e-3)


GLASS_BALL = dict(radius=0.10, centre=np.array([0.0, 0.0, 0.30]), ior=1.5)  # 20 cm across
GLASS_LIGHT = np.array([0.0, 0.0, 1.30])  # 1 m above the ball's centre, the floor 30 cm below it


@pytest.fixture(scope="module")
def balanced_ball(tmp_path_factory):
    """The issue's ball at the balanced preset: a 1280-facet ball, n = 1.5, 20 cm across, a
    point light 1 m above it, the floor 30 cm below its centre, and the independent tracer's
    landings there (300k rays)."""
    folder = tmp_path_factory.mktemp("balanced_ball")
    ball = trimesh.creation.icosphere(subdivisions=3, radius=GLASS_BALL["radius"])
    ball.apply_translation(GLASS_BALL["centre"])
    ball.export(folder / "ball.obj")
    (folder / "scene.toml").write_text(f"""
[materials.floor]
reflectance = 0.5
[materials.glass]
reflectance = 0.0
transmittance = 1.0
ior = {GLASS_BALL['ior']}
[[surfaces]]
polygon = [[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]]
material = "floor"
[[surfaces]]
mesh = "ball.obj"
material = "glass"
[[luminaires]]
name = "bulb"
position = {GLASS_LIGHT.tolist()}
intensity = {INTENSITY}
[solve]
preset = "balanced"
""")
    scene = load_scene(folder / "scene.toml")
    p, w = _reference_convex(np.asarray(ball.triangles), GLASS_LIGHT, GLASS_BALL["ior"], 0.0, 300_000,
                             np.random.default_rng(11))
    return scene, p, w


def _binned(p, w, axes, shape):
    """(nu * nv,) lm: the reference landings (h, 2) m, flux (h,) binned into a grid's cells."""
    origin, u, v = axes
    su, sv = np.linalg.norm(u) / shape[0], np.linalg.norm(v) / shape[1]
    i = np.floor((p[:, 0] - origin[0]) / su).astype(int)
    j = np.floor((p[:, 1] - origin[1]) / sv).astype(int)
    ok = (i >= 0) & (i < shape[0]) & (j >= 0) & (j < shape[1])
    out = np.zeros(shape)
    np.add.at(out, (i[ok], j[ok]), w[ok])
    return out.ravel()


def test_glass_ball_caustic_on_a_5mm_grid_at_balanced_matches_independent_tracer(balanced_ball):
    """A 5 mm sensor grid lying on the floor under the ball at the balanced preset (map_texel
    2 cm, which blurred the caustic's centre to 0.86 of the tracer's): every 1.5 cm ring within
    10 % of the independent tracer's landings in the same cells, the central ring (the
    caustic's peak) included, and the grid's flux within 3 %. A grid lying on the floor takes
    the rays that land there (no ray ends before reaching it)."""
    scene, p, w = balanced_ball
    st = scene_settings(scene)
    assert st.map_texel == pytest.approx(0.02)
    pts, axes, shape = _grid(0.2, 0.005, 0.0)
    lift = np.array([0.0, 0.0, 0.001])  # the same grid 1 mm above the floor
    got, lifted = (e[:, 1] for e in sm.grid_caustic(scene, [(pts, axes, shape),
                                                            (pts + lift, (axes[0] + lift, *axes[1:]), shape)],
                                                    st.map_texel, st.specular_depth))
    ref = _binned(p, w, axes, shape) / 0.005**2
    rings = _ring_sets(pts, np.arange(0.0, 0.15 + 1e-9, 0.015))
    g_ring = np.array([got[s].mean() for s in rings])
    r_ring = np.array([ref[s].mean() for s in rings])
    err = np.abs(g_ring / r_ring - 1)
    assert np.all(err < RING_TOLERANCE), (g_ring, r_ring, err)
    assert g_ring[0] == max(g_ring)  # the peak is where the tracer has it, under the ball
    assert float(got.sum()) == pytest.approx(float(ref.sum()), rel=FLUX_TOLERANCE)
    # 1 mm above the floor the grid is crossed, not landed on: the same light
    assert float(lifted.sum()) == pytest.approx(float(got.sum()), rel=0.01)


def test_glass_ball_element_means_at_balanced_match_independent_tracer(balanced_ball):
    """The solution's caustic on the floor's elements (2 cm at balanced) is the flux landing on
    each over its area: against the tracer's landings in the same elements, the elements under
    the caustic's peak within 8 % and the lit elements' RMS within 8 % (each element of the
    2 cm map's mean was 10 % low at the peak and 23 % off in RMS). A refined mesh (what the
    adaptive subdivision hands over) finds its own elements' landings: the flux is the same to
    1e-9 and the elements under the peak within 10 % of the tracer's."""
    scene, p, w = balanced_ball
    st = scene_settings(scene)
    mesh = build_mesh(scene, st.max_patch_area, st.max_element_area)
    res = im.first_shot(scene, mesh, make_sources(scene), st)
    fe = np.flatnonzero(mesh.patch_surface[mesh.elem_patch] == 0)
    cells = shapely.polygons(mesh.vertices[mesh.elem_corners[fe]][..., :2])
    inside = shapely.STRtree(cells).query(shapely.points(p), predicate="within")
    ref = np.zeros(len(fe))
    np.add.at(ref, inside[1], w[inside[0]])
    ref /= mesh.elem_area[fe]
    got = res.irradiance[fe, 1]
    lit = ref > 0.05 * ref.max()
    err = got[lit] / ref[lit] - 1
    assert math.sqrt(float((err**2).mean())) < 0.08, err
    c = mesh.elem_centroid[fe]
    peak = np.hypot(c[:, 0], c[:, 1]) < 0.02
    assert peak.sum() >= 4
    np.testing.assert_allclose(got[peak], ref[peak], rtol=0.08)
    assert res.record["elements_lm"] == pytest.approx(res.record["caustic_lm"], rel=1e-9)
    # a refined mesh (what adaptive subdivision hands over) finds its own elements' landings
    fine = build_mesh(scene, st.max_patch_area, st.max_element_area / 4)
    e_fine = res.maps.element_irradiance(fine)
    assert float(e_fine[:, 1] @ fine.elem_area) == pytest.approx(res.record["caustic_lm"], rel=1e-9)
    ff = np.flatnonzero(fine.patch_surface[fine.elem_patch] == 0)
    cf = fine.elem_centroid[ff]
    peak = np.hypot(cf[:, 0], cf[:, 1]) < 0.01
    inside = shapely.STRtree(shapely.polygons(fine.vertices[fine.elem_corners[ff]][..., :2])).query(
        shapely.points(p), predicate="within")
    ref = np.zeros(len(ff))
    np.add.at(ref, inside[1], w[inside[0]])
    np.testing.assert_allclose(e_fine[ff[peak], 1], ref[peak] / fine.elem_area[ff[peak]], rtol=0.1)
