"""UGR by CIE 190's tabular method (radiosity.results.ugr_table): every entry of the standard UGR
table against eulumdat-ugr (an independent implementation of CIE 190's geometry, background
luminance and CIE 117's position index table), the parts of the background luminance against
closed forms, and the room's tabular UGR in an analyze against the table's entry for that room."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from conftest import run_cli
from radiosity.results import ugr_table as U
from radiosity.scene.photometry import read_ldt
from tests.photometry_files import write_ldt

GAMMA = np.arange(0, 181, 5.0)


def _ldt(path, c, candela, area_mm, symmetry):
    """An EULUMDAT file of the table (cd) with its luminous area (lines 16-21, mm) whose lamp
    flux is the table's own flux (LOR 100 %: a consistent file, as eulumdat-ugr assumes)."""
    def write(lumens):
        write_ldt(path, c, GAMMA, candela, lumens, symmetry=symmetry)
        lines = path.read_bytes().decode().split("\r\n")
        lines[15:21] = [repr(float(x)) for x in area_mm]
        path.write_text("\r\n".join(lines), newline="")

    write(1000.0)
    write(read_ldt(path).flux())
    return read_ldt(path)


def _luminaires(tmp_path):
    """Three luminaires: rotationally symmetric on a flat square; a distribution varying with C
    (symmetric about C0-C180 and C90-C270) on a box with sides, and on a flat 1.2 x 0.3 m
    rectangle; the luminous shapes those whose projected area both tools read alike."""
    cg = np.cos(np.radians(GAMMA)).clip(0)
    sg = np.sin(np.radians(GAMMA))
    c4 = np.arange(0, 91, 15.0)
    varying = [(250 * cg ** (1 + 2 * math.sin(math.radians(c)) ** 2) + 80 * sg * cg * (1 + math.cos(math.radians(c))))
               * (GAMMA <= 90) + 20 * (GAMMA > 90) * sg for c in c4]
    return {
        "rotational": _ldt(tmp_path / "rot.ldt", [0], [300 * cg ** 1.5 + 60 * np.sin(np.radians(2 * GAMMA)).clip(0)
                                                       * (GAMMA <= 90)], [600, 600, 0, 0, 0, 0], 1),
        "box": _ldt(tmp_path / "box.ldt", c4, varying, [600, 600, 50, 50, 50, 50], 4),
        "flat": _ldt(tmp_path / "flat.ldt", c4, varying, [1200, 300, 0, 0, 0, 0], 4),
    }


@pytest.mark.parametrize("spacing", [0.25, 1.0])
def test_standard_table_against_eulumdat_ugr(tmp_path, spacing):
    """All 190 entries (19 rooms x 5 reflectance combinations x crosswise / endwise) of three
    luminaires' UGR tables within 0.15 UGR of eulumdat-ugr's, at spacing 0.25 H (CIE 117's
    catalogue tables) and 1 H (CIE 190's standard condition). Measured worst: 0.074 at 0.25 H,
    0.080 at 1 H (ours higher by 0.02-0.03 on average: the zonal fluxes, ours integrated from the
    photometry, eulumdat-ugr's from 10 deg zones' midpoints scaled to the file's LOR)."""
    ugr_pkg = pytest.importorskip("eulumdat_ugr")
    from pyldt import LdtReader

    worst = 0.0
    for name, phot in _luminaires(tmp_path).items():
        ref = ugr_pkg.UgrCalculator.compute(LdtReader.read(phot.source), _shr=spacing).values
        mine = U.standard_table(U.standard_luminaire(phot, phot.luminous), spacing_to_height=spacing)
        got = np.concatenate([mine["crosswise"], mine["endwise"]], axis=1)
        assert np.all(np.isfinite(got)) and np.all(np.isfinite(ref)), name
        worst = max(worst, float(np.max(np.abs(got - ref))))
        np.testing.assert_allclose(got, ref, atol=0.15, err_msg=name)
    assert worst > 0  # two implementations, not one


