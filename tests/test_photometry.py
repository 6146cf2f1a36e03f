"""Tests of radiosity.scene.photometry: IES LM-63 and EULUMDAT readers, symmetry expansion,
interpolation and flux.

Tolerances (stated per check):
  * table read back vs the table written, at grid nodes: 1e-9 relative (plus 1e-12 of the
    peak for zeros); the writers print shortest round-trip floats, so this is exact in practice;
  * intensity at random angles vs an independent bilinear interpolant (scipy
    RegularGridInterpolator) of the expanded analytic table: 1e-9 relative;
  * intensity at random angles vs the analytic function itself: 1 % of the peak
    (interpolation error of 2.5 x 10 deg tables);
  * integrated flux vs header lumens (= the analytic integral of the function): 1 %;
  * isotropic 100 cd source: 4 pi 100 lm within 0.1 %; Lambertian cosine: pi I0 within 0.5 %.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from radiosity.scene.errors import InputError
from radiosity.scene.photometry import (
    Photometry,
    load_photometry,
    read_ies,
    read_ldt,
)
from photometry_files import write_ies, write_ldt

DATA = Path(__file__).parent / "data" / "photometry"
I0 = 250.0  # cd, scale of the analytic distributions

NODE_RTOL = 1e-9
INTERP_RTOL = 1e-9
FLUX_RTOL = 0.01


# --------------------------------------------------------------------------------------
# analytic distributions, type C: f(C deg, gamma deg) -> cd, and their exact flux
# --------------------------------------------------------------------------------------


def _cg(c_deg, g_deg):
    return np.radians(np.asarray(c_deg, float)), np.radians(np.asarray(g_deg, float))


def f_rot(c, g):  # rotationally symmetric, whole sphere
    c, g = _cg(c, g)
    return I0 * (1.5 + np.cos(g)) + 0 * c


def f_quad(c, g):  # symmetric about C0-C180 and C90-C270
    c, g = _cg(c, g)
    return I0 * (1.5 + np.cos(g)) * (1 + 0.3 * np.cos(2 * c))


def f_bi0(c, g):  # symmetric about the C0-C180 plane only: I(C) = I(-C)
    c, g = _cg(c, g)
    return I0 * (1.5 + np.cos(g)) * (1 + 0.3 * np.cos(2 * c) + 0.2 * np.cos(c))


def f_bi90(c, g):  # symmetric about the C90-C270 plane only: I(C) = I(180 - C)
    c, g = _cg(c, g)
    return I0 * (1.5 + np.cos(g)) * (1 + 0.3 * np.cos(2 * c) + 0.2 * np.sin(c))


def f_full(c, g):  # no symmetry
    c, g = _cg(c, g)
    return I0 * (1.5 + np.cos(g)) * (1 + 0.3 * np.cos(2 * c) + 0.2 * np.cos(c) + 0.15 * np.sin(c))


def f_down(c, g):  # downlight, 0 above the horizon
    c, g = _cg(c, g)
    value = I0 * np.cos(g) ** 2 * (1 + 0.3 * np.sin(g) ** 2 * np.cos(2 * c))
    return np.where(g <= np.pi / 2 + 1e-12, value, 0.0)


def f_up(c, g):  # uplight, 0 below the horizon
    c, g = _cg(c, g)
    value = I0 * np.cos(g) ** 2 * (1 + 0.3 * np.sin(g) ** 2 * np.cos(c))
    return np.where(g >= np.pi / 2 - 1e-12, value, 0.0)


# C harmonics integrate to 0 over 0..360, so the flux is 2 pi x the gamma integral
FLUX_SPHERE = 2 * math.pi * I0 * 3.0  # int_0^pi (1.5 + cos g) sin g dg = 3
FLUX_HEMI = 2 * math.pi * I0 / 3.0  # int cos^2 g sin g dg over a hemisphere = 1/3

V_SPHERE = np.arange(0.0, 180.001, 2.5)
V_DOWN = np.arange(0.0, 90.001, 2.5)
V_UP = np.arange(90.0, 180.001, 2.5)
C_FULL = np.arange(0.0, 360.001, 10.0)

# name: (horizontal angles stored in the file, vertical angles, function, exact flux)
IES_C_CASES = {
    "rotational": (np.array([0.0]), V_SPHERE, f_rot, FLUX_SPHERE),
    "quadrant_0_90": (np.arange(0.0, 90.001, 10.0), V_SPHERE, f_quad, FLUX_SPHERE),
    "bilateral_0_180": (np.arange(0.0, 180.001, 10.0), V_SPHERE, f_bi0, FLUX_SPHERE),
    "bilateral_90_270": (np.arange(90.0, 270.001, 10.0), V_SPHERE, f_bi90, FLUX_SPHERE),
    "full_0_360": (np.arange(0.0, 360.001, 10.0), V_SPHERE, f_full, FLUX_SPHERE),
    "full_0_350": (np.arange(0.0, 350.001, 10.0), V_SPHERE, f_full, FLUX_SPHERE),
    "vertical_0_90": (np.arange(0.0, 90.001, 10.0), V_DOWN, f_down, FLUX_HEMI),
    "vertical_90_180": (np.arange(0.0, 180.001, 10.0), V_UP, f_up, FLUX_HEMI),
}


def table_of(f, h, v):
    hh, vv = np.meshgrid(h, v, indexing="ij")
    return f(hh, vv)


def expected_grid(h):
    return np.array([0.0, 360.0]) if h.size == 1 else C_FULL


def check_against_table(p: Photometry, f, v, c_grid, rng):
    """Nodes equal f; random angles equal an independent bilinear interpolant of f's table."""
    np.testing.assert_allclose(p.vertical_deg, v, rtol=0, atol=1e-12)
    np.testing.assert_allclose(p.horizontal_deg, c_grid, rtol=0, atol=1e-12)
    ref_table = table_of(f, c_grid, v)
    peak = ref_table.max()
    np.testing.assert_allclose(p.candela, ref_table, rtol=NODE_RTOL, atol=1e-12 * peak)

    # random angles, gamma partly outside the table, C unwrapped over three turns
    n = 3000
    g = rng.uniform(max(0.0, v[0] - 10.0), min(180.0, v[-1] + 10.0), n)
    c = rng.uniform(-360.0, 720.0, n)
    got = p.intensity(np.radians(g), np.radians(c))
    interp = RegularGridInterpolator((c_grid, v), ref_table, method="linear")
    inside = (g >= v[0]) & (g <= v[-1])
    want = np.where(inside, interp(np.column_stack([np.mod(c, 360.0), np.clip(g, v[0], v[-1])])), 0.0)
    np.testing.assert_allclose(got, want, rtol=INTERP_RTOL, atol=1e-12 * peak)
    # and the interpolant is close to the function itself
    assert np.max(np.abs(got - np.where(inside, f(c, g), 0.0))) < 0.01 * peak


