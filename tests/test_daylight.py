"""Daylight: skies, the site frame, the sun, light through openings, daylight factors.

The model is CIE 171:2006's daylight cases (5.9 to 5.14): in a black room (rho = 0) the
daylight factor at a point is its sky component, the integral of the sky's luminance over the
opening as seen from the point, over the unobstructed horizontal illuminance.

Closed forms used here (derived in `axial_moments`): for a polygonal opening seen from a point,
with w the zenith (the receiver is horizontal, so cos theta = cos Z = w . u),

    tau1 = integral of (w . u) d omega          (pi times the point-to-polygon form factor)
    tau2 = integral of (w . u)^2 d omega        (its cos^2 moment)

and then DF_uniform = 100 tau1 / pi; DF_overcast = 100 (tau1 + 2 tau2) / (3 * 7 pi / 9)
(L = L_z (1 + 2 cos Z) / 3, E_h = 7 pi L_z / 9).
"""

from __future__ import annotations

import datetime as dt
import functools
import math
from dataclasses import replace

import numpy as np
import pytest

from radiosity.daylight.sky import sky_model
from radiosity.scene.errors import InputError
from radiosity.pipeline import scene_settings, solve_scene
from radiosity.results.grids import evaluate_grids
from radiosity.scene.load import load_scene

UP = np.array([0.0, 0.0, 1.0])
#: hemisphere rays per grid point in the closed-form comparisons (128 x 128 strata), for the
#: directions outside the openings (points outside a closed room), and rays over the openings'
#: solid angle (64 x 64 strata; the grids' default is 32 x 32 at the balanced preset,
#: radiosity.daylight.sky_light.GRID_PORTAL_RAYS, which
#: test_sky_component_worst_points_within_one_percent holds to the issue's 1 % at the 95th
#: percentile)
RAYS = 16384
PORTAL_RAYS = 4096
#: the sky component at a point against a closed form, sampled over the openings' solid angles:
#: relative tolerance (measured: at most 0.2 % in the black rooms, through the panes and under
#: all 15 CIE skies; about 0.05 % on a grid's mean); the mean error over a grid within a third
REL_TOL = 0.005
#: the same where the sky comes from the hemisphere's stratified rays alone (no portal covers
#: the opening): measured over 8 seeds at a corner point of the roof case, standard deviation
#: 5.7 % at 1024 rays, 1.5-2.4 % at 4096, 0.6-0.8 % at 16384, 0.2 % at 65536, no bias beyond
#: 0.06 %: about 4 standard deviations at 16384
HEMISPHERE_TOL = 0.03


# ------------------------------------------------------------------------------------------
# closed forms and reference integrals, written here independently of radiosity.daylight


def axial_moments(poly, x, w):
    """(Omega, tau1, tau2) of the polygon (k, 3) seen from x (3,) about the unit axis w.

    Vertices must run counter-clockwise seen from the far side of the polygon (its right-hand
    normal points away from x). With u_i the unit vectors to the vertices, edge i from u_i to
    u_{i+1} spans the angle Theta_i in the plane with unit normal m_i = u_i x u_{i+1} / |.|, and
    t_i is the unit tangent at u_i toward u_{i+1}. Stokes' theorem on the sphere (Arvo 1995,
    "Applications of irradiance tensors", the recurrence of the axial moments
    (n + 1) tau_n = (n - 1) tau_{n-2} + sum_i (w . m_i) integral_edge (w . u)^(n-1) d theta) gives

        tau1 = 1/2 sum_i Theta_i (w . m_i)                             (Lambert's formula)
        tau2 = 1/3 [Omega + sum_i (w . m_i) ((w . u_i) sin Theta_i + (w . t_i)(1 - cos Theta_i))]

    the edge integral being that of w . (cos theta u_i + sin theta t_i) over 0..Theta_i, and Omega
    the solid angle (Van Oosterom and Strackee 1983)."""
    u = np.asarray(poly, float) - x
    u /= np.linalg.norm(u, axis=1)[:, None]
    omega = 0.0
    for i in range(1, len(u) - 1):
        a, b, c = u[0], u[i], u[i + 1]
        omega += 2 * math.atan2(a @ np.cross(b, c), 1 + a @ b + b @ c + c @ a)
    tau1 = tau2 = 0.0
    for i in range(len(u)):
        a, b = u[i], u[(i + 1) % len(u)]
        th = math.acos(np.clip(a @ b, -1, 1))
        m = np.cross(a, b)
        m /= np.linalg.norm(m)
        t = b - (a @ b) * a
        t /= np.linalg.norm(t)
        tau1 += 0.5 * th * (w @ m)
        tau2 += (w @ m) * ((w @ a) * math.sin(th) + (w @ t) * (1 - math.cos(th)))
    return abs(omega), tau1, (abs(omega) + tau2) / 3


def corner_form_factor(a, b):
    """Point-to-parallel-rectangle form factor, the point under a corner (Howell's C-11):
    a, b = the sides over the height."""
    return (a / math.sqrt(1 + a * a) * math.atan(b / math.sqrt(1 + a * a))
            + b / math.sqrt(1 + b * b) * math.atan(a / math.sqrt(1 + b * b))) / (2 * math.pi)


def opening_integral(poly, x, n_r, weight, nodes=48):
    """Gauss-Legendre quadrature over a parallelogram opening (origin, origin + e1, ..., as its
    first, second and fourth vertices) of weight(u (m, 3)) (u . n_r) |u . n_o| / r^2 dA."""
    poly = np.asarray(poly, float)
    o, e1, e2 = poly[0], poly[1] - poly[0], poly[3] - poly[0]
    g, wg = _leggauss(nodes)
    g, wg = 0.5 * (g + 1), 0.5 * wg
    s, t = np.meshgrid(g, g, indexing="ij")
    pts = (o + s[..., None] * e1 + t[..., None] * e2 - x).reshape(-1, 3)
    nrm = np.cross(e1, e2)
    area = np.linalg.norm(nrm)
    nrm /= area
    r = np.linalg.norm(pts, axis=1)
    u = pts / r[:, None]
    kernel = np.clip(u @ n_r, 0, None) * np.abs(u @ nrm) / r ** 2 * area * np.outer(wg, wg).ravel()
    return float((weight(u) * kernel).sum())


@functools.lru_cache(maxsize=None)
def _leggauss(nodes):
    return np.polynomial.legendre.leggauss(nodes)


def hemisphere_integral(relative, n_z=160, n_a=320):
    """Midpoint rule over (Z, azimuth) of relative(u) cos Z d omega on the upper hemisphere."""
    z = (np.arange(n_z) + 0.5) * (math.pi / 2) / n_z
    a = (np.arange(n_a) + 0.5) * 2 * math.pi / n_a
    Z, A = np.meshgrid(z, a, indexing="ij")
    u = np.stack([np.sin(Z) * np.cos(A), np.sin(Z) * np.sin(A), np.cos(Z)], axis=-1).reshape(-1, 3)
    d_omega = (np.sin(Z) * (math.pi / 2 / n_z) * (2 * math.pi / n_a)).ravel()
    return float((relative(u) * u[:, 2] * d_omega).sum())


# ------------------------------------------------------------------------------------------
# scenes: black rooms 4 x 4 x 3 m with a roof opening or a facade opening

ROOF_OPENING = [[1, 1.5, 3], [3, 1.5, 3], [3, 2.5, 3], [1, 2.5, 3]]  # normal +z: away from the room
FACADE_OPENING = [[1, 0, 1], [3, 0, 1], [3, 0, 2], [1, 0, 2]]  # in the wall y = 0, normal -y


