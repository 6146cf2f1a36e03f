"""Spectral light and melanopic EDI (CIE S 026:2018): the laws against the CIE S 026 toolbox's
published figures and independent toolboxes, the spectra readers, and the spectral solve
against closed forms (a flat room: EDI = E_v x DER of the source at every point; a furnace of
coloured surfaces: B(lambda) = M(lambda) / (1 - rho(lambda)) at every point)."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from raytrace.optics import spectral as optics
from radiosity.scene import spectra


def test_melanopic_elr_of_d65_is_the_standards_value():
    """CIE S 026 Table 2: K_mel,v of D65 = 1.3262 mW/lm (from the toolbox's s_mel table and the
    CIE 1924 V(lambda), 1 nm sums)."""
    assert optics.MEL_ELR_D65 * 1000 == pytest.approx(1.3262, abs=5e-5)


@pytest.mark.parametrize("name, reference", [
    # melanopic EDI of 100 lx of each illuminant, 380..780 nm at 1 nm (F. Rudawski's Lighting
    # Toolbox, ciemedi/cieedq examples: A 49.581 lx, D55 90.402 lx, FL12 40.420 lx)
    ("cie:A", 0.49581), ("daylight:5503", 0.90402), ("cie:FL12", 0.40420)])
def test_melanopic_der_against_an_independent_toolbox(name, reference):
    assert optics.melanopic_der(spectra.named_spectrum(name)) == pytest.approx(reference, rel=1e-3)


def test_cie_daylight_at_6504_k_is_d65():
    """CIE 015: D65 is the daylight formula at 6504 K; our formula against the tabulated D65
    at its 5 nm rows (within 0.1 %)."""
    d = spectra.cie_daylight(6504.0)
    rows = optics.WAVELENGTHS % 5 == 0
    assert np.max(np.abs(d[rows] / optics.D65[rows] - 1)) < 1e-3


def test_illuminant_a_is_plancks_law_at_2856_k():
    """CIE A is a Planckian radiator of about 2856 K (c2 = 1.4388e-2): its defining form (2848 K
    at the old c2 = 1.435e-2) agrees with Planck's law at 2856 K within 0.1 % over 380..780 nm."""
    a = spectra.cie_a()
    b = spectra.planck(2856.0, c2=1.4388e-2) * 100
    assert np.max(np.abs(a / b - 1)) < 1e-3


def test_rgb_upsampling_round_trips_and_stays_physical():
    for rgb in ([0.7, 0.3, 0.1], [0.1, 0.5, 0.8], [0.05, 0.05, 0.9], [0.8, 0.8, 0.2]):
        rho = optics.upsample_reflectance(rgb)
        assert np.all(rho > 0) and np.all(rho < 1)
        assert np.max(np.abs(np.diff(rho, 2))) < 1e-3  # smooth: no steps at 1 nm
        assert optics.reflectance_rgb(rho) == pytest.approx(rgb, abs=2e-3)
    flat = optics.upsample_reflectance([0.4, 0.4, 0.4])
    assert np.all(flat == 0.4)


def test_band_weights_partition_luminous_and_melanopic_values():
    """The channels of one lux of a light: its luminous shares sum to 1 and its melanopic EDI
    per lux (the melanopic channels) sums to its DER, for any band count."""
    spd = spectra.named_spectrum("cie:FL2")
    for n in (1, 3, 9, 40):
        w = optics.band_weights(spd, n)
        assert w[:n].sum() == pytest.approx(1.0, rel=1e-12)
        assert w[n:].sum() == pytest.approx(float(optics.melanopic_der(spd)), rel=1e-12)


def _csv(path, rows):
    path.write_text("nm,value\n" + "".join(f"{a},{b}\n" for a, b in rows))
    return path


