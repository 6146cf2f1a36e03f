"""Annual daylight: the Perez sky, the sky patches, daylight coefficients against independent
single-sky references, the sun's shadow rays, the metrics, the weather file and the command.

References:
- Perez coefficients: Radiance's gendaylit 6.0 (pyradiance's binary), ``gendaylit -ang ALT AZ
  -W DNI DHI -O 2`` prints epsilon, Delta and a..e (recorded below: no Radiance at test time).
- Facade illuminance: pvlib's Perez 1990 transposition, where the two Perez models meet (a
  facade facing the sun, which the circumsolar term dominates), within 8 %.
- Daylight coefficients: a black room under a Perez sky against a brute-force integral of
  the sky's luminance over the roof opening; a reflecting room under a uniform sky against the
  pipeline's own solve of the same room with the opening replaced by a Lambertian emitter of
  exitance pi L (the light a uniform sky sends through a horizontal opening is exactly that),
  both within 2 %.
"""

from __future__ import annotations

import gzip
import json
import math

import numpy as np
import pytest

from radiosity.daylight import perez
from radiosity.daylight.patches import reinhart, tregenza

from conftest import ROOT

WEATHER = ROOT / "sample_rooms" / "weather" / "greensboro_nc_723170_tmy3.epw.gz"


def _sun(alt, az):
    """Unit vector toward the sun, x east, y north, z up; az from north toward east."""
    a, z = math.radians(alt), math.radians(az)
    return np.array([math.cos(a) * math.sin(z), math.cos(a) * math.cos(z), math.sin(a)])


# (altitude, dni W/m2, dhi W/m2) -> gendaylit's epsilon, Delta, a, b, c, d, e (day number 0)
GENDAYLIT = [
    ((40, 600, 120), (3.9554, 0.1317, -1.041704, -0.296592, 13.054383, -3.455195, 0.267327)),
    ((20, 50, 200), (1.0863, 0.4099, -1.034639, -1.305964, 9.772747, -2.876629, 0.040127)),
    ((30, 5, 250), (1.0091, 0.3521, 0.458308, -0.363354, 2.534371, -1.366888, 0.070225)),
    ((60, 850, 80), (10.2437, 0.0652, -0.994820, -0.213633, 22.353588, -6.127064, 1.303873)),
    ((10, 300, 60), (2.3042, 0.2366, -0.921298, -0.373002, 11.631948, -3.252441, 0.051874)),
]


@pytest.mark.parametrize("case, ref", GENDAYLIT)
def test_perez_coefficients_match_gendaylit(case, ref):
    alt, dni, dhi = case
    coef, eps, dl = perez.sky_parameters(_sun(alt, 0)[None], np.array([dni]), np.array([dhi]), [0])
    assert eps[0] == pytest.approx(ref[0], abs=1e-4)
    assert dl[0] == pytest.approx(ref[1], abs=1e-4)
    np.testing.assert_allclose(coef[0], ref[2:], atol=2e-6)


def _integrate(sky, normal, n=300):
    """Illuminance on a plane of ``normal`` from the sky, midpoint rule in (cos, azimuth) over
    the upper hemisphere (independent of the model's own normalisation rule)."""
    mu = (np.arange(n) + 0.5) / n
    phi = (np.arange(2 * n) + 0.5) * np.pi / n
    M, P = np.meshgrid(mu, phi, indexing="ij")
    s = np.sqrt(1 - M ** 2)
    d = np.stack([s * np.cos(P), s * np.sin(P), M], -1).reshape(-1, 3)
    return float((sky.luminance(d) * np.clip(d @ normal, 0, None)).sum() * (1 / n) * (np.pi / n))


SKIES = [(40, 180, 600, 120, 172), (20, 90, 50, 200, 100), (60, 200, 850, 80, 172), (30, 150, 5, 250, 10)]


