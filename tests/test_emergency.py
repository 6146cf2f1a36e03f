"""EN 1838 emergency lighting: one emergency luminaire over a straight escape route, the centre
line's illuminance against E = I(gamma) cos^3(gamma) / h^2 from the photometry file's own table,
the same in a white room (reflections must not count), the central band and an open area."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from conftest import run_cli
from photometry_files import write_ies

GAMMA = np.arange(0.0, 181.0, 5.0)
#: a rotationally symmetric table: a wide downlight, nothing above the horizontal
CANDELA = np.where(GAMMA <= 90, 700 * np.clip(np.cos(np.radians(GAMMA)), 0, None) ** 1.5
                   + 60 * np.sin(np.radians(GAMMA)), 0.0)
H = 2.8  # the luminaire's height over the floor, m
FACTOR = 0.5 * 0.8  # emergency_factor x maintenance factor


def _intensity(gamma_deg):
    return np.interp(gamma_deg, GAMMA, CANDELA)  # the file's table, linear between its angles


ROOM = """
[materials.room]
reflectance = {rho}
[[surfaces]]
box = {{ min = [0, 0, 0], max = [10, 8, 3] }}
material = "room"
[[luminaires]]
name = "normal"
position = [7, 6, 2.9]
intensity = 300
[[luminaires]]
name = "exit sign"
photometry = "em.ies"
position = [3, 2, 2.8]
emergency = true
emergency_factor = 0.5
maintenance_factor = 0.8
[[escape_routes]]
name = "corridor"
path = [[0.5, 2], [3, 2], [9.5, 2]]
width = 1.2
spacing = 0.25
[[open_areas]]
name = "hall"
polygon = [[0, 0], [10, 0], [10, 8], [0, 8]]
[[grids]]
name = "floor"
height = 0.1
spacing = 1.0
margin = 0.5
[solve]
preset = "draft"
"""


def _run(tmp_path, rho, name):
    folder = tmp_path / name
    folder.mkdir()
    write_ies(folder / "em.ies", [0.0], GAMMA, CANDELA[None, :], 1000.0)
    scene = folder / "scene.toml"
    scene.write_text(ROOM.format(rho=rho))
    out = folder / "out"
    proc = run_cli("analyze", scene, "-o", out)
    assert proc.returncode == 0, proc.stderr
    with open(out / "grids" / "corridor.csv") as f:
        line = list(csv.DictReader(f))
    with open(out / "grids" / "hall.csv") as f:
        hall = list(csv.DictReader(f))
    with open(out / "grids" / "floor.csv") as f:
        floor = np.array([float(r["illuminance"]) for r in csv.DictReader(f)])
    return json.loads((out / "report.json").read_text())["emergency"], line, hall, floor


def test_route_centre_line_against_the_photometry_closed_form(tmp_path):
    """Along the centre line (y = 2, the luminaire at x = 3 over it): E = f I(gamma) cos^3 gamma
    / h^2, gamma = atan(|x - 3| / h), f the emergency factor times the maintenance factor;
    E_min, E_max and their ratio from end to end; the central band's minimum from the closed
    form at the band's edges (w/4 off the centre line: d^2 = x^2 + (w/4)^2 + h^2)."""
    em, line, hall, floor = _run(tmp_path, 0.0, "black")
    x = np.array([float(r["x"]) for r in line])
    assert x[0] == 0.5 and x[-1] == 9.5 and len(x) == 37  # both ends, 0.25 m apart
    assert np.allclose([float(r["distance"]) for r in line], x - 0.5)
    gamma = np.degrees(np.arctan(np.abs(x - 3) / H))
    expected = FACTOR * _intensity(gamma) * np.cos(np.radians(gamma)) ** 3 / H**2
    got = np.array([float(r["illuminance"]) for r in line])
    assert np.max(np.abs(got / expected - 1)) < 1e-4
    r = em["routes"]["corridor"]
    assert r["E_min"] == pytest.approx(expected.min(), rel=1e-4)
    assert r["E_max"] == pytest.approx(expected.max(), rel=1e-4)
    assert r["ratio"] == pytest.approx(expected.max() / expected.min(), rel=2e-4)
    q = 1.2 / 4
    d = np.sqrt((x - 3) ** 2 + q * q + H * H)
    band = FACTOR * _intensity(np.degrees(np.arccos(H / d))) * H / d**3
    assert r["E_min_band"] == pytest.approx(min(band.min(), expected.min()), rel=1e-4)
    ok = r["E_min"] >= 1 and r["E_min_band"] >= 0.5 and r["ratio"] <= 40
    assert r["pass"] is ok
    assert em["luminaires"] == ["exit sign"]