def _room(tmp_path, opening, sky, *, extra="", glazing=None, rho=0.0, grid=None):
    walls = {
        "floor": [[0, 0, 0], [4, 0, 0], [4, 4, 0], [0, 4, 0]],
        "y4": [[0, 4, 0], [4, 4, 0], [4, 4, 3], [0, 4, 3]],
        "x0": [[0, 0, 0], [0, 4, 0], [0, 4, 3], [0, 0, 3]],
        "x4": [[4, 0, 0], [4, 0, 3], [4, 4, 3], [4, 4, 0]],
    }
    if opening == "roof":  # the ceiling in four pieces round x 1..3, y 1.5..2.5
        walls.update({
            "c1": [[0, 0, 3], [0, 4, 3], [1, 4, 3], [1, 0, 3]],
            "c2": [[3, 0, 3], [3, 4, 3], [4, 4, 3], [4, 0, 3]],
            "c3": [[1, 0, 3], [1, 1.5, 3], [3, 1.5, 3], [3, 0, 3]],
            "c4": [[1, 2.5, 3], [1, 4, 3], [3, 4, 3], [3, 2.5, 3]],
            "y0": [[0, 0, 0], [0, 0, 3], [4, 0, 3], [4, 0, 0]],
        })
        pane = [[1, 1.5, 3], [1, 2.5, 3], [3, 2.5, 3], [3, 1.5, 3]]
    else:  # the wall y = 0 in four pieces round x 1..3, z 1..2
        walls.update({
            "ceiling": [[0, 0, 3], [0, 4, 3], [4, 4, 3], [4, 0, 3]],
            "w1": [[0, 0, 0], [0, 0, 3], [1, 0, 3], [1, 0, 0]],
            "w2": [[3, 0, 0], [3, 0, 3], [4, 0, 3], [4, 0, 0]],
            "w3": [[1, 0, 0], [1, 0, 1], [3, 0, 1], [3, 0, 0]],
            "w4": [[1, 0, 2], [1, 0, 3], [3, 0, 3], [3, 0, 2]],
        })
        pane = [[1, 0, 1], [1, 0, 2], [3, 0, 2], [3, 0, 1]]
    lines = ["[scene]", 'name = "daylight test"', "[materials.black]", f"reflectance = {rho}"]
    if glazing is not None:
        lines += ["[materials.glass]", f"transmittance = {glazing[0]}", f"ior = {glazing[1]}"]
    for name, poly in walls.items():
        lines += ["[[surfaces]]", f'name = "{name}"', 'material = "black"', f"polygon = {poly}"]
    if glazing is not None:
        lines += ["[[surfaces]]", 'name = "pane"', 'material = "glass"', f"polygon = {pane}"]
    lines += [grid or "[[grids]]\nname = \"work\"\nheight = 0.8\nspacing = 1.0",
              "[solve]", 'preset = "draft"', 'backend = "raycast"', sky, extra]
    path = tmp_path / "scene.toml"
    path.write_text("\n".join(lines) + "\n")
    return load_scene(path)


def _solve(scene):
    return solve_scene(scene, scene_settings(scene), use_cache=False)


def _df(scene, sol, rays=RAYS, portal_rays=PORTAL_RAYS):
    g = evaluate_grids(scene, sol, n_rays=64, sky_rays=rays, portal_rays=portal_rays)[0]  # few gather rays: rho = 0
    return g, g.daylight_factor


OPENINGS = {"roof": ROOF_OPENING, "facade": FACADE_OPENING}


# ------------------------------------------------------------------------------------------
# the skies


def test_cie_relative_luminance_measured_values():
    """ISO 15469 types 1 and 12, sun at zenith 30 deg (azimuth 0), element at zenith 45 deg,
    azimuth 180 (chi = 75 deg): 0.8325846 and 0.4544524."""
    from radiosity.daylight.sky import Sky

    zs, z = math.radians(30), math.radians(45)
    sun = np.array([0.0, math.sin(zs), math.cos(zs)])
    element = np.array([[0.0, -math.sin(z), math.cos(z)]])
    for kind, expected in ((1, 0.8325846), (12, 0.4544524)):
        rel = Sky(model="cie", horizontal_illuminance=1e4, up=UP, cie_type=kind, sun=sun).relative(element)
        assert rel[0] == pytest.approx(expected, abs=5e-7), kind


def test_sky_normalisation_against_an_independent_integral():
    """Every sky's horizontal illuminance is the one asked for: the integral of L cos Z, here by
    a midpoint rule in (Z, azimuth), against the module's Gauss-Legendre normalisation."""
    from radiosity.daylight.sky import Sky

    sun = np.array([0.4, -0.3, 0.866])
    sun /= np.linalg.norm(sun)
    skies = [Sky(model="uniform", horizontal_illuminance=12000.0, up=UP),
             Sky(model="overcast", horizontal_illuminance=12000.0, up=UP)]
    skies += [Sky(model="cie", horizontal_illuminance=12000.0, up=UP, cie_type=k, sun=sun) for k in range(1, 16)]
    for sky in skies:
        e_h = hemisphere_integral(sky.luminance)
        assert e_h == pytest.approx(12000.0, rel=1e-4), (sky.model, sky.cie_type)
    # the overcast sky's closed form: L_z = 9 E_h / (7 pi), three times brighter at the zenith
    ov = skies[1]
    assert ov.zenith_luminance == pytest.approx(9 * 12000 / (7 * math.pi), rel=1e-12)
    assert ov.luminance(np.array([[1.0, 0, 1e-9]]))[0] == pytest.approx(ov.zenith_luminance / 3, rel=1e-6)


def test_perez_sky_table_takes_the_all_weather_distribution(tmp_path):
    """[sky] model = "perez" with [sun]: the sky's horizontal integral is the diffuse horizontal
    illuminance given, and its distribution is radiosity.daylight.perez's for the sun's direct
    normal illuminance (ratios between directions, within 1e-9)."""
    from radiosity.daylight.perez import PerezSky
    from radiosity.scene.load import load_scene

    scene = _room(tmp_path, "roof", '[site]\nsun_direction = [0.3, -0.5, 0.8]\n[sky]\nmodel = "perez"\n'
                  'horizontal_illuminance = 18000\n[sun]\ndirect_normal_illuminance = 60000\n')
    from radiosity.daylight.sky_light import scene_daylight

    daylight = scene_daylight(scene)
    sky = daylight.sky
    assert hemisphere_integral(sky.luminance) == pytest.approx(18000.0, rel=1e-3)
    ref = PerezSky(60000.0, 18000.0, daylight.sun.direction, UP)
    dirs = np.array([[0, 0, 1.0], [0.6, 0, 0.8], [0, -0.6, 0.8], [0.3, -0.5, 0.8]])
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    np.testing.assert_allclose(sky.luminance(dirs) / sky.luminance(dirs[:1]),
                               ref.luminance(dirs) / ref.luminance(dirs[:1]), rtol=1e-9)
    assert ref.epsilon > 2  # an intermediate-to-clear sky: the circumsolar region is brighter
    assert sky.luminance(dirs[3:])[0] > 2 * sky.luminance(dirs[:1])[0]


#: NREL's SPA test vector (Reda and Andreas 2004, 2008, table A5.1): Golden, Colorado,
#: 17 October 2003 12:30:30 local standard time (UTC-7), elevation 1830.14 m, 820 mbar, 11 C,
#: delta T 67 s: topocentric zenith (refracted) and azimuth (from north, eastward), degrees
SPA_SITE = {"latitude": 39.742476, "longitude": -105.1786, "timezone": -7.0}
SPA_TIME = dt.datetime(2003, 10, 17, 12, 30, 30)
SPA_ZENITH, SPA_AZIMUTH = 50.11162, 194.34024


def test_site_frame_and_sun_position():
    """north turns the compass clockwise seen from above; the sun at NREL's SPA test vector
    within 0.01 deg of its published zenith and azimuth (measured: -0.0038 deg, the [site]
    having no elevation, so the refraction of 1013 rather than 820 mbar; 5e-7 deg), and north =
    90 deg turns that direction into the scene frame as the compass says."""
    from radiosity.daylight.site import sun_directions
    from radiosity.scene.daylight_tables import Site

    site = Site(**SPA_SITE, north=90.0)
    assert site.to_scene([[0, 1, 0]])[0] == pytest.approx([1, 0, 0], abs=1e-12)  # north = +x
    assert site.to_scene([[1, 0, 0]])[0] == pytest.approx([0, -1, 0], abs=1e-12)  # east = -y
    assert site.to_local(site.to_scene([[0.3, 0.4, 0.5]]))[0] == pytest.approx([0.3, 0.4, 0.5])
    s = sun_directions(replace(site, north=0.0), [SPA_TIME])[0]
    assert math.degrees(math.acos(s[2])) == pytest.approx(SPA_ZENITH, abs=0.01)
    assert math.degrees(math.atan2(s[0], s[1])) % 360 == pytest.approx(SPA_AZIMUTH, abs=0.01)
    # the same instant given as UTC
    utc = SPA_TIME.replace(tzinfo=dt.timezone(dt.timedelta(hours=-7))).astimezone(dt.timezone.utc)
    assert sun_directions(replace(site, north=0.0), [utc])[0] == pytest.approx(s, abs=1e-12)
    s90 = sun_directions(site, [SPA_TIME])[0]
    assert s90 == pytest.approx([s[1], -s[0], s[2]], abs=1e-9)  # south turned to -x