# --------------------------------------------------------------------------------------
# IES type C: every symmetry
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", sorted(IES_C_CASES))
def test_ies_type_c_symmetries_round_trip(tmp_path, case):
    h, v, f, flux = IES_C_CASES[case]
    path = tmp_path / f"{case}.ies"
    write_ies(path, h, v, table_of(f, h, v), flux)
    p = read_ies(path)
    check_against_table(p, f, v, expected_grid(h), np.random.default_rng(1))
    assert p.lumens == pytest.approx(flux, rel=1e-12)
    assert p.flux() == pytest.approx(p.lumens, rel=FLUX_RTOL)
    assert p.tilt is None
    assert p.source == str(path)


@pytest.mark.parametrize("version", ["LM-63-1986", "LM-63-1991", "LM-63-1995", "LM-63-2002", "LM-63-2019"])
def test_ies_versions_round_trip(tmp_path, version):
    h, v, f, flux = IES_C_CASES["bilateral_0_180"]
    path = tmp_path / "v.ies"
    write_ies(path, h, v, table_of(f, h, v), flux, version=version)
    first = path.read_text().splitlines()[0]
    expected_first = {
        "LM-63-1986": "radiosity test photometry",
        "LM-63-1991": "IESNA91",
        "LM-63-1995": "IESNA:LM-63-1995",
        "LM-63-2002": "IESNA:LM-63-2002",
        "LM-63-2019": "IES:LM-63-2019",
    }[version]
    assert first == expected_first
    p = read_ies(path)
    check_against_table(p, f, v, C_FULL, np.random.default_rng(2))
    assert p.flux() == pytest.approx(flux, rel=FLUX_RTOL)


def _ies_text(header, *, third, multiplier="2", ballast="0.9", lumens="1500", lamps="2"):
    return "\n".join(
        [
            *header,
            "TILT=NONE",
            f"{lamps} {lumens} {multiplier} 3 1 1 2 0.1 0.1 0.05",
            f"{ballast} {third} 30",
            "0 45 90",
            "0",
            "100 80 20",
        ]
    )


@pytest.mark.parametrize(
    "header, third, factor",
    [
        (["first free-form label line of a 1986 file", "second label line"], "0.95", 2 * 0.9 * 0.95),
        # 1995: the third factor is the ballast-lamp photometric factor and applies
        (["IESNA:LM-63-1995", "[TEST] x", "[MANUFAC] y"], "0.95", 2 * 0.9 * 0.95),
        (["IESNA:LM-63-2002", "[TEST] x", "[MANUFAC] y"], "1", 2 * 0.9),  # future use
        # 2019: the file generation type, not a factor
        (["IES:LM-63-2019", "[TEST] x", "[MANUFAC] y"], "1.10000", 2 * 0.9),
    ],
)
def test_ies_multipliers_by_version(tmp_path, header, third, factor):
    path = tmp_path / "m.ies"
    path.write_text(_ies_text(header, third=third))
    p = read_ies(path)
    np.testing.assert_allclose(p.candela[0], np.array([100, 80, 20]) * factor, rtol=1e-12)
    assert p.lumens == 3000.0  # 2 lamps x 1500 lm
    np.testing.assert_array_equal(p.horizontal_deg, [0, 360])