def test_transfer_factors_against_cie190_table5():
    """The walls' indirect flux per lumen on the floor, walls and ceiling cavities (our three
    surface enclosure, Howell's box form factors) against CIE 190's Table 5 as eulumdat-ugr
    transcribes it: 281 of its 285 numbers to their three printed digits (5e-4), all within
    1.5e-3 (measured worst 1.3e-3; the printed table itself gives the 2H x 4H and 4H x 2H rooms,
    one box, 0.365 and 0.364 at 50/50/20)."""
    pytest.importorskip("eulumdat_ugr")
    from eulumdat_ugr.background import REFLECTANCES, _FT, _ROOM_CONFIGS

    diffs = []
    for label in REFLECTANCES:
        refl = tuple(float(x) / 100 for x in label.split("/"))
        for (x, y), want in zip(_ROOM_CONFIGS, _FT[label]):
            got = U.transfer_factors(x, y, refl)
            np.testing.assert_allclose(got, want, atol=1.5e-3, err_msg=f"{label} room {x} x {y}")
            diffs += list(np.abs(np.subtract(got, want)))
    assert len(diffs) == 285 and sum(d <= 5e-4 for d in diffs) >= 281
    assert [tuple(map(int, r)) for r in U.STANDARD_ROOMS] == [tuple(map(int, r)) for r in _ROOM_CONFIGS]


def _exact_direct_flux(intensity, x_h, y_h, m=240):
    """The flux per luminaire of an array (spacing H, filling a room X x Y, H = 1) landing on the
    floor cavity, integrated over the floor: sum I(gamma) cos(gamma) / d^2 dA / N."""
    nx, ny = round(x_h / 2) * 2, round(y_h)
    lx = (np.arange(nx) + 0.5) - x_h / 2
    ly = np.arange(ny) + 0.5
    fx = (np.arange(m) + 0.5) / m * x_h - x_h / 2
    fy = (np.arange(m) + 0.5) / m * y_h
    FX, FY = np.meshgrid(fx, fy)
    total = 0.0
    for a in lx:
        for b in ly:
            d2 = (FX - a) ** 2 + (FY - b) ** 2 + 1.0
            c = 1.0 / np.sqrt(d2)
            total += float(np.sum(intensity(np.arccos(c)) * c / d2)) * x_h * y_h / m / m
    return total / (nx * ny)


@pytest.mark.parametrize("power", [1, 2])
def test_direct_coefficients_against_the_exact_direct_ratio(power):
    """CIE 190's F_GL coefficients give the direct flux on the floor cavity from four cumulative
    zonal fluxes; for a cos^n distribution and the array they were fitted to (spacing H), the
    exact share (integrated over the floor) in every standard room within 1.5 % (measured
    0.8 % for cos, 1.0 % for cos^2): a check of the transcribed coefficients."""
    def intensity(g):
        return np.where(g < math.pi / 2, np.cos(g) ** power, 0.0)

    def in_room(d):
        return intensity(np.arccos(np.clip(-d[:, 2], -1, 1)))

    zonal, up = U.zonal_fluxes(in_room)
    # the cumulative fluxes in closed form: 2 pi (1 - cos^(n+1) g) / (n + 1)
    edges = np.radians(U.ZONE_EDGES)
    np.testing.assert_allclose(zonal, 2 * math.pi * (1 - np.cos(edges) ** (power + 1)) / (power + 1), rtol=1e-5)
    assert up == 0
    for x, y in U.STANDARD_ROOMS:
        share = float(U.direct_coefficients(U.room_index(x, y)) @ zonal) / zonal[3]
        assert share == pytest.approx(_exact_direct_flux(intensity, x, y) / zonal[3], rel=0.015), (x, y)