# ------------------------------------------------------------------------------------------
# daylight factors against closed forms (CIE 171:2006, 5.9-5.10 style: unglazed openings)


def test_closed_forms_agree_with_quadrature():
    """The edge formulas of `axial_moments` and Howell's corner factor, checked against direct
    quadrature (so the references below are right)."""
    x = np.array([0.7, 0.4, 0.8])
    for poly in (ROOF_OPENING, FACADE_OPENING):
        _, tau1, tau2 = axial_moments(poly, x, UP)
        assert opening_integral(poly, x, UP, lambda u: np.ones(len(u))) == pytest.approx(tau1, rel=1e-9)
        assert opening_integral(poly, x, UP, lambda u: u[:, 2]) == pytest.approx(tau2, rel=1e-9)
    # a point under the corner (1, 1.5) of the roof opening, 2.2 m below it
    _, tau1, _ = axial_moments(ROOF_OPENING, np.array([1.0, 1.5, 0.8]), UP)
    assert tau1 / math.pi == pytest.approx(corner_form_factor(2 / 2.2, 1 / 2.2), rel=1e-12)


@pytest.mark.parametrize("opening", ["roof", "facade"])
def test_black_room_daylight_factor_is_the_sky_component(tmp_path, opening):
    """rho = 0: DF = sky component = 100 tau1 / pi (uniform) and 100 (tau1 + 2 tau2) / (7 pi / 3)
    (traditional overcast), at every grid point; no indirect light at all."""
    scene = _room(tmp_path, opening, '[sky]\nmodel = "uniform"\nhorizontal_illuminance = 8000')
    sol = _solve(scene)
    assert "sky_light" in sol.summary["stages"]["ran"]
    # the envelope's one gap is the 2 x 1 m opening (the summary says what the sky was sampled through)
    assert sol.summary["daylight"]["sky"]["openings"] == {"panes": 0, "gaps": 1, "gap_area_m2": pytest.approx(2.0)}
    g, df_u = _df(scene, sol)
    scene_o = replace(scene, sky=replace(scene.sky, model="overcast"))
    _, df_o = _df(scene_o, sol)
    moments = np.array([axial_moments(OPENINGS[opening], p, UP) for p in g.points])
    ref_u = 100 * moments[:, 1] / math.pi
    ref_o = 100 * (moments[:, 1] + 2 * moments[:, 2]) / (7 * math.pi / 3)
    assert len(g.points) == 16
    assert np.abs(g.indirect).max() == 0.0 and np.abs(g.caustic).max() == 0.0
    for df, ref in ((df_u, ref_u), (df_o, ref_o)):
        np.testing.assert_allclose(df, ref, rtol=REL_TOL, atol=0.005)
        assert abs(np.mean(df / ref - 1)) < REL_TOL / 3
    # the two skies differ by more than the tolerance: the test tells them apart
    assert np.abs(ref_o / ref_u - 1).max() > 3 * REL_TOL
    # and the solve's first shot on the floor's elements follows the same law: each element's
    # irradiance is the mean over the centres of its 2 x 2 sub-cells of the closed form (16
    # rays a point over the opening: at most 3 %, the 95th percentile under 1.5 %; the
    # hemisphere's 64 rays a point gave a median 13 % and a 95th percentile 40 % under the
    # roof opening), and the floor's flux within 0.5 %
    floor = np.nonzero(sol.surface_id == 0)[0]
    corners = sol.vertices[sol.elem_corners[floor]]  # (k, 4, 3): quads
    g2 = (np.arange(2) + 0.5) / 2
    ref_e = 8000 / math.pi * np.array([
        np.mean([axial_moments(OPENINGS[opening], q[0] + a * (q[1] - q[0]) + b * (q[3] - q[0]), UP)[1]
                 for a in g2 for b in g2]) for q in corners])
    got = sol.irradiance[floor] @ np.array([0.2126, 0.7152, 0.0722])
    err = np.abs(got / ref_e - 1)
    assert err.max() < 0.03 and np.percentile(err, 95) < 0.015, (err.max(), np.percentile(err, 95))
    assert (got * sol.area[floor]).sum() == pytest.approx((ref_e * sol.area[floor]).sum(), rel=0.005)


@pytest.mark.parametrize("opening", ["roof", "facade"])
def test_cie_general_skies_against_a_numerical_integral(tmp_path, opening):
    """Every CIE general sky type: DF against the quadrature of its luminance over the opening
    divided by the quadrature of L cos Z over the hemisphere (the sun low in front of the
    facade, so the sun-dependent types are strongly anisotropic there)."""
    sun = np.array([0.35, -0.6, 0.72])
    sun /= np.linalg.norm(sun)
    extra = f"[site]\nsun_direction = {sun.tolist()}\nground_reflectance = 0.0"
    grid = "[[grids]]\nname = \"work\"\norigin = [0.5, 0.5, 0.8]\nu = [3, 0, 0]\nv = [0, 3, 0]\nspacing = 1.5"
    scene = _room(tmp_path, opening, '[sky]\nmodel = "cie"\ntype = 1', extra=extra, grid=grid)
    sol = _solve(scene)
    for kind in range(1, 16):
        table = replace(scene.sky, cie_type=kind)
        g, df = _df(replace(scene, sky=table), sol)
        sky = sky_model(table, scene.site, UP)
        e_h = hemisphere_integral(sky.relative)
        ref = np.array([100 * opening_integral(OPENINGS[opening], p, UP, sky.relative) / e_h
                        for p in g.points])
        np.testing.assert_allclose(df, ref, rtol=REL_TOL, atol=0.0, err_msg=f"type {kind}")


# ------------------------------------------------------------------------------------------
# the sky component by the openings' solid angles (radiosity.transport.portals): the worst
# points of a 49-point grid, glazed and unglazed, under three skies

#: ISO 15469:2004 Table 1, type 12 (CIE standard clear sky, low luminance turbidity), written
#: here rather than read from radiosity.daylight.sky: (a, b, c, d, e)
CIE_12 = (-1.0, -0.32, 10.0, -3.0, 0.45)
GRID_49 = '[[grids]]\nname = "work"\nheight = 0.8\nspacing = 0.5\nmargin = 0.25'
SUN_49 = np.array([0.35, -0.6, 0.72]) / np.linalg.norm([0.35, -0.6, 0.72])  # low, before the facade


def cie_relative(u, sun, params=CIE_12):
    """L / L_z of a CIE general sky at unit directions u (m, 3), z up (ISO 15469's gradation
    phi(Z) = 1 + a exp(b / cos Z) and indicatrix f(chi) = 1 + c (exp(d chi) - exp(d pi / 2)) +
    e cos^2 chi, normalised by their values at the zenith); 0 below the horizon."""
    a, b, c, d, e = params
    cz = u[:, 2]
    up = cz > 0
    phi = np.where(up, 1 + a * np.exp(b / np.where(up, cz, 1.0)), 0.0)
    chi = np.arccos(np.clip(u @ sun, -1, 1))
    zs = math.acos(sun[2])
    f = 1 + c * (np.exp(d * chi) - math.exp(d * math.pi / 2)) + e * np.cos(chi) ** 2
    fz = 1 + c * (math.exp(d * zs) - math.exp(d * math.pi / 2)) + e * math.cos(zs) ** 2
    return np.where(up, f * phi / (fz * (1 + a * math.exp(b))), 0.0)