def test_ies_absolute_photometry_has_nan_lumens(tmp_path):
    path = tmp_path / "abs.ies"
    path.write_text(_ies_text(["IESNA:LM-63-2002", "[TEST] x"], third="1", lumens="-1", lamps="1"))
    assert math.isnan(read_ies(path).lumens)
    write_ies(tmp_path / "abs2.ies", [0], [0, 90], [[10, 5]], None)
    assert math.isnan(read_ies(tmp_path / "abs2.ies").lumens)


def test_ies_free_wrapping_commas_and_keywords(tmp_path):
    """Numbers wrap anywhere, commas separate, [MORE] and unknown keywords are skipped."""
    text = "\r\n".join(
        [
            "IESNA:LM-63-2002",
            "[TEST] wrap test",
            "[MANUFAC] radiosity",
            "[_CUSTOM] vendor keyword",
            "[MORE] continued",
            "TILT=NONE",
            "1",
            "1000 1",
            "3 2 1",
            "2 0 0 0 1 1 0",
            "0,45,",
            "90 0 90 100",
            "80",
            "20 100 70 10",
        ]
    )
    path = tmp_path / "wrap.ies"
    path.write_text(text)
    p = read_ies(path)
    np.testing.assert_allclose(p.vertical_deg, [0, 45, 90])
    np.testing.assert_allclose(p.intensity(np.radians([45, 45]), np.radians([0, 90])), [80, 70])


# --------------------------------------------------------------------------------------
# IES type B
# --------------------------------------------------------------------------------------


def f_b(h_deg, v_deg, lateral_symmetric):
    """Type B distribution I(H, V); exact flux I0 * pi / 2 (dOmega = cos H dH dV)."""
    h, v = np.radians(h_deg), np.radians(v_deg)
    asym = 1.0 if lateral_symmetric else 1 + 0.2 * np.sin(h)
    return I0 * np.cos(h) ** 3 * np.cos(v) ** 3 * (1 + 0.3 * np.sin(v)) * asym


def b_angles(d):
    """Type B (H, V) of unit vectors, the frame documented in radiosity.scene.photometry."""
    return np.degrees(np.arcsin(np.clip(d[..., 1], -1, 1))), np.degrees(np.arctan2(d[..., 0], -d[..., 2]))


def c_dirs(c_deg, g_deg):
    c, g = np.radians(c_deg), np.radians(g_deg)
    return np.stack([np.sin(g) * np.cos(c), np.sin(g) * np.sin(c), -np.cos(g)], axis=-1)