def test_spectrum_csv_reader(tmp_path):
    p = _csv(tmp_path / "led.csv", [(400, 0.0), (450, 1.0), (500, 0.2), (600, 0.6), (700, 0.0)])
    spd = spectra.read_csv(p, reflectance=False)
    assert spd[optics.WAVELENGTHS == 450][0] == pytest.approx(1.0)
    assert spd[optics.WAVELENGTHS == 475][0] == pytest.approx(0.6)  # linear between rows
    assert spd[0] == 0.0 and spd[-1] == 0.0  # zero outside
    rho = spectra.read_csv(_csv(tmp_path / "r.csv", [(450, 0.2), (650, 0.6)]), reflectance=True)
    assert rho[0] == pytest.approx(0.2) and rho[-1] == pytest.approx(0.6)  # held at the ends
    with pytest.raises(spectra.SpectrumError, match="negative"):
        spectra.read_csv(_csv(tmp_path / "n.csv", [(400, 1.0), (500, -0.1)]), reflectance=False)
    with pytest.raises(spectra.SpectrumError, match="no visible range"):
        spectra.read_csv(_csv(tmp_path / "ir.csv", [(900, 1.0), (1000, 1.0)]), reflectance=False)
    with pytest.raises(spectra.SpectrumError, match="no power in the visible"):
        spectra.read_csv(_csv(tmp_path / "z.csv", [(400, 0.0), (700, 0.0)]), reflectance=False)


# ---------------------------------------------------------------------------------------------
# The spectral solve

ROOM = """
[materials.wall]
reflectance = {rho}
{spectrum}
[[surfaces]]
box = {{ min = [0, 0, 0], max = [4, 3, 2.8] }}
material = "wall"
{light}
[[grids]]
name = "wp"
height = 0.8
spacing = 0.5
[[grids]]
name = "eye"
kind = "vertical"
facing = [1, 0, 0]
spacing = 1.0
[solve]
preset = "draft"
tolerance = 1e-7
spectral_bands = {bands}
"""
BULB = """
[[luminaires]]
name = "bulb"
position = [2, 1.5, 2.5]
intensity = 500
spectrum = "{spd}"
"""


def _rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("spd, toolbox", [("cie:A", 0.49581), ("cie:D65", 1.0), ("cie:FL11", None),
                                          ("blackbody:6500", None)])
def test_flat_room_melanopic_edi_is_illuminance_times_the_sources_der(write_scene, tmp_path, spd, toolbox):
    """Grey (spectrally flat) surfaces: reflections keep the spectrum's shape, so at every point
    melanopic EDI = E_v x DER(source) and the spectral solve's luminous value is the RGB one;
    three bands suffice (each band's melanopic and luminous values travel alike). Where the CIE
    S 026 toolbox gives the source's DER (A: 49.581 lx of EDI per 100 lx; D65: 1 by definition)
    every CSV row's melanopic_der is it (rel 2e-4; measured A 0.495746, D65 1.000000)."""
    from conftest import run_cli

    scene = write_scene(ROOM.format(rho=0.6, spectrum="", bands=3, light=BULB.format(spd=spd)))
    out = tmp_path / "out"
    proc = run_cli("analyze", scene, "-o", out)
    assert proc.returncode == 0, proc.stderr
    der = float(optics.melanopic_der(spectra.named_spectrum(spd)))
    for grid in ("wp", "eye"):
        rows = _rows(out / "grids" / f"{grid}.csv")
        e = np.array([float(r["illuminance"]) for r in rows])
        edi = np.array([float(r["melanopic_edi"]) for r in rows])
        assert np.all(e > 0)
        assert np.max(np.abs(edi / (e * der) - 1)) < 1e-4
        assert np.max(np.abs(np.array([float(r["melanopic_der"]) for r in rows]) / der - 1)) < 1e-4
        if toolbox is not None:
            np.testing.assert_allclose([float(r["melanopic_der"]) for r in rows], toolbox, rtol=2e-4)
    import json

    mel = json.loads((out / "report.json").read_text())["melanopic"]
    assert mel["wp"]["DER_avg"] == pytest.approx(der, rel=1e-4)


STEP = [(380, 0.75), (513.33, 0.75), (513.34, 0.2), (646.66, 0.2), (646.67, 0.4), (780, 0.4)]


def _step_rho():
    lam = optics.WAVELENGTHS
    return np.where(lam < 513.335, 0.75, np.where(lam < 646.665, 0.2, 0.4))