def pane_transmittance(cos_i, n, tau):
    """Unpolarised transmittance of a slab of glass, written out here: Fresnel's amplitude
    coefficients r_s, r_p at the refraction angle, the internal transmittance tau^(1 / cos_t)
    along the refracted path, and each polarisation's multiple reflections between the two
    faces, T = tau_p (1 - R)^2 / (1 - tau_p^2 R^2), averaged."""
    cos_i = np.clip(cos_i, 0, 1)
    cos_t = np.sqrt(1 - (1 - cos_i ** 2) / n ** 2)
    rs = (cos_i - n * cos_t) / (cos_i + n * cos_t)
    rp = (n * cos_i - cos_t) / (n * cos_i + cos_t)
    tau_p = tau ** (1 / cos_t)
    return 0.5 * sum(tau_p * (1 - R) ** 2 / (1 - tau_p ** 2 * R ** 2) for R in (rs ** 2, rp ** 2))


@pytest.mark.parametrize("opening", ["roof", "facade"])
@pytest.mark.parametrize("glazed", [False, True])
def test_sky_component_worst_points_within_one_percent(tmp_path, opening, glazed):
    """The issue's case: a black room, 49 work-plane points (0.8 m, 0.5 m apart), a 2 x 1 m
    roof or facade opening, unglazed or a pane (tau 0.9, n 1.5), under the uniform sky, the
    traditional overcast sky and the CIE clear sky type 12 with the sun low before the facade:
    at the grids' default ray counts (1024 a point over the opening, the balanced preset's) the
    95th-percentile error of the daylight factor is under 1 % (measured: 0.33 % at worst; the
    hemisphere's 4096 rays gave 1.9 % under the roof opening and 6.5 % beside the facade) and
    the largest under 1.5 %. References: the closed forms of `axial_moments` (the
    open opening, uniform and overcast), and for every case the Gauss-Legendre quadrature over
    the opening (96 x 96 nodes) of the sky's luminance times the pane's T(theta), both written
    in this file, over the midpoint rule's E_h of the same sky."""
    from radiosity.daylight.sky import Sky

    glazing = (0.9, 1.5) if glazed else None
    extra = f"[site]\nsun_direction = {SUN_49.tolist()}\nground_reflectance = 0.0"
    scene = _room(tmp_path, opening, '[sky]\nmodel = "uniform"\nhorizontal_illuminance = 10000',
                  glazing=glazing, extra=extra, grid=GRID_49)
    sol = _solve(scene)
    poly = OPENINGS[opening]
    n_o = np.array([0.0, 0.0, 1.0]) if opening == "roof" else np.array([0.0, -1.0, 0.0])
    skies = {"uniform": (lambda u: (u[:, 2] > 0) * 1.0),
             "overcast": (lambda u: (u[:, 2] > 0) * (1 + 2 * u[:, 2]) / 3),
             "cie12": (lambda u: cie_relative(u, SUN_49))}
    for name, relative in skies.items():
        model = dict(uniform=("uniform", None), overcast=("overcast", None), cie12=("cie", 12))[name]
        sky = Sky(model=model[0], horizontal_illuminance=10000.0, up=UP, cie_type=model[1], sun=SUN_49)
        g = evaluate_grids(replace(scene, sky=sky), sol, n_rays=16)[0]
        assert len(g.points) == 49

        def weight(u, relative=relative):
            return relative(u) * (pane_transmittance(np.abs(u @ n_o), 1.5, 0.9) if glazed else 1.0)

        ref = np.array([100 * opening_integral(poly, p, UP, weight, nodes=96) for p in g.points])
        ref /= hemisphere_integral(relative, 400, 800)
        if not glazed and name != "cie12":  # the quadrature against the closed form first
            m = np.array([axial_moments(poly, p, UP) for p in g.points])
            closed = 100 * (m[:, 1] / math.pi if name == "uniform" else (m[:, 1] + 2 * m[:, 2]) / (7 * math.pi / 3))
            np.testing.assert_allclose(ref, closed, rtol=2e-4)
        err = np.abs(g.daylight_factor / ref - 1)
        assert np.percentile(err, 95) < 0.01, (name, np.percentile(err, 95))
        assert err.max() < 0.015, (name, err.max())
        part = g.caustic if glazed else g.direct
        assert np.abs((g.direct if glazed else g.caustic)).max() == 0.0 and part.min() > 0


def test_overlapping_openings_count_each_direction_once(tmp_path):
    """A loose glass canopy (tau 0.9, n 1.5) 0.5 m above the roof opening, 20 m across: every
    direction through the opening goes through the canopy too, so two portals overlap;
    the sky component is the integral over the opening of L T(theta) (the canopy is
    horizontal, so theta is the zenith angle), not twice it, and it is caustic light."""
    canopy = [[-8, -8, 3.5], [12, -8, 3.5], [12, 12, 3.5], [-8, 12, 3.5]]  # facing up
    extra = "\n".join(["[materials.glass]", "transmittance = 0.9", "ior = 1.5", "[[surfaces]]",
                       'name = "canopy"', 'material = "glass"', f"polygon = {canopy}"])
    scene = _room(tmp_path, "roof", '[sky]\nmodel = "overcast"', extra=extra, grid=GRID_49)
    from radiosity.mesh.envelope import scene_envelope
    from radiosity.transport.portals import GAP, PANE, scene_portals
    from raytrace.intersect import Intersector

    sol = _solve(scene)
    polys = [p for s in scene.surfaces for p in s.polygons]
    tris = np.concatenate([[p[[0, j, j + 1]] for j in range(1, len(p) - 1)] for p in polys])
    portals = scene_portals(scene, Intersector(tris), scene_envelope(scene))
    assert sorted(portals.kind.tolist()) == [GAP, PANE]
    g = evaluate_grids(scene, sol, n_rays=16)[0]

    def weight(u):
        return (1 + 2 * u[:, 2]) / 3 * pane_transmittance(u[:, 2], 1.5, 0.9)

    ref = np.array([100 * opening_integral(ROOF_OPENING, p, UP, weight, nodes=96) for p in g.points]) / (7 * math.pi / 9)
    np.testing.assert_allclose(g.daylight_factor, ref, rtol=0.01)
    assert np.abs(g.direct).max() == 0.0


def test_walls_that_overlap_instead_of_meeting_still_give_the_sky_component(tmp_path):
    """A room whose walls run 10 cm past one another at the corners (as sloppy CAD models have
    them), its y = 0 wall in four pieces round the 2 x 1 m opening that overlap instead of
    meeting at edges: no wall shares an edge with the room's others, and the free edges round
    the opening are those of overlapping pieces; the sky component is still the closed form,
    within the hemisphere's tolerance (the portals found, the pieces' merged outlines, waste
    most of their samples on the wall: 16384 rays a point over them)."""

    a, b = -0.1, 4.1
    walls = {
        "floor": [[a, a, 0], [b, a, 0], [b, b, 0], [a, b, 0]],
        "ceiling": [[a, a, 3], [a, b, 3], [b, b, 3], [b, a, 3]],
        "y4": [[a, 4, a], [b, 4, a], [b, 4, 3.1], [a, 4, 3.1]],
        "x0": [[0, a, a], [0, b, a], [0, b, 3.1], [0, a, 3.1]],
        "x4": [[4, a, a], [4, a, 3.1], [4, b, 3.1], [4, b, a]],
        "left": [[a, 0, a], [a, 0, 3.1], [1, 0, 3.1], [1, 0, a]],
        "right": [[3, 0, a], [3, 0, 3.1], [b, 0, 3.1], [b, 0, a]],
        "sill": [[0.9, 0, a], [0.9, 0, 1], [3.1, 0, 1], [3.1, 0, a]],
        "head": [[0.9, 0, 2], [0.9, 0, 3.1], [3.1, 0, 3.1], [3.1, 0, 2]],
    }
    lines = ["[scene]", 'name = "leaky facade"', "[materials.black]", "reflectance = 0.0"]
    for name, poly in walls.items():
        lines += ["[[surfaces]]", f'name = "{name}"', 'material = "black"', f"polygon = {poly}"]
    lines += ['[[grids]]\nname = "work"\nheight = 0.8\nspacing = 1.0', "[solve]", 'preset = "draft"',
              'backend = "raycast"', '[sky]\nmodel = "uniform"\nhorizontal_illuminance = 10000']
    (tmp_path / "scene.toml").write_text("\n".join(lines) + "\n")
    scene = load_scene(tmp_path / "scene.toml")
    g = evaluate_grids(scene, _solve(scene), n_rays=16, sky_rays=RAYS, portal_rays=16384)[0]
    ref = np.array([100 * axial_moments(FACADE_OPENING, p, UP)[1] / math.pi for p in g.points])
    np.testing.assert_allclose(g.daylight_factor, ref, rtol=HEMISPHERE_TOL)
    assert abs(g.daylight_factor.sum() / ref.sum() - 1) < 0.005