def test_reflections_do_not_count(tmp_path):
    """The same room with white walls (rho 0.8): the normal lighting's grid gains its reflected
    light, the emergency figures stay the black room's."""
    black = _run(tmp_path, 0.0, "black")
    white = _run(tmp_path, 0.8, "white")
    assert white[3].mean() > 1.5 * black[3].mean()  # the normal lighting sees the white walls
    for key in ("E_min", "E_max", "ratio", "E_min_band"):
        assert white[0]["routes"]["corridor"][key] == pytest.approx(black[0]["routes"]["corridor"][key], rel=1e-9)
    e_b = np.array([float(r["illuminance"]) for r in black[2]])
    e_w = np.array([float(r["illuminance"]) for r in white[2]])
    assert np.array_equal(e_b, e_w)


def test_open_area_border_and_values(tmp_path):
    """A 10 x 8 m hall (80 m2 > 60 m2): points 0.5 m in from its outline on EN 12464-1's grid
    (d = 9 m: p = 0.2 x 5^log10(9)), each at f I(gamma) cos(gamma) / d^2."""
    em, line, hall, floor = _run(tmp_path, 0.0, "black")
    pts = np.array([[float(r["x"]), float(r["y"]), float(r["z"])] for r in hall])
    assert pts[:, 0].min() > 0.5 and pts[:, 0].max() < 9.5 and pts[:, 1].min() > 0.5 and pts[:, 1].max() < 7.5
    p = 0.2 * 5 ** math.log10(9.0)
    assert len(pts) == math.ceil(9 / p) * math.ceil(7 / p)
    v = np.array([3, 2, 2.8]) - pts
    d = np.linalg.norm(v, axis=1)
    expected = FACTOR * _intensity(np.degrees(np.arccos(v[:, 2] / d))) * (v[:, 2] / d) / d**2
    got = np.array([float(r["illuminance"]) for r in hall])
    assert np.max(np.abs(got / expected - 1)) < 1e-4
    a = em["open_areas"]["hall"]
    assert a["area_m2"] == pytest.approx(80.0) and a["required_by_size"] is True
    assert a["E_min"] == pytest.approx(expected.min(), rel=1e-4)
    assert a["pass"] is bool(expected.min() >= 0.5 and expected.max() / expected.min() <= 40)
    assert a["pass"] is False and "E_min" in a["failed"]  # the far corner of the hall is dark


def _ies_table(path):
    """(gamma (nv,), C (nh,), candela (nh, nv)) of an IES LM-63 file with TILT=NONE, parsed here
    (independently of radiosity.scene.photometry), times its multiplier."""
    text = path.read_text().split("TILT=NONE", 1)[1].split()
    values = [float(x) for x in text]
    multiplier, nv, nh = values[2], int(values[3]), int(values[4])
    rest = values[13:]
    gamma, c = np.array(rest[:nv]), np.array(rest[nv:nv + nh])
    cd = np.array(rest[nv + nh:nv + nh + nv * nh]).reshape(nh, nv) * multiplier
    return gamma, c, cd