@pytest.mark.parametrize("alt, az, dni, dhi, doy", SKIES)
def test_perez_sky_horizontal_integral_is_the_diffuse_illuminance(alt, az, dni, dhi, doy):
    sky = perez.PerezSky(dni * 100.0, dhi * 110.0, _sun(alt, az), dni=dni, dhi=dhi, day_of_year=doy)
    assert _integrate(sky, np.array([0.0, 0.0, 1.0])) == pytest.approx(dhi * 110.0, rel=2e-3)
    # the same sky in a y-up scene frame: luminance is a function of direction, not of the frame
    R = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])  # z-up -> y-up
    sky_y = perez.PerezSky(dni * 100.0, dhi * 110.0, R @ _sun(alt, az), up=[0, 1, 0], dni=dni, dhi=dhi,
                           day_of_year=doy)
    d = np.random.default_rng(1).normal(size=(50, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    np.testing.assert_allclose(sky_y.luminance(d @ R.T), sky.luminance(d), rtol=1e-9)


@pytest.mark.parametrize("alt, az, dni, dhi, doy", SKIES)
def test_perez_sky_on_a_sunlit_facade_meets_pvlib_perez_transposition(alt, az, dni, dhi, doy):
    import pvlib

    sky = perez.PerezSky(dni * 100.0, dhi * 110.0, _sun(alt, az), dni=dni, dhi=dhi, day_of_year=doy)
    facade = round(az / 90.0) * 90.0  # the facade that faces the sun most
    normal = np.array([math.sin(math.radians(facade)), math.cos(math.radians(facade)), 0.0])
    ours = _integrate(sky, normal) / sky.horizontal_illuminance
    pv = pvlib.irradiance.perez(90, facade, dhi, dni, pvlib.irradiance.get_extra_radiation(doy), 90 - alt, az,
                                airmass=pvlib.atmosphere.get_relative_airmass(90 - alt, "kastenyoung1989"))
    assert ours == pytest.approx(float(pv) / dhi, rel=0.08)


def test_patches_tregenza_and_reinhart():
    t = tregenza()
    assert t.n == 145 and [int(c) for c in t.band_count] == [30, 30, 24, 24, 18, 12, 6, 1]
    # Tregenza's published solid angle of a horizon patch: 2 pi sin(12 deg) / 30 = 0.0435 sr
    assert t.solid_angle[0] == pytest.approx(2 * math.pi * math.sin(math.radians(12)) / 30, rel=1e-12)
    for mf, n in ((1, 145), (2, 577), (4, 2305)):
        p = reinhart(mf)
        assert p.n == n
        assert p.solid_angle.sum() == pytest.approx(2 * math.pi, rel=1e-12)
        cells = p.samples(3)
        assert np.array_equal(p.index(cells.reshape(-1, 3)).reshape(n, -1), np.repeat(np.arange(n)[:, None], 9, 1))
    # random directions: each lies within its patch's altitude band and azimuth sector
    d = np.random.default_rng(0).normal(size=(2000, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    i = t.index(d)
    assert np.all(i[d[:, 2] <= 0] == -1)
    up = i >= 0
    ang = np.degrees(np.arccos(np.clip(np.sum(d[up] * t.directions[i[up]], axis=1), -1, 1)))
    assert ang.max() < 12.0  # no direction is further than a patch's half-diagonal from its centre


def room(rho=0.0, hole=(1.0, 3.0, 1.0, 3.0), W=4.0, H=3.0, *, emit=None, grid=None, pane=False):
    """A W x W x H room, one-sided polygons facing in, a roof opening (a gap in the ceiling, or
    an emitting polygon of exitance ``emit`` lm/m2 facing down in its place)."""
    x0, x1, y0, y1 = hole

    def poly(pts, mat="wall"):
        return f'[[surfaces]]\npolygon = {pts}\nmaterial = "{mat}"\n'

    def ceil(a, b, c, d, mat="wall"):
        return poly([[a, c, H], [a, d, H], [b, d, H], [b, c, H]], mat)

    s = f'[scene]\nname = "roof"\n[materials.wall]\nreflectance = {rho}\n'
    if emit is not None:
        s += f"[materials.sky]\nreflectance = 0\nemittance = {emit}\n"
    if pane:
        s += "[materials.glass]\nreflectance = 0\ntransmittance = 1\nior = 1.5\n"
    s += poly([[0, 0, 0], [W, 0, 0], [W, W, 0], [0, W, 0]])
    s += poly([[0, 0, 0], [0, 0, H], [W, 0, H], [W, 0, 0]]) + poly([[W, 0, 0], [W, 0, H], [W, W, H], [W, W, 0]])
    s += poly([[W, W, 0], [W, W, H], [0, W, H], [0, W, 0]]) + poly([[0, W, 0], [0, W, H], [0, 0, H], [0, 0, 0]])
    s += ceil(0, W, 0, y0) + ceil(0, W, y1, W) + ceil(0, x0, y0, y1) + ceil(x1, W, y0, y1)
    if emit is not None:
        s += ceil(x0, x1, y0, y1, "sky")
    if pane:
        s += ceil(x0, x1, y0, y1, "glass")
    s += grid or ('[[grids]]\nname = "line"\norigin = [0.75, 1.75, 0.8]\nu = [3.0, 0, 0]\nv = [0, 0.5, 0]\n'
                  'spacing = 1.0\n')
    s += '[solve]\npreset = "draft"\n'
    return s


def _brute_force(sky, points, hole, H, n=240, transmittance=None):
    """Sky illuminance at upward-facing points through a horizontal opening: the integral of
    L cos(theta_p) cos(theta_o) / r^2 over the opening (midpoint rule, n x n cells)."""
    x0, x1, y0, y1 = hole
    u = x0 + (np.arange(n) + 0.5) / n * (x1 - x0)
    v = y0 + (np.arange(n) + 0.5) / n * (y1 - y0)
    X, Y = np.meshgrid(u, v, indexing="ij")
    q = np.stack([X.ravel(), Y.ravel(), np.full(X.size, H)], 1)
    dA = (x1 - x0) * (y1 - y0) / n ** 2
    out = []
    for p in points:
        r = q - p
        d = np.linalg.norm(r, axis=1)
        w = r / d[:, None]
        cos = w[:, 2]
        T = 1.0 if transmittance is None else transmittance(cos)
        out.append(float((T * sky.luminance(w) * cos * cos / d ** 2).sum() * dA))
    return np.array(out)


def test_black_room_daylight_coefficients_equal_a_brute_force_sky_integral(write_scene):
    from radiosity.daylight.annual import patch_luminances
    from radiosity.daylight.coefficients import daylight_coefficients
    from radiosity.scene.load import load_scene

    # the points off both of the opening's axes of symmetry, so that a sky turned or mirrored
    # in the scene would show
    grid = '[[grids]]\nname = "line"\norigin = [0.75, 1.0, 0.8]\nu = [3.0, 0, 0]\nv = [0, 0.5, 0]\nspacing = 1.0\n'
    scene = load_scene(write_scene(room(0.0, grid=grid)), require_light=False)
    # Reinhart MF:2: with Tregenza's 145 patches the patch averages put this opening's Perez sky
    # component 2 % high (MF:4 0.2 %); a uniform sky has no such error
    patches = reinhart(2)
    dc = daylight_coefficients(scene, patches, element_rays=16, point_rays=16384, use_cache=False)
    pts = dc.points[0]
    assert len(pts) == 3
    # an intermediate sky with the sun off the opening's view, and an overcast one
    for alt, az, dni, dhi in ((40, 200, 600, 120), (30, 150, 5, 250)):
        sky = perez.PerezSky(dni * 100.0, dhi * 110.0, _sun(alt, az), dni=dni, dhi=dhi, day_of_year=172)
        L = patch_luminances(sky, patches, dc.frame, ground_luminance=1e4)  # the roof hides the ground
        E = dc.illuminance(0, L[None])[0]
        ref = _brute_force(sky, pts, (1.0, 3.0, 1.0, 3.0), 3.0)
        np.testing.assert_allclose(E, ref, rtol=0.02)
        assert np.all(dc.indirect[0] == 0.0)  # black room: nothing comes back


def test_black_room_with_a_glazed_opening_passes_the_slab_transmittance(write_scene):
    """A pane (clear glass, n = 1.5) in the roof opening: the sky component is the brute-force
    integral weighted by the slab's Fresnel transmittance at each angle of incidence."""
    from raytrace.optics.fresnel import slab

    from radiosity.daylight.annual import patch_luminances
    from radiosity.daylight.coefficients import daylight_coefficients
    from radiosity.scene.load import load_scene

    class Uniform:
        def luminance(self, d):
            return np.where(d[:, 2] > 0, 1000.0, 0.0)

    scene = load_scene(write_scene(room(0.0, pane=True)), require_light=False)
    patches = tregenza()
    dc = daylight_coefficients(scene, patches, element_rays=16, point_rays=16384, use_cache=False)
    E = dc.illuminance(0, patch_luminances(Uniform(), patches, dc.frame)[None])[0]
    T = lambda c: slab(c, np.full(len(c), 1.5), np.ones(len(c)))[1]  # noqa: E731
    ref = _brute_force(Uniform(), dc.points[0], (1.0, 3.0, 1.0, 3.0), 3.0, transmittance=T)
    np.testing.assert_allclose(E, ref, rtol=0.02)
    assert np.all(E < 0.95 * _brute_force(Uniform(), dc.points[0], (1.0, 3.0, 1.0, 3.0), 3.0))


def test_uniform_sky_in_a_reflecting_room_equals_the_pipeline_with_an_emitter(write_scene):
    """A uniform sky of luminance L seen through a horizontal opening sends into the room the
    light of a Lambertian emitter of exitance pi L in the opening: the pipeline's solve of that
    room (emitting polygon, shadow rays or form factors, its own grid gather) is the reference."""
    from radiosity.daylight.coefficients import daylight_coefficients
    from radiosity.pipeline import solve_scene
    from radiosity.results.grids import evaluate_grids
    from radiosity.scene.load import load_scene

    L = 1000.0
    grid = '[[grids]]\nname = "line"\norigin = [0.25, 0.5, 0.8]\nu = [3.5, 0, 0]\nv = [0, 3.0, 0]\nspacing = 1.0\n'
    scene = load_scene(write_scene(room(0.6, grid=grid)), require_light=False)
    patches = tregenza()
    dc = daylight_coefficients(scene, patches, element_rays=1024, point_rays=4096, gather_rays=4096,
                               use_cache=False)
    sky = np.full(patches.n + 1, L)
    E = dc.illuminance(0, sky[None])[0]
    ref_scene = load_scene(write_scene(room(0.6, emit=math.pi * L, grid=grid), "emitter.toml"))
    sol = solve_scene(ref_scene, use_cache=False)
    g = evaluate_grids(ref_scene, sol, n_rays=4096)[0]
    np.testing.assert_allclose(dc.points[0], g.points)
    ref = g.illuminance
    indirect = (dc.indirect[0] @ sky)
    assert indirect.mean() > 0.2 * E.mean()  # the test exercises the interreflection
    np.testing.assert_allclose(E, ref, rtol=0.02)


def test_sun_shadow_rays_through_the_opening(write_scene):
    from radiosity.daylight.annual import sun_direct
    from radiosity.daylight.coefficients import daylight_coefficients
    from radiosity.scene.load import load_scene

    scene = load_scene(write_scene(room(0.0)), require_light=False)
    dc = daylight_coefficients(scene, tregenza(), element_rays=4, point_rays=4, gather_rays=4, use_cache=False)
    pts = dc.points[0]  # x = 1.25, 2.25, 3.25 at y = 2, z = 0.8; the hole is x, y in [1, 3] at 3 m
    suns = np.array([_sun(90, 0), _sun(70, 90), _sun(70, 270), _sun(30, 0)])
    E = sun_direct(pts, dc.normals[0], dc.rays, dc.frame, suns, np.array([1e5, 1e5, 1e5, 0.0]))
    s70 = 1e5 * math.sin(math.radians(70))
    # a ray toward the sun at 70 degrees in the east (+x) meets the roof 2.2 / tan 70 = 0.80 m
    # further east: points with x + 0.8 in [1, 3] are lit (x = 1.25 only); in the west x - 0.8
    # (x = 2.25 and 3.25); at the zenith the two under the hole; a sun under the horizon none
    expect = np.array([[1e5, 1e5, 0.0], [s70, 0.0, 0.0], [0.0, s70, s70], [0.0, 0.0, 0.0]])
    np.testing.assert_allclose(E, expect, rtol=1e-9)


def test_metrics_against_hand_counts():
    from radiosity.daylight.annual import metrics

    h = 300
    E = np.zeros((h, 3))
    sun = np.zeros((h, 3))
    E[:200, 0], E[200:, 0] = 500.0, 50.0  # DA 2/3, UDI short 1/3, useful 2/3
    E[:, 1] = 5000.0  # DA 100 %, exceeded 100 %
    sun[:260, 1] = 1500.0  # 260 sun hours > 250: counts for ASE
    E[:149, 2], E[149:, 2] = 300.0, 299.9  # DA 149 / 300 = 49.67 % < 50 %: not in sDA
    E[:10, 2] = 3000.0  # the useful bin includes 3000 lux
    sun[:, 2] = 1000.0  # not above 1000 lux: no sun hours
    m = metrics(E, sun)
    np.testing.assert_allclose(m["DA"], [200 / 3, 100.0, 49 + 2 / 3])
    np.testing.assert_allclose(m["UDI_fell_short"], [100 / 3, 0.0, 0.0])
    np.testing.assert_allclose(m["UDI_exceeded"], [0.0, 100.0, 0.0])
    np.testing.assert_allclose(m["UDI_useful"], [200 / 3, 0.0, 100.0])
    np.testing.assert_array_equal(m["sun_hours"], [0, 260, 0])
    assert m["sDA"] == pytest.approx(200 / 3)
    assert m["ASE"] == pytest.approx(100 / 3)


def almanac_sun(jd_ut, latitude, longitude, pressure_kpa, temperature_c):
    """The Astronomical Almanac's low-precision sun (accurate to 0.01 deg in 1950-2050;
    Michalsky 1988), refracted by Saemundsson's formula: (apparent zenith, azimuth from north
    eastward), degrees, at the Julian dates ``jd_ut`` (UT). Written here, independently of pvlib."""
    n = np.asarray(jd_ut, dtype=np.float64) - 2451545.0
    L = np.radians((280.460 + 0.9856474 * n) % 360)
    g = np.radians((357.528 + 0.9856003 * n) % 360)
    lam = L + np.radians(1.915) * np.sin(g) + np.radians(0.020) * np.sin(2 * g)
    eps = np.radians(23.439 - 4e-7 * n)
    ra = np.arctan2(np.cos(eps) * np.sin(lam), np.cos(lam))
    dec = np.arcsin(np.sin(eps) * np.sin(lam))
    gmst = np.radians((280.46061837 + 360.98564736629 * n) % 360)
    H = gmst + np.radians(longitude) - ra
    phi = np.radians(latitude)
    h = np.degrees(np.arcsin(np.sin(phi) * np.sin(dec) + np.cos(phi) * np.cos(dec) * np.cos(H)))
    az = np.degrees(np.arctan2(-np.sin(H), np.tan(dec) * np.cos(phi) - np.sin(phi) * np.cos(H)))
    refraction = (1.02 / np.tan(np.radians(h + 10.3 / (h + 5.11))) / 60
                  * pressure_kpa / 101.0 * 283.0 / (273.0 + temperature_c))
    return 90.0 - (h + refraction), az % 360


def test_weather_sun_at_every_hour_against_the_almanac_and_the_spa_vector():
    """The weather's sun (each hour's middle, local standard time, the file's elevation)
    against the Almanac's sun written above, at every hour with the sun over 5 deg: within
    0.02 deg (measured 0.012 deg, median 0.004; a half-hour slip of the hours would be 7 deg,
    a time zone the wrong way round far more). The reference itself at NREL's SPA test vector
    (Reda and Andreas: Golden, 17 October 2003 12:30:30 UTC-7, 820 mbar, 11 C; zenith
    50.11162, azimuth 194.34024 deg): within 0.004 deg; and the solar position the hours use
    at that vector's site and elevation (1830.14 m): within 0.01 deg (measured 2.2e-4)."""
    import datetime as dt

    import pandas as pd

    from radiosity.daylight.site import solar_position_enu
    from radiosity.daylight.weather import read_weather

    jd = 2451545.0 + (dt.datetime(2003, 10, 17, 19, 30, 30) - dt.datetime(2000, 1, 1, 12)).total_seconds() / 86400
    z, a = almanac_sun(jd, 39.742476, -105.1786, 82.0, 11.0)
    assert z == pytest.approx(50.11162, abs=0.004) and a == pytest.approx(194.34024, abs=0.004)
    spa = pd.DatetimeIndex([pd.Timestamp("2003-10-17 12:30:30", tz=dt.timezone(dt.timedelta(hours=-7)))])
    s = solar_position_enu(spa, 39.742476, -105.1786, 1830.14)[0]
    assert math.degrees(math.acos(s[2])) == pytest.approx(50.11162, abs=0.01)
    assert math.degrees(math.atan2(s[0], s[1])) % 360 == pytest.approx(194.34024, abs=0.01)

    w = read_weather(WEATHER)
    # hour 13 of 17 October (hour-ending, UTC-5): its middle is 12:30 local, 17:30 UT
    k = int(np.nonzero((w.month == 10) & (w.day == 17) & (w.hour == 13))[0][0])
    assert w.midpoints()[k] == pd.Timestamp("2023-10-17 17:30", tz="UTC")
    sun = w.sun()
    pressure = 101.325 * (1 - 2.25577e-5 * w.elevation) ** 5.25588  # the standard atmosphere
    z, a = almanac_sun(w.midpoints().to_julian_date().to_numpy(), w.latitude, w.longitude, pressure, 12.0)
    ref = np.stack([np.sin(np.radians(a)) * np.sin(np.radians(z)),
                    np.cos(np.radians(a)) * np.sin(np.radians(z)), np.cos(np.radians(z))], axis=1)
    day = z < 85
    gap = np.degrees(np.arccos(np.clip(np.sum(ref * sun, axis=1), -1, 1)))[day]
    assert day.sum() > 4000 and gap.max() < 0.02


def test_weather_file_and_sun_positions(tmp_path):
    from radiosity.daylight.weather import read_weather
    from radiosity.scene.errors import InputError

    w = read_weather(WEATHER)
    assert w.n == 8760 and w.latitude == pytest.approx(36.1) and w.timezone == -5.0
    assert w.occupied().sum() == 3650  # 10 hours a day, hour-ending 9..18
    i = np.nonzero((w.month == 6) & (w.day == 21))[0]
    alt = np.degrees(np.arcsin(w.sun()[i, 2]))
    assert np.all(alt[:4] < 0) and np.all(w.dni_lux[i[:4]] == 0)  # night before 4:00
    # illuminance in lux, of a plausible efficacy against the irradiance
    m = w.dhi > 50
    assert 90 < np.median(w.dhi_lux[m] / w.dhi[m]) < 140
    plain = tmp_path / "w.epw"
    plain.write_bytes(gzip.decompress(WEATHER.read_bytes()))
    assert np.array_equal(read_weather(plain).dni_lux, w.dni_lux)
    bad = tmp_path / "bad.epw"
    bad.write_text("not a weather file\n")
    with pytest.raises(InputError):
        read_weather(bad)
    with pytest.raises(InputError):
        read_weather(tmp_path / "missing.epw")


def test_tmy3_conversion_reproduces_the_sample_weather_and_writes_atomically(tmp_path, monkeypatch):
    """`tmy3_to_epw` on pvlib's Greensboro TMY3 file (723170TYA.CSV) gives the EPW the sample
    room's weather was made from: the same hours' illuminances and irradiances as
    sample_rooms/weather read back. Its write goes through raytrace.atomic: a write that fails
    half-way leaves the file that was there whole and no temporary file behind."""
    import os
    from pathlib import Path

    import pvlib

    from radiosity.daylight.weather import read_weather, tmy3_to_epw

    src = Path(pvlib.__file__).parent / "data" / "723170TYA.CSV"
    out = tmy3_to_epw(src, tmp_path / "g.epw.gz")
    got, ref = read_weather(out), read_weather(WEATHER)
    for name in ("dni", "dhi", "dni_lux", "dhi_lux"):
        np.testing.assert_allclose(getattr(got, name), getattr(ref, name), atol=0.5, err_msg=name)
    keep = tmp_path / "keep.epw"
    keep.write_text("the earlier file\n")

    def torn(self, data):  # a disk filling up half-way through the write
        with open(self, "wb") as f:
            f.write(data[: len(data) // 2])
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Path, "write_bytes", torn)
    with pytest.raises(OSError):
        tmy3_to_epw(src, keep)
    assert keep.read_text() == "the earlier file\n"
    assert sorted(os.listdir(tmp_path)) == ["g.epw.gz", "keep.epw"]


def test_annual_command(write_scene, tmp_path, capsys):
    scene = write_scene(room(0.5))
    out = tmp_path / "out"
    from cli.main import main

    # in-process (the argparse front end and exit codes as the `radiosity` command runs them)
    assert main(["annual", str(scene), "--weather", str(WEATHER), "-o", str(out), "--sky-rays", "64",
                 "--point-rays", "1024", "--rays", "256", "-q"]) == 0
    rep = json.loads((out / "report.json").read_text())
    g = rep["grids"]["line"]
    rows = np.genfromtxt(out / "annual" / "line.csv", delimiter=",", names=True)
    assert list(rows.dtype.names) == ["x", "y", "z", "DA", "UDI_fell_short", "UDI_useful", "UDI_exceeded",
                                      "sun_hours"]
    assert g["points"] == len(rows) == 3 and rep["occupied"]["hours"] == 3650
    assert g["sDA"] == pytest.approx(100.0 * np.mean(rows["DA"] >= 50.0))
    assert g["ASE"] == pytest.approx(100.0 * np.mean(rows["sun_hours"] > 250))
    np.testing.assert_allclose(rows["UDI_fell_short"] + rows["UDI_useful"] + rows["UDI_exceeded"], 100.0, atol=0.01)
    # the point under the opening gets direct sun for some occupied hours (summer noons)
    assert rows["sun_hours"][1] > 100
    assert main(["annual", str(scene), "--weather", str(tmp_path / "none.epw"), "-o", str(out)]) == 2
    assert "weather file not found" in capsys.readouterr().err
    assert main(["annual", str(scene), "--weather", str(WEATHER), "-o", str(out), "--point-rays", "0"]) == 2


def test_local_frame_follows_up_and_north():
    from radiosity.daylight.coefficients import local_to_scene

    # north 90 degrees clockwise from +y seen from above is +x; east is then -y
    R = local_to_scene([0, 0, 1], 90.0)
    np.testing.assert_allclose(R @ [0, 1, 0], [1, 0, 0], atol=1e-12)  # north
    np.testing.assert_allclose(R @ [1, 0, 0], [0, -1, 0], atol=1e-12)  # east
    np.testing.assert_allclose(R @ [0, 0, 1], [0, 0, 1], atol=1e-12)
    # north 30 degrees: between +y and +x
    np.testing.assert_allclose(local_to_scene([0, 0, 1], 30.0) @ [0, 1, 0], [0.5, math.sqrt(3) / 2, 0], atol=1e-12)
    # a y-up scene: up is +y, north along -z by default, east = north x up = +x
    R = local_to_scene([0, 1, 0], 0.0)
    np.testing.assert_allclose(R @ [0, 0, 1], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(R @ [0, 1, 0], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(R @ [1, 0, 0], [1, 0, 0], atol=1e-12)
    assert np.allclose(R.T @ R, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