def test_room_interpolation_and_reflectance_choice():
    """The room's value between the table's rooms: linear in Y within an X row, then in X;
    clamped at the table's edges; the nearest reflectance combination (a tie: the lower)."""
    values = np.array([10.0 * x + y for x, y in U.STANDARD_ROOMS])  # linear in both
    assert U.interpolate_room(values, 3.0, 5.0) == pytest.approx(35.0)
    assert U.interpolate_room(values, 10.0, 7.0) == pytest.approx(107.0)
    assert U.interpolate_room(values, 1.0, 1.0) == pytest.approx(22.0)  # clamped to 2H x 2H
    assert U.interpolate_room(values, 12.0, 2.0) == pytest.approx(124.0)  # the 12H row starts at 4H
    assert U.REFLECTANCES[U.nearest_reflectances([0.8, 0.6, 0.3])] == (0.7, 0.5, 0.2)
    assert U.REFLECTANCES[U.nearest_reflectances([0.6, 0.4, 0.2])] == (0.5, 0.3, 0.2)  # a tie of four
    assert U.REFLECTANCES[U.nearest_reflectances([0.2, 0.2, 0.1])] == (0.3, 0.3, 0.2)


def _room(ldt: str, ugr_l: float, dimming: float, view: bool) -> str:
    sides = {
        "floor": ([[0, 0, 0], [8, 0, 0], [8, 4, 0], [0, 4, 0]], "floor"),
        "ceiling": ([[0, 0, 3.25], [0, 4, 3.25], [8, 4, 3.25], [8, 0, 3.25]], "ceiling"),
        "south": ([[0, 0, 0], [0, 0, 3.25], [8, 0, 3.25], [8, 0, 0]], "wall"),
        "north": ([[8, 4, 0], [8, 4, 3.25], [0, 4, 3.25], [0, 4, 0]], "wall"),
        "west": ([[0, 4, 0], [0, 4, 3.25], [0, 0, 3.25], [0, 0, 0]], "wall"),
        "east": ([[8, 0, 0], [8, 0, 3.25], [8, 4, 3.25], [8, 4, 0]], "wall"),
    }
    text = """
[materials.floor]
reflectance = 0.2
[materials.wall]
reflectance = 0.5
[materials.ceiling]
reflectance = 0.7
"""
    for name, (poly, mat) in sides.items():
        text += f'[[surfaces]]\nname = "{name}"\npolygon = {poly}\nmaterial = "{mat}"\n'
    for k, (x, y) in enumerate([(2, 1), (6, 1), (2, 3), (6, 3)]):
        text += (f'[[luminaires]]\nname = "l{k}"\nphotometry = "{ldt}"\nposition = [{x}, {y}, 3.2]\n'
                 f"dimming = {dimming}\n")
    text += f"""
[[task_areas]]
name = "desk"
origin = [3, 1.5, 0.75]
u = [1.6, 0, 0]
v = [0, 0.8, 0]
requirements = {{ UGR_L = {ugr_l}, E_m_wall = 1, E_m_ceiling = 1 }}
[[task_areas]]
name = "store"
origin = [0.5, 0.5, 0.75]
u = [1, 0, 0]
v = [0, 1, 0]
requirements = {{ UGR_L = 40 }}
[solve]
preset = "draft"
"""
    if view:
        text += '[[views]]\nname = "seat"\neye = [0.3, 2.0, 1.2]\nlook_at = [7.5, 2.0, 1.2]\n'
    return text