def test_a_room_closed_up_by_its_openings_is_a_shell(tmp_path):
    """The roof room's polygons and the portal filling its opening make a closed, consistently
    oriented surface (a shell: winding number -1 inside): points inside it take the sky
    through its own openings only and cast no hemisphere rays; points outside it do. With one
    wall turned round (its normal out of the room) the surface is no longer consistently
    oriented, there is no shell, the hemisphere's rays run everywhere, and the sky component
    is the same closed form (within their tolerance)."""
    from radiosity.mesh.envelope import scene_envelope
    from radiosity.transport.portals import scene_portals
    from raytrace.intersect import Intersector

    def portals_of(scene):
        polys = [p for s in scene.surfaces for p in s.polygons]
        tris = np.concatenate([[p[[0, j, j + 1]] for j in range(1, len(p) - 1)] for p in polys])
        return scene_portals(scene, Intersector(tris), scene_envelope(scene))

    scene = _room(tmp_path, "roof", '[sky]\nmodel = "uniform"\nhorizontal_illuminance = 10000')
    ports = portals_of(scene)
    assert len(ports.shells) == 1 and ports.shells[0][1].tolist() == [0]
    pts = np.array([[2.0, 2.0, 0.8], [0.1, 3.9, 2.9], [2.0, 2.0, 3.5], [2.0, -1.0, 1.0], [5.0, 2.0, 1.0]])
    assert ports.enclosing(pts).tolist() == [0, 0, -1, -1, -1]
    text = (tmp_path / "scene.toml").read_text()
    flipped = text.replace("polygon = [[0, 4, 0], [4, 4, 0], [4, 4, 3], [0, 4, 3]]",
                           "polygon = [[0, 4, 3], [4, 4, 3], [4, 4, 0], [0, 4, 0]]")
    assert flipped != text
    (tmp_path / "flipped.toml").write_text(flipped)
    scene_f = load_scene(tmp_path / "flipped.toml")
    assert portals_of(scene_f).shells == () and portals_of(scene_f).any
    g, df = _df(scene_f, _solve(scene_f))
    ref = 100 * np.array([axial_moments(ROOF_OPENING, p, UP)[1] for p in g.points]) / math.pi
    np.testing.assert_allclose(df, ref, rtol=HEMISPHERE_TOL)