@pytest.mark.parametrize("lateral_symmetric", [False, True], ids=["H_-90_90", "H_0_90"])
def test_ies_type_b_round_trip(tmp_path, lateral_symmetric):
    hb = np.arange(0.0 if lateral_symmetric else -90.0, 90.001, 2.5)
    vb = np.arange(-90.0, 90.001, 2.5)
    hh, vv = np.meshgrid(hb, vb, indexing="ij")
    table = f_b(hh, vv, lateral_symmetric)
    flux = I0 * math.pi / 2
    path = tmp_path / "b.ies"
    write_ies(path, hb, vb, table, flux, photometric_type=2)
    p = read_ies(path)

    # resampled onto C 0..360 x gamma 0..90 (front hemisphere) with the file's 2.5 deg step
    np.testing.assert_allclose(p.vertical_deg, np.arange(0, 90.001, 2.5), atol=1e-12)
    np.testing.assert_allclose(p.horizontal_deg, np.arange(0, 360.001, 2.5), atol=1e-12)

    # at the C nodes: exactly the type B bilinear interpolant at the node's (H, V)
    cc, gg = np.meshgrid(p.horizontal_deg, p.vertical_deg, indexing="ij")
    hq, vq = b_angles(c_dirs(cc, gg))
    if lateral_symmetric:
        hq = np.abs(hq)
    interp_b = RegularGridInterpolator((hb, vb), table, method="linear")
    want = interp_b(np.stack([np.clip(hq, hb[0], hb[-1]), vq], axis=-1))
    np.testing.assert_allclose(p.candela, want, rtol=NODE_RTOL, atol=1e-12 * I0)

    # random directions over the whole sphere: close to the analytic function, 0 behind
    rng = np.random.default_rng(3)
    d = rng.normal(size=(4000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    hd, vd = b_angles(d)
    truth = np.where(d[:, 2] <= 0, f_b(hd, vd, lateral_symmetric), 0.0)
    got = p.intensity_dir(d)
    assert np.max(np.abs(got - truth)) < 0.01 * I0
    assert np.all(got[d[:, 2] > 1e-9] == 0)

    assert p.flux() == pytest.approx(flux, rel=FLUX_RTOL)


def test_ies_type_b_frame_convention(tmp_path):
    """H = 0, V = 0 is the nadir; V turns toward +x (C0), H toward +y (C90)."""
    hb = np.arange(-90.0, 90.001, 2.5)
    vb = np.arange(-90.0, 90.001, 2.5)
    hh, vv = np.meshgrid(hb, vb, indexing="ij")
    table = 200.0 + vv + 0.5 * hh  # linear, so every interpolation is exact
    path = tmp_path / "frame.ies"
    write_ies(path, hb, vb, table, 1000.0, photometric_type=2)
    p = read_ies(path)
    g = np.radians([30.0, 30.0, 30.0, 30.0, 0.0])
    c = np.radians([0.0, 180.0, 90.0, 270.0, 0.0])
    np.testing.assert_allclose(p.intensity(g, c), [230.0, 170.0, 215.0, 185.0, 200.0], rtol=1e-9)


# --------------------------------------------------------------------------------------
# TILT
# --------------------------------------------------------------------------------------


def test_ies_tilt_include(tmp_path):
    h, v, f, flux = IES_C_CASES["quadrant_0_90"]
    angles = np.arange(0.0, 90.001, 5.0)  # 19 pairs: wraps over several lines
    factors = 1.0 - 0.002 * angles
    path = tmp_path / "tilt.ies"
    write_ies(path, h, v, table_of(f, h, v), flux, tilt=(angles, factors))
    assert "TILT=INCLUDE" in path.read_text()
    p = read_ies(path)
    assert p.tilt.geometry == 1
    np.testing.assert_allclose(p.tilt.angles_deg, angles)
    np.testing.assert_allclose(p.tilt.factors, factors)
    check_against_table(p, f, v, C_FULL, np.random.default_rng(4))  # as measured: not yet applied
    assert p.flux() == pytest.approx(flux, rel=FLUX_RTOL)


def test_ies_tilt_file(tmp_path):
    (tmp_path / "lamp.tlt").write_text("1\n3\n0 45\n90\n1 0.9 0.8\n")
    path = tmp_path / "tiltfile.ies"
    path.write_text(
        "\n".join(
            ["IESNA:LM-63-1995", "[TEST] t", "TILT=lamp.tlt", "1 1000 1 3 1 1 2 0 0 0", "1 1 0", "0 45 90", "0", "100 80 20"]
        )
    )
    p = read_ies(path)
    np.testing.assert_allclose(p.tilt.angles_deg, [0, 45, 90])
    np.testing.assert_allclose(p.tilt.factors, [1, 0.9, 0.8])
    np.testing.assert_allclose(p.candela[0], [100, 80, 20])
    # a luminaire aimed 45 deg from the nadir takes the factor at 45 deg
    from radiosity.transport.luminaires import luminaire_frame

    aim = np.array([math.sin(math.pi / 4), 0.0, -math.cos(math.pi / 4)])
    np.testing.assert_allclose(p.mounted(luminaire_frame(aim, 0.0)).candela[0], [90, 72, 18], rtol=1e-12)


def _downlight_pair(tmp_path, factors, angles=(0.0, 30.0, 60.0, 90.0), geometry=1):
    """The same quadrant table written with TILT=NONE and with TILT=INCLUDE."""
    h, v, f, flux = IES_C_CASES["quadrant_0_90"]
    table = table_of(f, h, v)
    plain, tilted = tmp_path / "plain.ies", tmp_path / "tilted.ies"
    write_ies(plain, h, v, table, flux)
    write_ies(tilted, h, v, table, flux, tilt=(np.asarray(angles), np.asarray(factors), geometry))
    return plain, tilted


def _sources(tmp_path, phot, aim, rotation=0.0):
    from radiosity.scene.load import load_scene
    from radiosity.transport.luminaires import make_sources

    scene = tmp_path / f"scene_{phot.stem}.toml"
    scene.write_text(
        '[materials.w]\nreflectance = 0.5\n'
        '[[surfaces]]\nmaterial = "w"\n'
        "polygon = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]\n"
        f'[[luminaires]]\nname = "d"\nposition = [0.5, 0.5, 2]\nphotometry = "{phot.as_posix()}"\n'
        f"aim = {list(map(float, aim))}\nrotation = {rotation}\n"
    )
    return make_sources(load_scene(scene))[0]


def test_ies_tilt_factor_at_the_mounting_angle_scales_intensity_and_flux(tmp_path):
    """LM-63 geometry 1: a downlight aimed at the nadir has tilt angle 0, so its candela and
    flux are the TILT=NONE file's times the factor at 0 deg (0.5 here); the plain file
    is the independent reference."""
    plain, tilted = _downlight_pair(tmp_path, [0.5, 0.7, 0.9, 1.0])
    down = [0.0, 0.0, -1.0]
    a, b = _sources(tmp_path, plain, down), _sources(tmp_path, tilted, down)
    dirs = np.random.default_rng(7).normal(size=(64, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    np.testing.assert_allclose(b.candela(dirs), 0.5 * a.candela(dirs), rtol=1e-12)
    assert b.lumens == pytest.approx(0.5 * a.lumens, rel=1e-12)
    assert a.lumens > 0


@pytest.mark.parametrize("geometry, aim, rotation, angle", [
    (1, [math.sin(math.radians(60)), 0, -math.cos(math.radians(60))], 0.0, 60.0),  # tilted 60 in C0
    (1, [0, math.sin(math.radians(30)), -math.cos(math.radians(30))], 0.0, 30.0),  # tilted 30 in C90
    (2, [math.sin(math.radians(60)), 0, -math.cos(math.radians(60))], 0.0, 60.0),
    (3, [math.sin(math.radians(60)), 0, -math.cos(math.radians(60))], 0.0, 60.0),  # lamp (x) tilts
    (3, [0, math.sin(math.radians(60)), -math.cos(math.radians(60))], 0.0, 0.0),   # lamp stays level
    (3, [0, math.sin(math.radians(60)), -math.cos(math.radians(60))], 90.0, 60.0),  # turned: x tilts
])
def test_ies_tilt_angle_of_each_geometry(tmp_path, geometry, aim, rotation, angle):
    """The factor a tilted luminaire takes is the file's factor (linear in angle here,
    f = 1 - angle / 180) at the tilt angle of the rule in radiosity.scene.photometry.tilt."""
    angles = np.array([0.0, 90.0, 180.0])
    plain, tilted = _downlight_pair(tmp_path, 1.0 - angles / 180.0, angles, geometry)
    a, b = _sources(tmp_path, plain, aim, rotation), _sources(tmp_path, tilted, aim, rotation)
    assert b.lumens / a.lumens == pytest.approx(1.0 - angle / 180.0, rel=1e-9)


# --------------------------------------------------------------------------------------
# reference sources
# --------------------------------------------------------------------------------------


def test_isotropic_source_flux(tmp_path):
    path = tmp_path / "iso.ies"
    write_ies(path, [0.0], np.arange(0.0, 180.001, 5.0), np.full((1, 37), 100.0), 4 * math.pi * 100)
    p = read_ies(path)
    assert p.flux() == pytest.approx(4 * math.pi * 100, rel=1e-3)
    rng = np.random.default_rng(5)
    d = rng.normal(size=(100, 3))
    np.testing.assert_allclose(p.intensity_dir(d), 100.0, rtol=1e-12)


def test_lambertian_cosine_sample():
    """tests/data/photometry/cosine.ies: I = I0 cos(gamma), I0 = 1000/pi cd, 0 above 90 deg."""
    p = load_photometry(DATA / "cosine.ies")
    i0 = 1000.0 / math.pi
    assert p.lumens == 1000.0
    assert p.flux() == pytest.approx(math.pi * i0, rel=5e-3)
    g = np.radians([0.0, 60.0, 90.0, 120.0, 180.0])
    np.testing.assert_allclose(p.intensity(g, np.zeros(5)), [i0, i0 / 2, 0, 0, 0], rtol=1e-8, atol=1e-6)
    gr = np.random.default_rng(6).uniform(0, math.pi / 2, 500)
    assert np.max(np.abs(p.intensity(gr, 0.0 * gr) - i0 * np.cos(gr))) < 2e-3 * i0


def test_downlight_sample():
    """Bilateral 0..180 IES 2002 file: 2 x 1800 lm lamps, table flux 75 % of that."""
    p = load_photometry(DATA / "downlight_2002.ies")
    assert p.lumens == 3600.0
    assert p.flux() == pytest.approx(0.75 * p.lumens, rel=FLUX_RTOL)
    # bilateral about C0-C180: I(C) = I(360 - C)
    g = np.radians(np.random.default_rng(7).uniform(0, 90, 200))
    c = np.radians(np.random.default_rng(8).uniform(0, 360, 200))
    np.testing.assert_allclose(p.intensity(g, c), p.intensity(g, -c), rtol=1e-12)
    assert np.all(p.intensity(np.radians([90.5, 135.0]), [0.0, 0.0]) == 0)


def test_ldt_sample():
    """Isym 4 EULUMDAT: one set of 2 lamps, 5200 lm in all, LOR 80 %; table flux = 4160 lm."""
    p = load_photometry(DATA / "sample.ldt")
    assert p.lumens == pytest.approx(5200 * 0.8)
    assert p.flux() == pytest.approx(p.lumens, rel=FLUX_RTOL)
    np.testing.assert_allclose(p.horizontal_deg, np.arange(0, 360.001, 15.0))


@pytest.mark.parametrize("name", ["cosine.ies", "downlight_2002.ies", "sample.ldt"])
def test_flux_matches_brute_force_quadrature(name):
    """flux() (exact for the interpolant) vs a fine midpoint rule over intensity()."""
    p = load_photometry(DATA / name)
    n_g, n_c = 1440, 720
    g = (np.arange(n_g) + 0.5) * math.pi / n_g
    c = (np.arange(n_c) + 0.5) * 2 * math.pi / n_c
    gg, cc = np.meshgrid(g, c, indexing="ij")
    brute = np.sum(p.intensity(gg, cc) * np.sin(gg)) * (math.pi / n_g) * (2 * math.pi / n_c)
    assert p.flux() == pytest.approx(brute, rel=1e-3)


# --------------------------------------------------------------------------------------
# EULUMDAT: every symmetry indicator
# --------------------------------------------------------------------------------------

# Isym: (C planes given to the writer (= stored in the file), function)
LDT_CASES = {
    0: (np.arange(0.0, 350.001, 10.0), f_full),
    1: (np.array([0.0]), f_rot),
    2: (np.arange(0.0, 180.001, 10.0), f_bi0),
    3: (np.arange(-90.0, 90.001, 10.0), f_bi90),  # C270 .. C360=C0 .. C90
    4: (np.arange(0.0, 90.001, 10.0), f_quad),
}


@pytest.mark.parametrize("isym", sorted(LDT_CASES))
def test_ldt_symmetries_round_trip(tmp_path, isym):
    c, f = LDT_CASES[isym]
    v = V_SPHERE
    path = tmp_path / f"isym{isym}.ldt"
    write_ldt(path, c, v, table_of(f, c, v), FLUX_SPHERE, symmetry=isym)
    p = read_ldt(path)
    check_against_table(p, f, v, expected_grid(c), np.random.default_rng(10 + isym))
    assert p.lumens == pytest.approx(FLUX_SPHERE, rel=1e-12)
    assert p.flux() == pytest.approx(p.lumens, rel=FLUX_RTOL)


def test_ldt_isym3_stores_planes_from_c270(tmp_path):
    c, f = LDT_CASES[3]
    v = V_SPHERE
    path = tmp_path / "isym3.ldt"
    write_ldt(path, c, v, table_of(f, c, v), 1000.0, symmetry=3)
    lines = path.read_text().splitlines()
    mc = int(lines[3])
    assert mc == 36
    first = 26 + 6 + 10 + mc + v.size  # index of the first intensity
    np.testing.assert_allclose(float(lines[first + 1]), f(270.0, v[1]) * 1000.0 / 1000.0, rtol=1e-12)
    # last stored plane is C90
    np.testing.assert_allclose(float(lines[first + (mc // 2) * v.size + 1]), f(90.0, v[1]), rtol=1e-12)
    assert len(lines) == first + (mc // 2 + 1) * v.size


def test_ldt_and_ies_of_one_table_agree(tmp_path):
    c = np.arange(0.0, 180.001, 10.0)
    table = table_of(f_bi0, c, V_SPHERE)
    write_ies(tmp_path / "a.ies", c, V_SPHERE, table, 1234.0)
    write_ldt(tmp_path / "a.ldt", c, V_SPHERE, table, 1234.0, symmetry=2)
    a, b = load_photometry(tmp_path / "a.ies"), load_photometry(tmp_path / "a.ldt")
    np.testing.assert_allclose(a.candela, b.candela, rtol=1e-12)
    np.testing.assert_array_equal(a.horizontal_deg, b.horizontal_deg)


def _ldt_text(lor="80", conversion="1", sets=((2, 1000.0), (1, 3000.0))):
    """A rotationally symmetric EULUMDAT file (Isym 1, Mc 1, gamma 0, 45, 90) with given lamp sets."""
    isym, mc, ng, c, g, values = 1, 1, 3, (0,), (0, 45, 90), (100, 80, 20)
    out = ["company", "1", str(isym), str(mc), "0", str(ng), "45", "rep", "lum", "num", "f.ldt", "date"]
    out += ["600", "600", "80", "560", "560", "0", "0", "0", "0"]
    out += ["100", lor, conversion, "0", str(len(sets))]
    for n, flux in sets:
        out += [str(n), "lamp", repr(flux), "4000K", "1B", "30"]
    out += ["0.5"] * 10
    out += [str(x) for x in (*c, *g, *values)]
    return "\n".join(out) + "\n"


def test_ldt_units_lamp_sets_lor_and_conversion_factor(tmp_path):
    path = tmp_path / "sets.ldt"
    path.write_text(_ldt_text())
    p = read_ldt(path)
    # cd/klm x (1000 + 3000 lm) / 1000 (sum of the sets' total flux)
    np.testing.assert_allclose(p.candela[0], [400, 320, 80], rtol=1e-12)
    assert p.lumens == pytest.approx(4000 * 0.8)
    path.write_text(_ldt_text(conversion="1.5", lor="80,0"))  # decimal comma accepted
    p = read_ldt(path)
    np.testing.assert_allclose(p.candela[0], [600, 480, 120], rtol=1e-12)
    assert p.lumens == pytest.approx(3200.0)


# --------------------------------------------------------------------------------------
# Photometry object
# --------------------------------------------------------------------------------------


def test_intensity_dir_matches_intensity_and_is_periodic(tmp_path):
    c, f = LDT_CASES[0]
    write_ldt(tmp_path / "x.ldt", c, V_SPHERE, table_of(f, c, V_SPHERE), 1000.0)
    p = read_ldt(tmp_path / "x.ldt")
    rng = np.random.default_rng(20)
    g = rng.uniform(0, math.pi, 500)
    cc = rng.uniform(0, 2 * math.pi, 500)
    d = c_dirs(np.degrees(cc), np.degrees(g)) * rng.uniform(0.5, 2.0, (500, 1))  # not unit length
    np.testing.assert_allclose(p.intensity_dir(d), p.intensity(g, cc), rtol=1e-9)
    np.testing.assert_allclose(p.intensity(g, cc + 4 * math.pi), p.intensity(g, cc), rtol=1e-9)
    # nadir, C0 axis, C90 axis
    np.testing.assert_allclose(
        p.intensity_dir(np.array([[0, 0, -1], [1, 0, 0], [0, 1, 0]])),
        [f(0, 0), f(0, 90), f(90, 90)],
        rtol=1e-9,
    )
    assert np.shape(p.intensity(0.3, 0.2)) == ()


def test_photometry_is_immutable_and_validated():
    p = Photometry(np.array([0.0, 90.0]), np.array([0.0, 360.0]), np.ones((2, 2)), 10.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.lumens = 3.0
    with pytest.raises(ValueError):
        p.candela[0, 0] = 5.0
    with pytest.raises(ValueError):
        Photometry(np.array([0.0, 90.0]), np.array([0.0, 180.0]), np.ones((2, 2)), 10.0)  # C not to 360
    with pytest.raises(ValueError):
        Photometry(np.array([90.0, 0.0]), np.array([0.0, 360.0]), np.ones((2, 2)), 10.0)  # not ascending
    with pytest.raises(ValueError):
        Photometry(np.array([0.0, 90.0]), np.array([0.0, 360.0]), np.ones((3, 2)), 10.0)  # shape


def test_load_photometry_dispatch_is_case_insensitive(tmp_path):
    shutil.copy(DATA / "cosine.ies", tmp_path / "COSINE.IES")
    shutil.copy(DATA / "sample.ldt", tmp_path / "Sample.Ldt")
    assert load_photometry(tmp_path / "COSINE.IES").lumens == 1000.0
    assert load_photometry(tmp_path / "Sample.Ldt").lumens == pytest.approx(4160.0)
    bad = tmp_path / "lamp.txt"
    bad.write_text("x")
    with pytest.raises(InputError, match="lamp.txt"):
        load_photometry(bad)
    with pytest.raises(InputError, match="not found"):
        load_photometry(tmp_path / "missing.ies")


# --------------------------------------------------------------------------------------
# malformed files: file name and line number in the one-line message
# --------------------------------------------------------------------------------------

IES_BASE = [
    "IESNA:LM-63-2002",  # 1
    "[TEST] malformed",  # 2
    "[MANUFAC] radiosity",  # 3
    "TILT=NONE",  # 4
    "1 1000 1 3 2 1 2 0 0 0",  # 5
    "1 1 0",  # 6
    "0 45 90",  # 7
    "0 90",  # 8
    "100 80 20",  # 9
    "100 70 10",  # 10
]


def _edit(lines, n, new):
    out = list(lines)
    if new is None:
        del out[n - 1]
    else:
        out[n - 1] = new
    return out


IES_BAD = {
    "missing_tilt": (_edit(IES_BASE, 4, None), 9, "TILT"),
    "empty_tilt": (_edit(IES_BASE, 4, "TILT="), 4, "TILT"),
    "non_numeric": (_edit(IES_BASE, 9, "100 eighty 20"), 9, "'eighty' is not a number"),
    "too_few_values": (_edit(IES_BASE, 10, "100 70"), 10, "file ends after 5 of 6 candela values"),
    "too_many_values": (_edit(IES_BASE, 10, "100 70 10 5"), 10, "after the candela table"),
    "vertical_not_ascending": (_edit(IES_BASE, 7, "0 90 45"), 7, "vertical angles must increase"),
    "horizontal_not_ascending": (_edit(IES_BASE, 8, "90 0"), 8, "horizontal angles must increase"),
    "negative_candela": (_edit(IES_BASE, 10, "100 -70 10"), 10, "must not be negative"),
    "zero_vertical_count": (_edit(IES_BASE, 5, "1 1000 1 0 2 1 2 0 0 0"), 5, "number of vertical angles"),
    "zero_horizontal_count": (_edit(IES_BASE, 5, "1 1000 1 3 0 1 2 0 0 0"), 5, "number of horizontal angles"),
    "zero_lamps": (_edit(IES_BASE, 5, "0 1000 1 3 2 1 2 0 0 0"), 5, "number of lamps"),
    "fractional_count": (_edit(IES_BASE, 5, "1 1000 1 3.5 2 1 2 0 0 0"), 5, "whole number"),
    "type_a": (_edit(IES_BASE, 5, "1 1000 1 3 2 3 2 0 0 0"), 5, "type A"),
    "bad_type": (_edit(IES_BASE, 5, "1 1000 1 3 2 4 2 0 0 0"), 5, "photometric type"),
    "zero_multiplier": (_edit(IES_BASE, 5, "1 1000 0 3 2 1 2 0 0 0"), 5, "multiplier"),
    "bad_horizontal_range": (_edit(IES_BASE, 8, "0 45"), 8, "horizontal angles run 0..45"),
    "vertical_out_of_range": (_edit(IES_BASE, 7, "0 90 190"), 7, "must lie in 0..180"),
    "wrapped_header": (
        IES_BASE[:4] + ["1 1000 1", "3 -2 1 2 0 0 0"] + IES_BASE[5:],
        6,
        "number of horizontal angles",
    ),
    "bad_version_line": (_edit(IES_BASE, 1, "IESNA:LM-63-XYZ"), 1, "format line"),
    "negative_tilt_factor": (
        IES_BASE[:3] + ["TILT=INCLUDE", "1", "2", "0 90", "1 -0.5"] + IES_BASE[4:],
        8,
        "tilt factors",
    ),
    "missing_tilt_file": (_edit(IES_BASE, 4, "TILT=nowhere.tlt"), 4, "nowhere.tlt"),
    "empty_file": ([""], 1, "empty"),
}


def test_ies_base_file_is_valid(tmp_path):
    path = tmp_path / "base.ies"
    path.write_text("\n".join(IES_BASE))
    p = read_ies(path)
    assert p.candela.shape == (5, 3)  # quadrant 0, 90 -> 0, 90, 180, 270, 360


@pytest.mark.parametrize("case", sorted(IES_BAD))
def test_ies_malformed(tmp_path, case):
    lines, line_no, words = IES_BAD[case]
    path = tmp_path / f"bad_{case}.ies"
    path.write_text("\r\n".join(lines))
    with pytest.raises(InputError) as info:
        read_ies(path)
    message = str(info.value)
    assert path.name in message
    assert f"line {line_no}:" in message
    assert words in message
    assert "\n" not in message


# LDT base: Isym 4, Mc = 12 (30 deg), Ng = 4 (0..90): lines 1-26 header, 27-32 lamp set,
# 33-42 direct ratios, 43-54 C angles, 55-58 gamma angles, 59-74 intensities (4 planes x 4)
def _ldt_base(tmp_path) -> list[str]:
    c = np.arange(0.0, 90.001, 30.0)
    g = np.arange(0.0, 90.001, 30.0)
    path = tmp_path / "base.ldt"
    write_ldt(path, c, g, table_of(f_down, c, g) + 1.0, 1000.0, symmetry=4)
    lines = path.read_text().splitlines()
    assert len(lines) == 74
    return lines


LDT_BAD = {
    "isym_out_of_range": (3, "7", "Isym must be 0..4"),
    "mc_not_a_number": (4, "abc", "'abc' is not a number"),
    "mc_not_multiple_of_4": (4, "10", "multiple of 4"),
    "ng_zero": (6, "0", "must be positive"),
    "lor_not_a_number": (23, "eighty", "not a number"),
    "no_lamp_sets": (26, "0", "lamp sets"),
    "c_angles_not_ascending": (45, "20", "C angles must increase"),
    "c_angle_not_symmetric": (46, "95", "must be 90"),
    "gamma_out_of_range": (58, "190", "must lie in 0..180"),
    "intensity_not_a_number": (65, "x", "'x' is not a number"),
    "negative_intensity": (60, "-5", "must not be negative"),
}


def test_ldt_base_file_is_valid(tmp_path):
    path = tmp_path / "ok.ldt"
    path.write_text("\n".join(_ldt_base(tmp_path)))
    assert read_ldt(path).candela.shape == (13, 4)


@pytest.mark.parametrize("case", sorted(LDT_BAD))
def test_ldt_malformed(tmp_path, case):
    line_no, new, words = LDT_BAD[case]
    lines = _ldt_base(tmp_path)
    lines[line_no - 1] = new
    path = tmp_path / f"bad_{case}.ldt"
    path.write_text("\r\n".join(lines) + "\r\n")
    with pytest.raises(InputError) as info:
        read_ldt(path)
    message = str(info.value)
    assert path.name in message and f"line {line_no}:" in message and words in message


def test_ldt_truncated_and_too_long(tmp_path):
    lines = _ldt_base(tmp_path)
    path = tmp_path / "short.ldt"
    path.write_text("\n".join(lines[:-3]) + "\n")
    with pytest.raises(InputError, match=r"short\.ldt: line 71: file ends after 13 of 16 intensities"):
        read_ldt(path)
    path.write_text("\n".join(lines[:20]) + "\n")
    with pytest.raises(InputError, match=r"short\.ldt: line 20: file ends before line 21"):
        read_ldt(path)
    path = tmp_path / "long.ldt"
    path.write_text("\n".join(lines + ["5"]) + "\n")
    with pytest.raises(InputError, match=r"long\.ldt: line 75: 1 values after the intensities"):
        read_ldt(path)