def test_a_room_whose_tabular_ugr_exceeds_ugr_l_fails(write_scene, tmp_path):
    """An 8 x 4 m room, its luminaires H = 2 m above the 1.2 m eye, reflectances 0.7 / 0.5 / 0.2
    (a table combination), dimmed to 0.8: its tabular UGR is eulumdat-ugr's table entry for a
    4H x 2H room viewed crosswise (the sight line along C0, the luminaires' x) and a 2H x 4H room
    viewed endwise, the worse of them, plus 8 log10(0.8) (to 0.15); the desk asking UGR_L below
    it fails naming UGR_L with the method "CIE 190 tabular", the store asking 40 passes; the
    view's CIE 117 UGR is kept beside it; the report's table shows the method."""
    ugr_pkg = pytest.importorskip("eulumdat_ugr")
    from pyldt import LdtReader

    phot = _luminaires(tmp_path)["box"]
    ref = ugr_pkg.UgrCalculator.compute(LdtReader.read(phot.source)).values
    rooms = [tuple(map(int, r)) for r in U.STANDARD_ROOMS]
    want = max(ref[rooms.index((2, 4)), 0], ref[rooms.index((4, 2)), 5]) + 8 * math.log10(0.8)
    out = tmp_path / "out"
    scene = write_scene(_room(phot.source, round(want - 1.0, 1), 0.8, True))
    proc = run_cli("analyze", scene, "-o", out, "--rays", "64")
    assert proc.returncode == 0, proc.stderr
    report = json.loads((out / "report.json").read_text())
    desk = next(r for r in report["compliance"]["desk"] if r["quantity"] == "UGR_L")
    assert desk["method"] == "CIE 190 tabular" and desk["area"] == "task"
    assert desk["value"] == pytest.approx(want, abs=0.15) and desk["pass"] is False
    assert desk["required"] == pytest.approx(round(want - 1.0, 1))
    assert [r["quantity"] for r in report["compliance"]["desk"] if not r["pass"]] == ["UGR_L"]
    store = next(r for r in report["compliance"]["store"] if r["quantity"] == "UGR_L")
    assert store["pass"] is True and store["value"] == desk["value"]
    assert "seat" in desk["views"] and "CIE 117" in desk["note"]
    tab = report["ugr_tabular"]
    assert tab["table_reflectances"] == {"ceiling": 0.7, "walls": 0.5, "floor": 0.2}
    t = tab["types"][0]
    assert t["H"] == pytest.approx(2.0) and t["flux_correction"] == pytest.approx(8 * math.log10(0.8))
    assert t["sight_lines"]["C0"]["X_H"] == pytest.approx(2.0) and t["sight_lines"]["C0"]["Y_H"] == pytest.approx(4.0)
    table = np.array(tab["tables"][t["type"]]["crosswise"])
    np.testing.assert_allclose(table, ref[:, :5], atol=0.15)
    html = tmp_path / "r.html"
    assert run_cli("report", out, "-o", html).returncode == 0
    text = html.read_text()
    assert "CIE 190 tabular" in text and "UGR table" in text


def test_uplights_send_no_glare_to_the_table_observer(write_scene, tmp_path):
    """The same room lit by the rotational luminaire aimed at the ceiling (nothing below its
    horizontal reaches the eye): no sight line has a luminaire in the sum (null in report.json,
    which holds no NaN), the room's tabular UGR is none and UGR_L passes, saying why; the type's
    standard table stays its photometry's (aimed down, as the table assumes)."""
    phot = _luminaires(tmp_path)["rotational"]
    text = _room(phot.source, 19, 1.0, False).replace("dimming = 1.0\n", "dimming = 1.0\naim = [0, 0, 1]\n")
    out = tmp_path / "out"
    proc = run_cli("analyze", write_scene(text), "-o", out, "--rays", "64")
    assert proc.returncode == 0, proc.stderr

    def no_constants(name):
        raise AssertionError(f"report.json holds {name}")

    report = json.loads((out / "report.json").read_text(), parse_constant=no_constants)
    row = next(r for r in report["compliance"]["desk"] if r["quantity"] == "UGR_L")
    assert row["value"] is None and row["pass"] is True and row["method"] == "CIE 190 tabular"
    assert "no discomfort glare" in row["note"]
    t = report["ugr_tabular"]["types"][0]
    assert [v["UGR"] for v in t["sight_lines"].values()] == [None] * 4 and t["UGR"] is None
    # the type's standard table is its photometry's, aimed down as the table assumes
    table = report["ugr_tabular"]["tables"][t["type"]]
    assert all(v is not None for r in table["crosswise"] + table["endwise"] for v in r)