@pytest.mark.parametrize("portals", ["half", "straddling", "twice", "none"])
def test_any_portals_partition_the_sphere(tmp_path, portals):
    """The sky component does not depend on which portals a point is given, only its noise
    does: under the roof opening, with portals that cover half the opening (one of its two
    triangles), one that straddles its edge and the ceiling beside it, the opening given twice
    over, or none, the estimate (4096 rays over the portals, 16384 over the rest of the
    hemisphere) is the closed form within the hemisphere's tolerance at every point and within
    1 % on the mean: no direction is lost or counted twice."""
    from radiosity.transport.portals import Portals
    from radiosity.transport.sky import Openings, sky_irradiance
    from radiosity.transport.points import SceneRays

    scene = _room(tmp_path, "roof", '[sky]\nmodel = "uniform"\nhorizontal_illuminance = 10000')
    sol = _solve(scene)
    o = np.array(ROOF_OPENING, float)
    tris = {"half": o[[0, 1, 2]][None],
            "straddling": np.array([[[2.0, 0.5, 3.0], [3.5, 0.5, 3.0], [3.5, 2.0, 3.0]],
                                    [[2.0, 0.5, 3.0], [3.5, 2.0, 3.0], [2.0, 2.0, 3.0]]]),
            "twice": np.concatenate([o[[0, 1, 2]][None], o[[0, 2, 3]][None]] * 2),
            "none": np.zeros((0, 3, 3))}[portals]
    ports = Portals(tris, np.arange(len(tris)) // 2, np.zeros((len(tris) + 1) // 2, dtype=np.int64), [])
    rays = SceneRays(sol)
    openings = Openings(rays.engine, rays.tri_elem, rays.normals, None, rays.offset, ports)
    pts = np.array([[x, y, 0.8] for x in (0.5, 1.5, 2.0, 3.5) for y in (0.5, 2.0, 3.5)])
    sky = sky_model(scene.sky, scene.site, UP)
    e, through = sky_irradiance(pts, np.tile(UP, (len(pts), 1)), sky, openings, 16384,
                                portal_rays=4096, seed=5)
    assert np.all(through == 0)
    ref = 10000 * np.array([axial_moments(ROOF_OPENING, p, UP)[1] for p in pts]) / math.pi
    np.testing.assert_allclose(e, ref, rtol=HEMISPHERE_TOL)
    assert abs(e.sum() / ref.sum() - 1) < 0.01


def test_spherical_triangle_sampling_is_uniform_in_solid_angle():
    """Arvo's map (raytrace.spherical.sample_spherical_triangle) against Van Oosterom's
    solid angles (computed here by `axial_moments`): every sample lies in the triangle, and the
    share falling on either side of a plane through a corner is the share of the solid angle
    there (within 4 binomial standard deviations of 200k samples), also for a triangle of 1e-8
    sr and one of nearly a hemisphere."""
    from raytrace.spherical import sample_spherical_triangle

    rng = np.random.default_rng(3)
    x = np.array([0.3, -0.2, 0.0])
    cases = [np.array([[1.0, 0.2, 1.0], [-0.5, 1.5, 2.0], [0.4, -1.0, 0.6]]),
             x + np.array([[0, 0, 1.0], [1e-4, 0, 1.0], [0, 1e-4, 1.0]]),
             x + np.array([[-50.0, -50.0, 0.01], [50.0, -50.0, 0.01], [0.0, 80.0, 0.01]])]
    n = 200000
    for tri in cases:
        u = tri - x
        u /= np.linalg.norm(u, axis=1)[:, None]
        w = sample_spherical_triangle(u[0], u[1], u[2], rng.random((n, 2)))
        mid = 0.5 * (tri[1] + tri[2])
        omega = axial_moments(tri[::-1], x, UP)[0]
        omega1 = axial_moments(np.array([tri[0], mid, tri[2]])[::-1], x, UP)[0]
        assert np.all(_in_triangle(x, w, tri))
        share = np.mean(w @ np.cross(tri[0] - x, mid - x) > 0)
        p = omega1 / omega
        assert abs(share - p) < 4 * math.sqrt(p * (1 - p) / n) + 1e-9, (share, p)


def _in_triangle(x, u, tri):
    """(m,) bool: rays x + t u, t > 0, meet the triangle tri (3, 3) (barycentric, in the test)."""
    e1, e2 = tri[1] - tri[0], tri[2] - tri[0]
    nrm = np.cross(e1, e2)
    t = ((tri[0] - x) @ nrm) / (u @ nrm)
    q = x + t[:, None] * u - tri[0]
    g = np.array([[e1 @ e1, e1 @ e2], [e1 @ e2, e2 @ e2]])
    ab = np.linalg.solve(g, np.stack([q @ e1, q @ e2]))
    tol = 1e-6
    return (t > 0) & (ab[0] >= -tol) & (ab[1] >= -tol) & (ab[0] + ab[1] <= 1 + tol)


def _blocked(x, u, rect):
    """(m,) bool: rays x + t u (t > 0) meet the parallelogram rect (origin, e1, e2 as its first,
    second and fourth vertices)."""
    rect = np.asarray(rect, float)
    o, e1, e2 = rect[0], rect[1] - rect[0], rect[3] - rect[0]
    n = np.cross(e1, e2)
    den = u @ n
    with np.errstate(divide="ignore", invalid="ignore"):
        t = ((o - x) @ n) / den
    q = x + t[:, None] * u - o
    a = (q @ e1) / (e1 @ e1)
    b = (q @ e2) / (e2 @ e2)
    return (np.abs(den) > 1e-12) & (t > 0) & (a >= 0) & (a <= 1) & (b >= 0) & (b <= 1)


def test_facade_with_overhang_and_opposite_obstruction(tmp_path):
    """CIE 171 5.13-5.14 style: a black overhang (1 m deep, 0.5 m over the window head, wider
    than the window) and a black opposite building 6 m away, 4 m high; the sky component under
    the overcast sky is the integral over the opening of the directions neither blocks (a
    midpoint rule on 300 x 150 cells of the opening: the blocked edges are resolved to about
    0.3 %)."""
    overhang = [[0.0, 0.0, 2.5], [4.0, 0.0, 2.5], [4.0, -1.0, 2.5], [0.0, -1.0, 2.5]]
    opposite = [[-30.0, -6.0, 0.0], [34.0, -6.0, 0.0], [34.0, -6.0, 4.0], [-30.0, -6.0, 4.0]]
    extra = "\n".join(["[[surfaces]]", 'name = "overhang"', 'material = "black"', f"polygon = {overhang}",
                       "[[surfaces]]", 'name = "opposite"', 'material = "black"', f"polygon = {opposite}"])
    scene = _room(tmp_path, "facade", '[sky]\nmodel = "overcast"', extra=extra)
    sol = _solve(scene)
    g, df = _df(scene, sol)
    o = np.array(FACADE_OPENING[0], float)
    e1 = np.array(FACADE_OPENING[1], float) - o
    e2 = np.array(FACADE_OPENING[3], float) - o
    na, nb = 300, 150
    a = (np.arange(na) + 0.5) / na
    b = (np.arange(nb) + 0.5) / nb
    cells = (o + a[:, None, None] * e1 + b[None, :, None] * e2).reshape(-1, 3)
    d_area = np.linalg.norm(e1) * np.linalg.norm(e2) / (na * nb)
    ref, free_share = [], []
    for x in g.points:
        v = cells - x
        r = np.linalg.norm(v, axis=1)
        u = v / r[:, None]
        free = ~(_blocked(x, u, overhang) | _blocked(x, u, opposite))
        kernel = u[:, 2] * np.abs(u[:, 1]) / r ** 2 * d_area  # cos at the point, at the opening
        ref.append(100 * ((1 + 2 * u[:, 2]) / 3 * kernel * free).sum() / (7 * math.pi / 9))
        free_share.append((kernel * free).sum() / kernel.sum())
    ref = np.array(ref)
    assert min(free_share) < 0.8  # the obstructions matter at these points
    # the obstructions' edges cross the opening: 1 % a point (the reference's own 0.3 %
    # included), and where only a sliver of sky shows past them (DF ~ 0.02 %) an absolute
    # 0.005 % (0.5 lux at 10 klx) on top
    np.testing.assert_allclose(df, ref, rtol=0.01, atol=0.005)
    assert abs(df.sum() / ref.sum() - 1) < 0.002


@pytest.mark.parametrize("opening", ["roof", "facade"])
def test_glazed_opening_fresnel_transmittance(tmp_path, opening):
    """CIE 171 5.11-5.12 style: a pane (tau = 0.9, n = 1.5) in the opening; the sky component
    through it is the integral of L T_slab(theta) over the opening, and it is caustic light
    (from the sky by way of a specular surface), not direct."""
    from raytrace.optics.fresnel import slab

    scene = _room(tmp_path, opening, '[sky]\nmodel = "overcast"', glazing=(0.9, 1.5))
    sol = _solve(scene)
    assert sol.summary["daylight"]["sky"]["openings"] == {"panes": 1, "gaps": 0, "gap_area_m2": 0.0}
    g, df = _df(scene, sol)
    n_o = np.array([0.0, 0.0, 1.0]) if opening == "roof" else np.array([0.0, -1.0, 0.0])

    def weight(u):
        return (1 + 2 * u[:, 2]) / 3 * slab(np.abs(u @ n_o), 1.5, 0.9)[1]

    ref = np.array([100 * opening_integral(OPENINGS[opening], p, UP, weight) / (7 * math.pi / 9)
                    for p in g.points])
    np.testing.assert_allclose(df, ref, rtol=REL_TOL, atol=0.005)
    assert abs(np.mean(df / ref - 1)) < REL_TOL / 3
    assert np.abs(g.direct).max() == 0.0 and g.caustic.min() > 0
    # the unglazed sky component is larger by more than 1 / T(0) = 1 / 0.83
    moments = np.array([axial_moments(OPENINGS[opening], p, UP) for p in g.points])
    open_df = 100 * (moments[:, 1] + 2 * moments[:, 2]) / (7 * math.pi / 3)
    assert np.all(df < 0.9 * open_df)
    floor = np.nonzero(sol.surface_id == 0)[0]
    assert sol.caustic[floor].max() > 0 and np.abs(sol.direct[floor]).max() == 0.0


def test_sun_through_the_roof_opening(tmp_path):
    """A sun of E_dn = 50 klx straight overhead through the opening: points under it get
    E_dn on top of the sky, points beside it only the sky; DF divides by E_h,sky + E_dn."""
    extra = "[site]\nsun_direction = [0, 0, 1]\nground_reflectance = 0.0\n[sun]\ndirect_normal_illuminance = 50000"
    grid = "[[grids]]\nname = \"work\"\norigin = [0.25, 1.5, 0.8]\nu = [3, 0, 0]\nv = [0, 1, 0]\nspacing = 1.0"
    scene = _room(tmp_path, "roof", '[sky]\nmodel = "uniform"\nhorizontal_illuminance = 10000',
                  extra=extra, grid=grid)
    sol = _solve(scene)
    assert {"sky_light", "sun_light"} <= set(sol.summary["stages"]["ran"])
    g, df = _df(scene, sol)
    sky = 10000 * np.array([axial_moments(ROOF_OPENING, p, UP)[1] for p in g.points]) / math.pi
    under = (g.points[:, 0] > 1) & (g.points[:, 0] < 3)
    expected = sky + 50000 * under
    np.testing.assert_allclose(g.illuminance, expected, rtol=REL_TOL)
    np.testing.assert_allclose(df, 100 * expected / 60000, rtol=REL_TOL)


def test_sun_through_a_glazed_roof_leaves_a_sharp_beam_traced_patch(tmp_path):
    """The sun at 20 deg from the zenith through the glazed roof opening (2 x 1 m): the beam
    tracer casts it (radiosity.daylight.sun.sun_source), its patch's edges are imprinted into
    the floor's mesh, so a floor element is either wholly in the patch, at E_dn cos T(theta)
    (the slab's Fresnel T), or wholly outside it; the patch's flux is E_dn cos T times the
    opening's area (black room, no sky)."""
    from raytrace.optics.fresnel import slab

    zs = math.radians(20.0)
    s = [0.0, -math.sin(zs), math.cos(zs)]  # toward the sun: its light travels toward +y
    extra = f"[site]\nsun_direction = {s}\nground_reflectance = 0.0\n[sun]\ndirect_normal_illuminance = 50000"
    scene = _room(tmp_path, "roof", "", extra=extra, glazing=(0.9, 1.5))
    sol = _solve(scene)
    assert "caustic_beams" in sol.summary["stages"]["ran"] and sol.summary["caustic_beams"]["sun"]
    floor = (sol.surface_id == 0) & ~sol.hidden
    T = float(slab(math.cos(zs), 1.5, 0.9)[1])
    e_patch = 50000 * math.cos(zs) * T
    c = sol.caustic[floor]
    lit = c > 1e-6 * e_patch
    np.testing.assert_allclose(c[lit], e_patch, rtol=1e-6)  # no element half in the patch
    assert float(sol.direct[floor].max()) < 1e-9  # the sun's light through glass is caustic
    flux = float(c @ sol.area[floor])
    assert flux == pytest.approx(e_patch * 2.0, rel=1e-6)
    # the patch is the opening moved by 3 m tan(20 deg) toward +y, all of it on the floor
    cen = (sol.centroid[floor][lit] * sol.area[floor][lit, None]).sum(axis=0) / sol.area[floor][lit].sum()
    np.testing.assert_allclose(cen[:2], [2.0, 2.0 + 3.0 * math.tan(zs)], atol=1e-6)


def test_sunny_sample_room_passes_the_suns_flux_through_both_panes():
    """sample_rooms/daylit_office/sunny.toml (the sun at 37.8 deg altitude through the south
    facade and the roof light): the flux of the sun's caustic polygons inside is, by energy
    conservation, E_dn x sum over the panes of A |cos| T(theta) (nothing shades the glass from
    outside). The carried beams of this room once left line fragments beside their areas."""
    from pathlib import Path

    from raytrace.optics.fresnel import slab

    root = Path(__file__).resolve().parents[1] / "sample_rooms" / "daylit_office"
    scene = load_scene(root / "sunny.toml")
    sol = solve_scene(scene, scene_settings(scene, preset="draft"), use_cache=False)
    rec = sol.summary["caustic_beams"]
    assert rec["sun"] and rec["polygons"] > 0
    from radiosity.daylight.sun import scene_sun

    s = scene_sun(scene).direction
    e_dn = scene.sun.direct_normal_illuminance
    expected = 0.0
    for poly, n_out in ((np.array([[0.6, 0, 0.9], [5.4, 0, 2.4]]), np.array([0, -1.0, 0])),
                        (np.array([[3.8, 2.4, 3], [5, 3.6, 3]]), np.array([0, 0, 1.0]))):
        area = float(np.prod([d for d in np.ptp(poly, axis=0) if d > 0]))
        cos = float(s @ n_out)
        expected += e_dn * area * cos * float(slab(cos, 1.52, 0.9)[1])
    assert rec["flux_lm"] == pytest.approx(expected, rel=2e-3)


def test_ground_and_sun_on_an_unobstructed_vertical_plane(tmp_path):
    """Points outside the room facing away from it (-y): the uniform sky gives E_h / 2, the
    ground below the horizon rho_g (E_h + E_dn sin(alt)) / 2 (a Lambertian plane lit by sky
    and sun), the sun E_dn (n . s)."""
    s = np.array([0.0, -0.6, 0.8])
    extra = ("[site]\nsun_direction = [0, -0.6, 0.8]\nground_reflectance = 0.3\n"
             "[sun]\ndirect_normal_illuminance = 40000")
    grid = "[[grids]]\nname = \"work\"\norigin = [1, -0.5, 0.5]\nu = [2, 0, 0]\nv = [0, 0, 1]\nspacing = 1.0"
    scene = _room(tmp_path, "roof", '[sky]\nmodel = "uniform"\nhorizontal_illuminance = 10000',
                  extra=extra, grid=grid)
    g, df = _df(scene, _solve(scene))
    e_sun_h = 40000 * s[2]
    expected = 10000 / 2 + 0.3 * (10000 + e_sun_h) / 2 + 40000 * 0.6
    assert len(g.points) == 2
    np.testing.assert_allclose(g.illuminance, expected, rtol=2e-3)
    np.testing.assert_allclose(df, 100 * expected / (10000 + e_sun_h), rtol=2e-3)


def test_analyze_writes_daylight_factor_column_and_report(tmp_path):
    """The CSV gains daylight_factor (the closed-form sky component at each row's point),
    report.json DF_avg/min/max/median and E_h_unobstructed, and a DF heat map."""
    import json

    from radiosity.pipeline import analyze_scene

    scene = _room(tmp_path, "roof", '[sky]\nmodel = "uniform"\nhorizontal_illuminance = 10000')
    report = analyze_scene(scene, tmp_path / "out")
    rows = (tmp_path / "out" / "grids" / "work.csv").read_text().splitlines()
    assert rows[0] == "x,y,z,illuminance,direct,indirect,caustic,daylight_factor"
    vals = np.array([[float(v) for v in r.split(",")] for r in rows[1:]])
    np.testing.assert_allclose(vals[:, 7], 100 * vals[:, 3] / 10000, rtol=1e-5)
    # and against the closed form at each row's point: the black room's DF under the uniform
    # sky is its sky component 100 tau1 / pi (the point-to-opening form factor); the grid's
    # stratified sky rays (4096 a point) measured 2.6 % off at worst, 1.0 % median, 0.4 % on
    # the mean of the 16 points
    ref = np.array([100 * axial_moments(ROOF_OPENING, p, UP)[1] / math.pi for p in vals[:, :3]])
    assert len(ref) == 16 and ref.min() > 0.5
    np.testing.assert_allclose(vals[:, 7], ref, rtol=0.06)
    assert abs(np.mean(vals[:, 7] / ref) - 1) < 0.02
    st = json.loads((tmp_path / "out" / "report.json").read_text())
    assert st["E_h_unobstructed"] == 10000.0 == report["E_h_unobstructed"]
    w = st["grids"]["work"]
    assert w["DF_avg"] == pytest.approx(vals[:, 7].mean(), rel=1e-4)
    assert w["DF_min"] <= w["DF_median"] <= w["DF_max"]
    assert (tmp_path / "out" / "grids" / "work_daylight_factor.png").is_file()


def test_sky_lights_a_grey_room_indirectly(tmp_path):
    """With rho = 0.5 the room adds an internally reflected component: DF above the sky
    component everywhere, and the solution's energy balance closes (the daylight first shot is
    what enters)."""
    scene = _room(tmp_path, "roof", '[sky]\nmodel = "overcast"', rho=0.5)
    sol = _solve(scene)
    g = evaluate_grids(scene, sol, n_rays=256, sky_rays=4096)[0]
    df = g.daylight_factor
    moments = np.array([axial_moments(ROOF_OPENING, p, UP) for p in g.points])
    sc = 100 * (moments[:, 1] + 2 * moments[:, 2]) / (7 * math.pi / 3)
    assert np.all(df > sc * 1.05)
    assert g.indirect.min() > 0
    assert abs(sol.summary["energy"]["relative_residual"]) < 0.02


def test_daylight_factor_is_the_daylight_alone_with_luminaires_in_the_room(tmp_path):
    """A grey room (rho 0.5) with a roof opening under the overcast sky, lit also by a 5000 cd
    isotropic bulb: its daylight factors are those of the same room without the bulb (the
    daylight's own right-hand side of the same patch system, gathered by the same rays: the
    same seeds, so within 1e-9 where the gather's noise would be about 1 %), though the bulb
    more than doubles the illuminance; the reflected share is in (DF above the sky component's
    closed form everywhere). Through `radiosity analyze`: the CSV's column and report.json."""
    import json

    from radiosity.pipeline import analyze_scene

    bulb = '[[luminaires]]\nname = "bulb"\nposition = [2.0, 2.0, 2.5]\nintensity = 5000'
    sky = '[sky]\nmodel = "cie"\ntype = 1\nhorizontal_illuminance = 10000'
    (tmp_path / "dark").mkdir()
    (tmp_path / "lit").mkdir()
    dark = _room(tmp_path / "dark", "roof", sky, rho=0.5)
    lit = _room(tmp_path / "lit", "roof", sky, rho=0.5, extra=bulb)
    rows = {}
    for name, scene in (("dark", dark), ("lit", lit)):
        report = analyze_scene(scene, tmp_path / name / "out", use_cache=False, stills=False)
        text = (tmp_path / name / "out" / "grids" / "work.csv").read_text().splitlines()
        assert text[0] == "x,y,z,illuminance,direct,indirect,caustic,daylight_factor"
        rows[name] = (np.array([[float(v) for v in r.split(",")] for r in text[1:]]), report)
    (d, rd), (l, rl) = rows["dark"], rows["lit"]
    assert len(d) == len(l) == 16
    np.testing.assert_allclose(l[:, 7], d[:, 7], rtol=1e-9)
    assert rl["grids"]["work"]["DF_avg"] == pytest.approx(rd["grids"]["work"]["DF_avg"], rel=1e-9)
    # the bulb's light is there, and the daylight factor leaves it out
    assert np.all(l[:, 3] > 2 * d[:, 3])
    assert np.all(100 * l[:, 3] / 10000 > 2 * l[:, 7])
    # the reflected daylight is in: DF above the black room's sky component (closed form)
    moments = np.array([axial_moments(ROOF_OPENING, p, UP) for p in d[:, :3]])
    sc = 100 * (moments[:, 1] + 2 * moments[:, 2]) / (7 * math.pi / 3)
    assert np.all(l[:, 7] > 1.05 * sc)
    # a second analyze reuses the solution (its daylight solve is kept in solution.npz)
    again = analyze_scene(lit, tmp_path / "lit" / "out", stills=False)
    assert again["solution_reused"] and again["grids"]["work"]["DF_avg"] == rl["grids"]["work"]["DF_avg"]
    assert "daylight_solve" in json.loads((tmp_path / "lit" / "out" / "summary.json").read_text())["stages"]["ran"]


def test_analyze_builds_the_envelope_once(tmp_path, monkeypatch):
    """One analyze of a roof-lit room with a bulb, a work plane, a vertical grid and a view
    builds the scene's envelope once (radiosity.mesh.envelope.scene_envelope): the solve's
    daylight openings, the grids of both kinds, the eye's point and the portals share it (it was
    built four times: the solve, evaluate_grids, the standards' point light and the eyes')."""
    import radiosity.mesh.envelope as envelope
    from radiosity.pipeline import analyze_scene

    extra = ('[[luminaires]]\nname = "bulb"\nposition = [2.0, 2.0, 2.5]\nintensity = 1000\n'
             '[[views]]\nname = "desk"\neye = [2.0, 1.0, 1.2]\nlook_at = [2.0, 3.0, 1.2]\n'
             '[[grids]]\nname = "wall"\nkind = "vertical"\norigin = [0.5, 3.5, 0.5]\nu = [3, 0, 0]\n'
             'v = [0, 0, 2]\nspacing = 1.0\nfacing = [0, -1, 0]')
    scene = _room(tmp_path, "roof", '[sky]\nmodel = "overcast"', rho=0.5, extra=extra)
    built = []
    inner = envelope.scene_envelope
    monkeypatch.setattr(envelope, "scene_envelope", lambda s: built.append(1) or inner(s))
    report = analyze_scene(scene, tmp_path / "out", use_cache=False, stills=False)
    assert len(built) == 1
    assert report["grids"]["wall"]["points"] > 0 and report["views"]["desk"]["E_v"] > 0


def test_render_sees_the_sky_through_the_opening(tmp_path):
    """A camera on the floor looking up through the roof opening sees the uniform sky's
    luminance E_h / pi; looking at the black ceiling, nothing."""
    from radiosity.results.render import render_views
    from raytrace.image import read_exr

    view = ("[[views]]\nname = \"up\"\neye = [2, 2, 0.5]\nlook_at = [2, 2, 3]\nup = [0, 1, 0]\n"
            "fov = 90\nresolution = [16, 16]\nsamples = 1")
    scene = _room(tmp_path, "roof", '[sky]\nmodel = "uniform"\nhorizontal_illuminance = 10000',
                  extra=view)
    sol = _solve(scene)
    try:
        render_views(scene, sol, tmp_path / "img")
        img = read_exr(tmp_path / "img" / "up.exr")
    except ImportError as exc:  # pragma: no cover - OpenEXR missing
        pytest.skip(str(exc))
    y = img @ np.array([0.2126, 0.7152, 0.0722])
    assert y[7:9, 7:9].mean() == pytest.approx(10000 / math.pi, rel=1e-3)
    assert y[0, 0] == pytest.approx(0.0, abs=1e-9)


# ------------------------------------------------------------------------------------------
# bad input: one line naming the file and the key


@pytest.mark.parametrize("table, key, message", [
    ('[sky]\nmodel = "cie"', "sky.type", "required"),
    ('[sky]\nmodel = "cie"\ntype = 16', "sky.type", "above the maximum"),
    ('[sky]\nmodel = "cie"\ntype = 12', "sky.type", "sun's position"),
    ('[sky]\nmodel = "perez"', "sky.model", "sun above the horizon"),
    ('[sky]\nmodel = "sunny"', "sky.model", "not one of"),
    ('[sky]\nmodel = "overcast"\ntype = 3', "sky.type", "only model"),
    ('[sky]\nmodel = "uniform"\nhorizontal_illuminance = -1', "sky.horizontal_illuminance", "below"),
    ('[sky]\nmodel = "uniform"\nbrightness = 3', "sky.brightness", "unknown key"),
    ('[site]\ntime = "21 June"\n[sky]\nmodel = "uniform"', "site.time", "YYYY-MM-DDTHH:MM"),
    ('[site]\nlatitude = 95\n[sky]\nmodel = "uniform"', "site.latitude", "above the maximum"),
    ('[site]\nsun_direction = [0, 0, 0]', "site.sun_direction", "zero vector"),
    ('[site]\ntime = "2026-06-21T12:00"\nsun_direction = [0, 0, 1]', "site.sun_direction", "either"),
    ('[sun]\ndirect_normal_illuminance = 50000', "sun", "position"),
    ('[site]\nsun_direction = [0, 0, 1]\n[sun]\nilluminance = 5', "sun.direct_normal_illuminance", "required"),
])
def test_bad_daylight_input_is_one_line(tmp_path, table, key, message):
    with pytest.raises(InputError) as err:
        _room(tmp_path, "roof", table)
    text = str(err.value)
    assert "scene.toml" in text and key in text and message in text and "\n" not in text


@pytest.mark.parametrize("sky, key", [('[sky]\nmodel = "cie"\ntype = 12', "sky.type"),
                                      ('[sky]\nmodel = "perez"', "sky.model")])
def test_a_sky_needing_the_sun_at_night_is_refused_before_any_work(tmp_path, monkeypatch, sky, key):
    """[site] time at night (Berlin, 23:30 on the June solstice: pvlib puts the sun 14 degrees
    below the horizon) with a sky that depends on the sun: the reader accepts the tables (the
    sun's position is the daylight's, radiosity.daylight.site), the solve refuses the scene with
    one line naming the file and the key before it meshes anything."""
    import radiosity.pipeline as pipeline
    from radiosity.daylight.site import sun_position

    scene = _room(tmp_path, "roof", sky, extra='[site]\nlatitude = 52.52\nlongitude = 13.4\ntimezone = 1\n'
                  'time = "2026-06-21T23:30"')
    assert np.degrees(np.arcsin(sun_position(scene.site) @ UP)) < -10
    meshed = []
    monkeypatch.setattr(pipeline, "build_mesh", lambda *a, **k: meshed.append(1))
    with pytest.raises(InputError) as err:
        solve_scene(scene, scene_settings(scene), use_cache=False)
    text = str(err.value)
    assert "scene.toml" in text and key in text and "above the horizon" in text and "\n" not in text
    assert not meshed


def test_daylit_office_sample_room_loads():
    """sample_rooms/daylit_office: both scene files load (glazing, site, skies, sun) and mesh
    within the balanced preset's budget."""
    from pathlib import Path

    from radiosity.mesh.build import build_mesh

    folder = Path(__file__).resolve().parent.parent / "sample_rooms" / "daylit_office"
    for name, kind in (("scene.toml", 1), ("sunny.toml", 12)):
        scene = load_scene(folder / name)
        assert scene.sky.model == "cie" and scene.sky.cie_type == kind
        assert scene.site.latitude == pytest.approx(52.52)
        st = scene_settings(scene)
        mesh = build_mesh(scene, st.max_patch_area, st.max_element_area)
        assert 200 < mesh.n_patches < 2000
    from radiosity.daylight.sun import scene_sun

    assert scene.sun is not None and scene_sun(scene).direction[2] > 0.5  # 21 March noon, 52.5 N