def test_route_under_a_real_bilateral_ies_file_turned_30_degrees(tmp_path):
    """The sample's downlight (sample_rooms/office/downlight.ies: C planes 0..180, bilateral
    about C0-C180, 2 x 1800 lm) as an emergency luminaire turned 30 degrees about its aim, over a
    diagonal route: each station of the centre line against f I(C, gamma) cos^3(gamma) / h^2,
    the file parsed and interpolated here (bilinear in C and gamma, I(C) = I(360 - C)), C the
    station's azimuth seen from the luminaire less the 30 degrees (rel 2e-4: the stations sit
    1e-5 of the scene's diagonal above the floor; measured worst 5.9e-5)."""
    from pathlib import Path

    ies = Path(__file__).resolve().parent.parent / "sample_rooms" / "office" / "downlight.ies"
    gamma_t, c_t, cd = _ies_table(ies)
    assert c_t[0] == 0 and c_t[-1] == 180
    lum = np.array([3.0, 2.2, 2.8])
    scene = tmp_path / "scene.toml"
    scene.write_text(f"""
[materials.room]
reflectance = 0.7
[[surfaces]]
box = {{ min = [0, 0, 0], max = [6, 4.5, 3] }}
material = "room"
[[luminaires]]
name = "em"
photometry = "{ies}"
position = {lum.tolist()}
rotation = 30
emergency = true
emergency_factor = 0.25
[[escape_routes]]
name = "diagonal"
path = [[0.5, 0.5], [5.5, 3.9]]
width = 1.0
spacing = 0.1
[solve]
preset = "draft"
""")
    out = tmp_path / "out"
    proc = run_cli("analyze", scene, "-o", out)
    assert proc.returncode == 0, proc.stderr
    with open(out / "grids" / "diagonal.csv") as f:
        rows = list(csv.DictReader(f))
    p = np.array([[float(r["x"]), float(r["y"]), float(r["z"])] for r in rows])
    got = np.array([float(r["illuminance"]) for r in rows])
    d = p - lum
    h = -d[:, 2]
    gamma = np.degrees(np.arctan2(np.hypot(d[:, 0], d[:, 1]), h))
    c = np.mod(np.degrees(np.arctan2(d[:, 1], d[:, 0])) - 30.0, 360.0)
    c = np.where(c > 180.0, 360.0 - c, c)  # bilateral about the C0-C180 plane
    per_plane = np.array([np.interp(gamma, gamma_t, row) for row in cd])  # (nh, m)
    intensity = np.array([np.interp(ci, c_t, per_plane[:, k]) for k, ci in enumerate(c)])
    want = 0.25 * intensity * np.cos(np.radians(gamma)) ** 3 / h ** 2
    assert len(rows) == 62 and np.ptp(c) > 90  # the route sees many C planes
    np.testing.assert_allclose(got, want, rtol=2e-4)
    route = json.loads((out / "report.json").read_text())["emergency"]["routes"]["diagonal"]
    assert route["E_min"] == pytest.approx(want.min(), rel=2e-4)
    assert route["E_max"] == pytest.approx(want.max(), rel=2e-4)


def test_routes_and_task_areas_off_the_floor_say_so(tmp_path):
    """A route running out through the wall of a 4 x 3 m room: its stations outside (x > 4, from
    the coordinates: 0.1 m apart from x = 2 to 6, 20 of 41) are counted in ``off_floor``; one
    wholly outside fails naming why; a task area outside the room has no E_m (a note says its
    points are not over a floor) instead of a computed 0 lx."""
    scene = tmp_path / "scene.toml"
    scene.write_text("""
[materials.w]
reflectance = 0.5
[[surfaces]]
box = { min = [0, 0, 0], max = [4, 3, 3] }
material = "w"
[[luminaires]]
name = "l"
position = [2, 1.5, 2.8]
intensity = 100
emergency = true
[[escape_routes]]
name = "out through the wall"
path = [[2, 1.5], [6, 1.5]]
width = 1
spacing = 0.1
[[escape_routes]]
name = "outside"
path = [[10, 10], [20, 10]]
width = 1
[[task_areas]]
name = "yard"
polygon = [[10, 10], [12, 10], [12, 12], [10, 12]]
requirements = { E_m = 100 }
[solve]
preset = "draft"
""")
    out = tmp_path / "out"
    proc = run_cli("analyze", scene, "-o", out)
    assert proc.returncode == 0, proc.stderr
    report = json.loads((out / "report.json").read_text())
    routes = report["emergency"]["routes"]
    x = 2 + 0.1 * np.arange(41)
    assert routes["out through the wall"]["points"] == 41
    assert routes["out through the wall"]["off_floor"] == int(np.sum(x > 4 - 1e-9)) == 21
    assert routes["outside"]["pass"] is False and "no point of the route lies on the floor" in routes["outside"]["failed"]
    yard = next(r for r in report["compliance"]["yard"] if r["quantity"] == "E_m" and r["area"] == "task")
    assert yard["value"] is None and yard["pass"] is False and yard["off_floor"] == yard["points"] > 0
    assert "not over a floor" in yard["note"]