def test_coloured_furnace_against_its_closed_form(write_scene, tmp_path):
    """A closed room whose every surface emits white (D65) light, M = 100 lm/m2, and reflects a
    coloured spectrum rho(lambda) (a step on the three bands' edges, blue-heavy): at every
    wavelength B = H = M / (1 - rho) everywhere, the reflected part M rho / (1 - rho). Per
    element the spectral solve's E_v = sum K_m V B and EDI = sum s_mel B / K_mel,v(D65) (1 nm
    sums); at every sensor point the reflected part is the same and the emitters' straight light
    (the CSV's ``direct``, D65) adds its own lux as EDI. The coloured walls shift the DER from
    D65's 1 to the closed form's value."""
    from conftest import run_cli
    from radiosity.results.solution import Solution

    refl = _csv(tmp_path / "rho.csv", STEP)
    text = ROOM.format(rho=0.5, spectrum=f'spectrum = "{refl.name}"\nemittance = 100', bands=3, light="")
    scene = write_scene(text)
    out = tmp_path / "out"
    proc = run_cli("analyze", scene, "-o", out)
    assert proc.returncode == 0, proc.stderr
    rho = _step_rho()
    M = optics.D65 * 100.0 / float(optics.luminous(optics.D65))  # 100 lm/m2 of D65
    B = M / (1 - rho)
    e_v, edi = float(optics.luminous(B)), float(optics.melanopic(B)) / optics.MEL_ELR_D65
    assert edi / e_v > 1.2  # the blue step raises the DER above D65's
    sol = Solution.load(out)
    lum, mel = optics.channel_totals(sol.spectral.irradiance[~sol.hidden], 3)
    assert np.max(np.abs(lum / e_v - 1)) < 2e-3 and np.max(np.abs(mel / edi - 1)) < 2e-3
    R = M * rho / (1 - rho)  # the reflected light, W/m2/nm
    r_v, r_mel = float(optics.luminous(R)), float(optics.melanopic(R)) / optics.MEL_ELR_D65
    for grid in ("wp", "eye"):
        rows = _rows(out / "grids" / f"{grid}.csv")
        direct = np.array([float(r["direct"]) for r in rows])
        got_edi = np.array([float(r["melanopic_edi"]) for r in rows])
        got_der = np.array([float(r["melanopic_der"]) for r in rows])
        assert np.max(np.abs(got_edi / (direct + r_mel) - 1)) < 2e-3
        assert np.max(np.abs(got_der / ((direct + r_mel) / (direct + r_v)) - 1)) < 2e-3


def test_coloured_room_mean_irradiance_per_band_count(write_scene, tmp_path):
    """A closed room lit by a point source, its walls of a smooth coloured reflectance: all the
    light is absorbed, so the area-weighted mean irradiance is Phi(lambda) / (A (1 - rho)) at
    every wavelength. The spectral solve's mean luminous and melanopic irradiance against that
    closed form (1 nm sums): the band count sets the error of this strongly coloured wall
    (rho 0.15 .. 0.85 within 50 nm): 16 bands (the default) within 2.5 %, 40 within 0.5 %."""
    from radiosity.pipeline import scene_settings, solve_scene
    from radiosity.scene.load import load_scene

    lam = optics.WAVELENGTHS
    smooth = 0.15 + 0.7 * np.exp(-0.5 * ((lam - 470) / 45) ** 2)
    refl = tmp_path / "blue.csv"
    refl.write_text("nm,rho\n" + "".join(f"{a:g},{b:.6f}\n" for a, b in zip(lam, smooth)))
    spd = spectra.named_spectrum("cie:A")
    errors = {}
    for bands in (16, 40):
        scene = load_scene(write_scene(ROOM.format(rho=0.5, spectrum=f'spectrum = "{refl.name}"', bands=bands,
                                                   light=BULB.format(spd="cie:A"))))
        sol = solve_scene(scene, scene_settings(scene))
        area = sol.area * ~sol.hidden
        lum, mel = optics.channel_totals(sol.spectral.irradiance, bands)
        flux = 4 * np.pi * 500.0  # lm of the isotropic 500 cd bulb
        phi = spd * flux / float(optics.luminous(spd))  # W/nm
        A = float(area.sum())
        e_v = float(optics.luminous(phi / (1 - smooth))) / A
        e_mel = float(optics.melanopic(phi / (1 - smooth))) / optics.MEL_ELR_D65 / A
        errors[bands] = (float((lum * area).sum() / A / e_v - 1), float((mel * area).sum() / A / e_mel - 1))
    assert abs(errors[40][0]) < 5e-3 and abs(errors[40][1]) < 5e-3, errors
    assert abs(errors[16][0]) < 2.5e-2 and abs(errors[16][1]) < 2.5e-2, errors
