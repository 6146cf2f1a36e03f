"""Glare: UGR (CIE 117) against the formula by hand and against the CIE 190 tabular method
(eulumdat-ugr), DGP against closed forms and Radiance's evalglare on the same fisheye image,
the angular fisheye camera, and the luminous dimensions of IES and EULUMDAT files."""

from __future__ import annotations

import math
import os
import subprocess
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from radiosity.results import dgp as D
from radiosity.results import glare, view_glare
from radiosity.scene.photometry import LuminousShape, read_ies, read_ldt
from raytrace.camera import Camera
from raytrace.emitters import Isotropic, PointEmitter
from tests.photometry_files import write_ies, write_ldt

# ---------------------------------------------------------------------------------------------
# the luminous opening


def test_ies_luminous_dimensions_in_feet_and_metres_and_their_shapes(tmp_path):
    v, h, cd = [0, 45, 90], [0], [[100.0, 70.0, 0.0]]
    cases = {  # (units, width, length, height) -> kind, length m, width m, height m
        (2, 0.3, 1.2, 0.0): ("rectangle", 1.2, 0.3, 0.0),
        (1, 1.0, 2.0, 0.5): ("rectangle", 2 * 0.3048, 0.3048, 0.5 * 0.3048),
        (2, -0.2, -0.2, 0.0): ("ellipse", 0.2, 0.2, 0.0),
        (2, -0.1, -0.1, -0.1): ("ellipsoid", 0.1, 0.1, 0.1),
        (2, -0.05, 1.5, -0.05): ("cylinder_x", 1.5, 0.05, 0.05),
    }
    for (units, w, l, hh), (kind, L, W, H) in cases.items():
        path = tmp_path / "a.ies"
        write_ies(path, h, v, cd, 1000.0)
        text = path.read_bytes().decode().replace("1 2 0 0 0\r\n", f"1 {units} {w} {l} {hh}\r\n")
        path.write_text(text, newline="")
        shape = read_ies(path).luminous
        assert shape.kind == kind
        assert shape.length == pytest.approx(L) and shape.width == pytest.approx(W)
        assert shape.heights[0] == pytest.approx(H)
    write_ies(tmp_path / "b.ies", h, v, cd, 1000.0)  # 0 0 0: a point, no luminous area
    assert read_ies(tmp_path / "b.ies").luminous is None


def _ldt_with_area(path, c, g, cd, lumens, area_mm, symmetry=1):
    """write_ldt, then lines 16-21: length, width, heights C0, C90, C180, C270 of the luminous
    area (mm)."""
    write_ldt(path, c, g, cd, lumens, symmetry=symmetry)
    lines = path.read_bytes().decode().split("\r\n")
    lines[15:21] = [repr(float(x)) for x in area_mm]
    path.write_text("\r\n".join(lines), newline="")


def test_ldt_luminous_area_and_projected_areas(tmp_path):
    g = np.arange(0, 181, 5.0)
    _ldt_with_area(tmp_path / "a.ldt", [0], g, [np.maximum(np.cos(np.radians(g)), 0) * 500],
                   1000.0, [600, 300, 40, 20, 40, 20])
    shape = read_ldt(tmp_path / "a.ldt").luminous
    assert shape.kind == "rectangle" and shape.length == pytest.approx(0.6)
    assert shape.width == pytest.approx(0.3) and shape.heights == pytest.approx((0.04, 0.02, 0.04, 0.02))
    # seen from gamma = 60 deg in the C0 plane (toward +x, below): bottom cos 60 + the C0 side
    d = np.array([[math.sin(math.radians(60)), 0.0, -math.cos(math.radians(60))]])
    want = 0.6 * 0.3 * 0.5 + 0.3 * 0.04 * math.sin(math.radians(60))
    assert shape.projected_area(d)[0] == pytest.approx(want, rel=1e-12)
    # closed forms of the round kinds: a disk, a sphere, a horizontal cylinder side-on
    assert LuminousShape("ellipse", 0.2, 0.2).projected_area([[0, 0, -1]])[0] == pytest.approx(math.pi * 0.01)
    assert LuminousShape("ellipsoid", 0.2, 0.2, (0.2,) * 4).projected_area([[0.3, 0.4, -0.5]])[0] == \
        pytest.approx(math.pi * 0.01)
    assert LuminousShape("cylinder_x", 1.0, 0.1, (0.1,) * 4).projected_area([[0, 0, -1]])[0] == pytest.approx(0.1)
    _ldt_with_area(tmp_path / "b.ldt", [0], g, [np.cos(np.radians(g)).clip(0) * 500], 1000.0, [0] * 6)
    assert read_ldt(tmp_path / "b.ldt").luminous is None


def test_luminous_size_key(write_scene):
    from radiosity.scene.errors import InputError
    from radiosity.scene.load import load_scene

    base = """
    [scene]
    length_unit = "cm"
    [materials.w]
    reflectance = 0.5
    [[surfaces]]
    box = {{ min = [0, 0, 0], max = [300, 300, 250] }}
    material = "w"
    [[luminaires]]
    position = [150, 150, 240]
    intensity = 100
    {extra}
    """
    scene = load_scene(write_scene(base.format(extra="luminous_size = [30, 120]")))
    assert scene.luminaires[0].luminous_size == pytest.approx((0.3, 1.2))
    shape = glare.luminaire_shape(None, scene.luminaires[0])  # [w, l]: width along y, length x
    assert (shape.kind, shape.length, shape.width) == ("rectangle", pytest.approx(1.2), pytest.approx(0.3))
    assert shape.projected_area([[0, 0, -1]])[0] == pytest.approx(0.36)
    for bad in ("luminous_size = [30]", "luminous_size = [0, 120]", 'luminous_size = "big"'):
        with pytest.raises(InputError, match="luminous_size"):
            load_scene(write_scene(base.format(extra=bad)))


# ---------------------------------------------------------------------------------------------
# UGR


def _source(name, position, intensity):
    s = PointEmitter(position=np.asarray(position, float), frame=np.eye(3), table=Isotropic(intensity))
    object.__setattr__(s, "name", name)  # a frozen dataclass; the UGR needs a name only
    return s


def test_ugr_of_one_luminaire_by_hand():
    # eye at the origin looking along +y, up +z; a luminaire 1 m aside (T), 2 m ahead (R) and
    # 1 m up (H): H/R = 0.5, T/R = 0.5, a node of CIE 117 Table 4.1 (p = 2.91)
    eye, f, u = np.zeros(3), np.array([0, 1.0, 0]), np.array([0, 0, 1.0])
    src = _source("a", [1.0, 2.0, 1.0], 1000.0)
    shape = LuminousShape.rectangle(0.6, 0.3)
    res = glare.ugr([src], [shape], eye, f, u, 40.0)
    r2 = 6.0
    cos_g = 1 / math.sqrt(6)  # the eye is below the flat opening: A_p = l w cos(gamma)
    L = 1000.0 / (0.18 * cos_g)
    omega = 0.18 * cos_g / r2
    want = 8 * math.log10(0.25 / 40.0 * L * L * omega / 2.91 ** 2)
    assert res.ugr == pytest.approx(want, abs=1e-9)
    (s,) = res.sources
    assert s.position_index == pytest.approx(2.91) and s.solid_angle == pytest.approx(omega)
    # Levin's fit: sigma = acos(R / r), tau = angle of the plane from the vertical, by hand
    sigma = math.degrees(math.acos(2 / math.sqrt(6)))
    tau = math.degrees(math.atan2(1.0, 1.0))
    p = math.exp(sigma * ((35.2 - 0.31889 * tau - 1.22 * math.exp(-2 * tau / 9)) * 1e-3
                          + sigma * (21 + 0.26667 * tau - 0.002963 * tau * tau) * 1e-5))
    lev = glare.ugr([src], [shape], eye, f, u, 40.0, method="levin")
    assert lev.sources[0].position_index == pytest.approx(p, rel=1e-12)
    # a luminaire without a luminous area is left out; one behind the eye is outside
    res = glare.ugr([src, _source("b", [0, 1, 1], 10.0), _source("c", [0, -2, 1], 10.0)],
                    [shape, None, shape], eye, f, u, 40.0)
    assert res.left_out == ["b"] and res.outside == ["c"] and res.ugr == pytest.approx(want)


def test_levin_fit_against_the_cie117_table():
    """Levin's fit and CIE 117 Table 4.1 on every table node with p < 16: agreement within the
    ~11 % MEASURED.md states (the gap benchmarks/glare.py prints), catching a mistyped cell."""
    tr, hr = np.meshgrid(glare.GUTH_T_R, glare.GUTH_H_R, indexing="ij")
    d = np.stack([tr.ravel(), np.ones(tr.size), hr.ravel()], axis=1)
    d /= np.linalg.norm(d, axis=1)[:, None]
    f, u = np.array([0, 1.0, 0]), np.array([0, 0, 1.0])
    table = glare.position_index(d, f, u, "cie117")
    levin = glare.position_index(d, f, u, "levin")
    ok = np.isfinite(table) & (table < 16)
    np.testing.assert_allclose(table[ok], glare.GUTH_TABLE.ravel()[ok], rtol=1e-12)  # nodes exact
    gap = np.abs(levin[ok] / table[ok] - 1)
    assert gap.max() < 0.12 and np.median(gap) < 0.06  # measured: 10.6 %, median 4.6 %


def test_ugr_against_the_cie190_tabular_method(tmp_path):
    """One entry of a CIE 190 UGR table: room 4H x 8H, H = 2 m, reflectances 70/50/20, crosswise,
    spacing 0.25 H, computed by eulumdat-ugr (CIE 190's geometry, its background luminance
    formula and CIE 117's table). Here: our EULUMDAT reader and luminous area, the luminaires
    placed in 3-D and rated by `glare.ugr`, with the same L_b."""
    ugr_pkg = pytest.importorskip("eulumdat_ugr")
    from eulumdat_ugr.background import BackgroundLuminance
    from pyldt import LdtReader

    g = np.arange(0, 181, 5.0)
    c = np.cos(np.radians(g)).clip(0)
    I = 300 * c ** 1.5 + 60 * np.sin(np.radians(2 * g)).clip(0) * (g <= 90)
    path = tmp_path / "lum.ldt"
    _ldt_with_area(path, [0], g, [I], 3000.0, [600, 600, 0, 0, 0, 0])
    ldt = LdtReader.read(path)
    table = ugr_pkg.UgrCalculator.compute(ldt).values
    want = table[10, 0]  # room 4H x 8H, 70/50/20, crosswise
    # the room: X = 4H across the line of sight, Y = 8H along it, spacing S = 0.25 H
    H, S = 2.0, 0.5
    t = (np.arange(round(8.0 / S / 2)) + 0.5) * S
    t = np.concatenate([-t[::-1], t])
    r = (np.arange(round(16.0 / S)) + 0.5) * S
    T, R = np.meshgrid(t, r)
    phot = read_ldt(path)
    assert phot.luminous.kind == "rectangle"
    from radiosity.transport.luminaires import luminaire_frame

    frame = luminaire_frame(np.array([0, 0, -1.0]), 0.0)  # C0 along x: across the line of sight
    srcs = []
    for k, (x, y) in enumerate(zip(T.ravel(), R.ravel())):
        s = PointEmitter(position=np.array([x, y, H]), frame=frame, table=phot)
        object.__setattr__(s, "name", f"l{k}")
        srcs.append(s)
    n, a_w = len(srcs), 8.0 * (4 + 8)
    lb = BackgroundLuminance.compute(ldt, n, a_w, room_idx=10)["70/50/20"]
    res = glare.ugr(srcs, [phot.luminous] * n, np.zeros(3), np.array([0, 1.0, 0]),
                    np.array([0, 0, 1.0]), lb)
    assert res.ugr == pytest.approx(want, abs=0.1)


# ---------------------------------------------------------------------------------------------
# the fisheye and DGP


def test_angular_fisheye_directions_and_solid_angles():
    n = 121
    cam = Camera(eye=[0, 0, 1], look_at=[0, 5, 1], up=[0, 0, 1], fov=180, resolution=(n, n),
                 projection="angular")
    d = cam.pixel_directions()
    # equidistant: the angle from the axis is proportional to the distance from the centre
    x = np.arange(n) + 0.5
    theta = np.degrees(np.arccos(np.clip(d[n // 2] @ cam.forward, -1, 1)))
    np.testing.assert_allclose(theta, np.abs(x - n / 2) / (n / 2) * 90.0, atol=1e-9)
    assert d[n // 2, -1] @ np.array([1.0, 0, 0]) > 0.999  # right is +x (forward x up)
    assert d[0, n // 2, 2] > 0.999  # the top row looks up
    omega = cam.pixel_solid_angles()
    inside = cam.inside()
    assert omega.sum() < 4 * math.pi and omega[inside].sum() == pytest.approx(2 * math.pi, rel=2e-3)
    # cos-weighted: the projected solid angle of the hemisphere is pi
    assert np.sum((omega * (d @ cam.forward))[inside]) == pytest.approx(math.pi, rel=2e-3)
    with pytest.raises(ValueError):
        Camera(eye=[0, 0, 0], look_at=[0, 1, 0], up=[0, 0, 1], fov=200, resolution=(4, 4))


def _fisheye(n=120):
    return Camera(eye=[0, 0, 1.2], look_at=[0, 1, 1.2], up=[0, 0, 1], fov=180, resolution=(n, n),
                  projection="angular")


#: DGP's coefficients as Wienold and Christoffersen (2006) publish them (EN 17037 quotes the
#: same): DGP = C1 E_v + C2 log10(1 + sum L^2 omega / (E_v^A P^2)) + C3
DGP_PUBLISHED = {"C1": 5.87e-5, "C2": 9.18e-2, "C3": 0.16, "A": 1.87}


def _dgp_by_hand(E_v, sources):
    """The published formula with the published coefficients, here (sources: (L, omega, P))."""
    c = DGP_PUBLISHED
    total = sum(L * L * w / (P * P) for L, w, P in sources)
    return min(c["C1"] * E_v + c["C2"] * math.log10(1 + total / E_v ** c["A"]) + c["C3"], 1.0)


def test_dgp_formula_with_the_published_coefficients_by_hand():
    """One glare source of 30,000 cd/m2, 0.02 sr, P = 2.86 at E_v = 2000 lux:
    5.87e-5 * 2000 + 9.18e-2 * log10(1 + 30000^2 * 0.02 / (2000^1.87 * 2.86^2)) + 0.16
    = 0.1174 + 9.18e-2 * log10(2.4778) + 0.16 = 0.31358 (by hand); two sources, none, and the
    cap at 1. evalglare 3.06's 0.092 and 0.159 would give 0.31265: the test tells them apart."""
    assert D.DGP_C1 == 5.87e-5 and D.DGP_C2 == 9.18e-2 and D.DGP_C3 == 0.16 and D.DGP_EV_EXPONENT == 1.87
    assert D.dgp_formula(2000.0, [30000.0], [0.02], [2.86]) == pytest.approx(0.31358, abs=1e-5)
    assert D.dgp_formula(2000.0, [30000.0], [0.02], [2.86]) == pytest.approx(
        _dgp_by_hand(2000.0, [(30000.0, 0.02, 2.86)]), rel=1e-12)
    two = [(30000.0, 0.02, 2.86), (5000.0, 0.3, 1.0)]
    assert D.dgp_formula(2000.0, *zip(*two)) == pytest.approx(_dgp_by_hand(2000.0, two), rel=1e-12)
    assert D.dgp_formula(500.0, [], [], []) == pytest.approx(5.87e-5 * 500 + 0.16, rel=1e-12)
    assert D.dgp_formula(12000.0, [1e9], [1e-4], [1.0]) == 1.0  # the sun in the eye: capped


def test_dgp_of_a_uniform_field_and_of_one_source_by_hand():
    """A uniform field of 300 cd/m2 (E_v = 300 pi), then a disk of 20,000 cd/m2 and radius
    8 deg on it, straight above the line of sight at H/R = 0.5 (elevation atan 0.5): its solid
    angle 2 pi (1 - cos 8 deg), E_v = 300 pi + (20000 - 300) pi sin^2(8 deg) cos(elevation) (a
    cap's projected solid angle), its position index CIE 117 Table 4.1's 2.86 at T/R = 0,
    H/R = 0.5, where Levin's published fit gives 2.8602 (by hand below); the DGP by hand from
    these. The 320-pixel fisheye meets them within 0.03 % (E_v), 0.11 % (omega), 0.45 % (P)
    and 2e-4 (DGP)."""
    cam = _fisheye(320)
    inside = cam.inside()
    L = np.where(inside, 300.0, 0.0)
    res = D.dgp(L, cam)
    assert res.E_v == pytest.approx(300 * math.pi, rel=1e-4) and res.sources == []
    assert res.dgp == pytest.approx(5.87e-5 * 300 * math.pi + 0.16, abs=1e-5)  # 0.21532
    el, a = math.atan(0.5), math.radians(8.0)
    axis = np.array([0.0, math.cos(el), math.sin(el)])  # the fisheye looks along +y, up +z
    disk = inside & (cam.pixel_directions() @ axis >= math.cos(a))
    res = D.dgp(np.where(disk, 20000.0, L), cam)
    (s,) = res.sources
    omega = 2 * math.pi * (1 - math.cos(a))
    E_v = 300 * math.pi + (20000 - 300) * math.pi * math.sin(a) ** 2 * math.cos(el)
    sigma = math.degrees(el)  # Levin (tau = 0): exp(sigma (35.2 - 1.22) 1e-3 + sigma^2 21e-5)
    assert math.exp(sigma * (35.2 - 1.22) * 1e-3 + sigma ** 2 * 21e-5) == pytest.approx(2.86, abs=5e-4)
    assert s["L"] == pytest.approx(20000.0) and s["omega"] == pytest.approx(omega, rel=0.01)
    assert res.E_v == pytest.approx(E_v, rel=2e-3)
    assert s["p"] == pytest.approx(2.86, rel=0.01)
    assert res.dgp == pytest.approx(_dgp_by_hand(E_v, [(20000.0, omega, 2.86)]), abs=5e-4)


#: evalglare 3.06's DGP coefficients (its source's 0.092 and 0.159, measured here on a uniform
#: field: 5.87e-5 E_v + 0.159 to 1e-6) in place of the published 9.18e-2 and 0.16
EVALGLARE_C2, EVALGLARE_C3 = 0.092, 0.159
#: evalglare against our fisheye analysis with evalglare's own coefficients: the gap left is
#: its E_v (3e-3), source pixels and position index; measured at most 3.8e-4 on the cases below (the bright panel's edge pixels)
EVALGLARE_DGP_TOLERANCE = 5e-4


def _as_evalglare(res) -> float:
    """Our E_v and glare sources through evalglare 3.06's coefficients."""
    total = sum(s["L"] ** 2 * s["omega"] / s["p"] ** 2 for s in res.sources)
    return min(5.87e-5 * res.E_v + EVALGLARE_C2 * math.log10(1 + total / res.E_v ** 1.87)
               + EVALGLARE_C3, 1.0)


def _evalglare(hdr: Path, *options) -> tuple[float, float, int]:
    """(dgp, E_v, number of glare sources) from Radiance's evalglare (pyradiance's build, -d:
    the detailed output) on a picture."""
    pyradiance = pytest.importorskip("pyradiance")
    pkg = Path(pyradiance.__file__).resolve().parent
    exe = pkg / "bin" / "evalglare"
    if not exe.is_file():
        pytest.skip("pyradiance has no evalglare")
    env = dict(os.environ, RAYPATH=os.pathsep.join([".", str(pkg / "lib")]))
    out = subprocess.run([str(exe), "-d", *options, str(hdr)], capture_output=True, text=True, env=env, timeout=60)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    line = next(s for s in lines if s.startswith("dgp,"))
    values = [float(v) for v in line.split(":")[1].split()]
    n_sources = int(next(s for s in lines if "No pixels" in s).split()[0])
    return values[0], values[2], n_sources


def test_dgp_matches_evalglare_on_the_same_image(tmp_path):
    """A synthetic fisheye (a window-like source above the line of sight, a small peak over
    50,000 cd/m2 inside it, a source straight below the line of sight, a dimmer one that only
    the 5 x mean rule finds, not evalglare 3's default 2000 cd/m2), written as a Radiance
    picture with its -vta view: our DGP and E_v against evalglare's."""
    cam = _fisheye(160)
    d = cam.pixel_directions()
    az, el = np.degrees(np.arctan2(d[..., 0], d[..., 1])), np.degrees(np.arcsin(d[..., 2]))
    L = np.full(az.shape, 100.0)
    L[(az > 10) & (az < 40) & (el > 5) & (el < 35)] = 3000.0
    L[(np.abs(az - 22) < 1.5) & (np.abs(el - 17) < 1.5)] = 80000.0
    L[(np.abs(az) < 4) & (el > -32) & (el < -22)] = 20000.0
    L[(az > -60) & (az < -50) & (el > 10) & (el < 20)] = 1900.0  # over 5 x the mean, under 2000
    L[~cam.inside()] = 0.0
    img = np.repeat(L[..., None], 3, axis=2)  # grey: Radiance's and Rec. 709's weights agree
    D.write_fisheye_hdr(tmp_path / "fe.hdr", img, cam)
    # the threshold rules: 5 x the mean luminance (-b 5) finds the dim source, 2000 cd/m2 not
    for ours, options, n in ((D.dgp(img, cam, factor=5.0), ("-b", "5"), 4), (D.dgp(img, cam), (), 3)):
        dgp_eg, ev_eg, n_eg = _evalglare(tmp_path / "fe.hdr", *options)
        assert len(ours.sources) == n_eg == n
        assert ours.E_v == pytest.approx(ev_eg, rel=3e-3)
        assert ours.dgp == pytest.approx(_dgp_by_hand(ours.E_v, [(g["L"], g["omega"], g["p"])
                                                                  for g in ours.sources]), rel=1e-12)
        assert _as_evalglare(ours) == pytest.approx(dgp_eg, abs=EVALGLARE_DGP_TOLERANCE)


# ---------------------------------------------------------------------------------------------
# the report: a room of black, self-luminous walls (E_v known) with one rated luminaire

ROOM = """
[materials.w]
reflectance = {rho}
emittance = 100
[[surfaces]]
box = {{ min = [0, 0, 0], max = [3, 3, 2.5] }}
material = "w"
{lums}
[solve]
max_patch_area = 0.25
max_element_area = 0.06
[[views]]
name = "eye"
eye = [0.5, 0.5, 1.2]
look_at = [0.5, 3.0, 1.2]
[[views]]
name = "down"
eye = [0.5, 0.5, 1.2]
look_at = [0.5, 3.0, 0.2]
"""

LUMS = """
[[luminaires]]
name = "rated"
position = [1.5, 2.5, 2.2]
intensity = 1000
luminous_size = [0.3, 0.6]
[[luminaires]]
name = "bare"
position = [2.5, 1.0, 2.4]
intensity = 1
"""


def _solve(write_scene, text):
    from radiosity.pipeline import scene_settings, solve_scene
    from radiosity.scene.load import load_scene

    scene = load_scene(write_scene(text))
    return scene, solve_scene(scene, scene_settings(scene, preset="draft"), workers=1)


def test_views_report_ugr_with_a_known_background(write_scene):
    """Black walls emitting 100 lm/m2: the background at the eye is E_ind = 100 lux (the walls'
    own light; nothing is reflected); the luminaire's direct light at the eye is I cos / r^2.
    UGR by hand as in test_ugr_of_one_luminaire_by_hand (here T/R = H/R = 0.5: p = 2.91)."""
    scene, sol = _solve(write_scene, ROOM.format(rho=0.0, lums=LUMS))
    both = view_glare.views_report(scene, sol)
    rep = both["eye"]
    # CIE 117's horizontal line of sight: a view looking down is rated as one looking ahead
    assert both["down"]["UGR"] == pytest.approx(rep["UGR"], rel=1e-12)
    assert both["down"]["line_of_sight"] == pytest.approx([0, 1, 0])
    r2 = 6.0
    # I cos / r^2 of both (the bare one is 2, 0.5, 1.2 m away); the eye point is lifted by the
    # grids' surface offset, hence 1e-4
    assert rep["E_dir"] == pytest.approx(1000 * (2 / math.sqrt(6)) / r2 + 1 * 0.5 / 5.69 ** 1.5, rel=1e-4)
    assert rep["E_ind"] == pytest.approx(100.0, rel=0.02)
    assert rep["E_v"] == pytest.approx(rep["E_dir"] + rep["E_ind"], rel=1e-9)
    cos_g = 1 / math.sqrt(6)
    L, omega = 1000 / (0.18 * cos_g), 0.18 * cos_g / r2
    want = 8 * math.log10(0.25 / (100 / math.pi) * L * L * omega / 2.91 ** 2)
    assert rep["UGR"] == pytest.approx(want, abs=0.1)
    assert rep["left_out"] == ["bare"] and [s["name"] for s in rep["sources"]] == ["rated"]
    assert "DGP" not in rep and "sky" in rep["skipped"]["DGP"]
    # the fisheye shows the rated luminaire (a render alone would not: it is a point) as the one
    # glare source, with its L omega = I / r^2 and about its solid angle
    img, cam = D.fisheye_image(scene, sol, scene.views[0], resolution=128, samples=1)
    (s,) = D.dgp(img, cam).sources
    assert s["L"] * s["omega"] == pytest.approx(1000 / r2, rel=1e-9)
    assert s["omega"] == pytest.approx(omega, rel=0.1)
    dark, _ = D.fisheye_image(scene, sol, scene.views[0], resolution=128, samples=1, luminaires=False)
    assert D.dgp(dark, cam).sources == []


def test_dgp_of_a_furnace_fisheye_by_hand_and_by_evalglare(write_scene, tmp_path):
    """A furnace (rho = 0.5, emittance 100): every pixel of the fisheye render is B / pi with
    B = 200 lm/m2, so E_v = 200 lux, no glare source, DGP = c1 E_v + c3 (times the low-light
    factor where asked for);
    the report gives DGP only with a sky (a stand-in object here: the daylight module fills it)."""
    scene, sol = _solve(write_scene, ROOM.format(rho=0.5, lums=""))
    img, cam = D.fisheye_image(scene, sol, scene.views[0], resolution=64, samples=1)
    res = D.dgp(img, cam)
    assert res.E_v == pytest.approx(200.0, rel=0.01) and res.sources == []
    assert res.dgp == pytest.approx(5.87e-5 * 200.0 + 0.16, abs=1.5e-4)  # 0.17174: E_v within 1 %
    assert res.dgp == pytest.approx(5.87e-5 * res.E_v + 0.16, rel=1e-12)
    low = math.exp(0.024 * res.E_v - 4) / (1 + math.exp(0.024 * res.E_v - 4))
    assert D.dgp(img, cam, low_light=True).dgp == pytest.approx(res.dgp * low, rel=1e-12)
    D.write_fisheye_hdr(tmp_path / "f.hdr", img, cam)
    dgp_eg, ev_eg, n_eg = _evalglare(tmp_path / "f.hdr")
    assert n_eg == 0
    assert res.E_v == pytest.approx(ev_eg, rel=3e-3)
    assert _as_evalglare(res) == pytest.approx(dgp_eg, abs=EVALGLARE_DGP_TOLERANCE)
    from radiosity.scene.daylight_tables import SkyTable

    # a sky over the closed furnace: the report gives DGP, and no daylight gets in
    sky = SkyTable(model="uniform", horizontal_illuminance=10000.0)
    rep = view_glare.views_report(replace(scene, sky=sky), sol)["eye"]
    assert rep["DGP"] == pytest.approx(res.dgp, rel=0.02) and rep["E_v"] == pytest.approx(200.0, rel=0.02)
    assert rep["UGR"] is None  # no luminaires


BRIGHT_PANEL = """
[materials.w]
reflectance = 0.5
[materials.panel]
reflectance = 0.0
emittance = 30000
[[surfaces]]
box = { min = [0, 0, 0], max = [3, 3, 2.5] }
material = "w"
[[surfaces]]
polygon = [[1.0, 1.0, 2.49], [1.0, 2.0, 2.49], [2.0, 2.0, 2.49], [2.0, 1.0, 2.49]]
material = "panel"
[solve]
max_patch_area = 0.25
max_element_area = 0.06
[[views]]
name = "eye"
eye = [1.5, 0.3, 1.2]
look_at = [1.5, 3.0, 1.2]
"""


def test_dgp_of_a_bright_panel_render_against_its_solid_angle_and_evalglare(write_scene, tmp_path):
    """A luminous ceiling panel (emittance 30,000 lm/m2, no reflectance: L = E / pi = 9549 cd/m2)
    above the line of sight: the one glare source of the fisheye render carries the panel's
    L omega, omega its solid angle (integral of cos / r^2 over the panel, midpoint rule), and the
    DGP equals evalglare's on the same picture."""
    scene, sol = _solve(write_scene, BRIGHT_PANEL)
    img, cam = D.fisheye_image(scene, sol, scene.views[0], resolution=160, samples=4)
    res = D.dgp(img, cam)
    (s,) = res.sources
    k = 400
    x, y = np.meshgrid(1.0 + (np.arange(k) + 0.5) / k, 1.0 + (np.arange(k) + 0.5) / k)
    d = np.stack([x - 1.5, y - 0.3, np.full_like(x, 2.49 - 1.2)], axis=-1)
    omega = np.sum(d[..., 2] / np.linalg.norm(d, axis=-1) ** 3) / k ** 2
    # pixels the panel's edge crosses (over 2000 cd/m2 where half covered) join the source at
    # a partial luminance: L omega is kept, omega grows by the edge's pixels
    assert s["L"] * s["omega"] == pytest.approx(30000 / math.pi * omega, rel=0.01)
    assert s["omega"] == pytest.approx(omega, rel=0.08) and s["L"] < 30000 / math.pi
    D.write_fisheye_hdr(tmp_path / "p.hdr", img, cam)
    dgp_eg, ev_eg, n_eg = _evalglare(tmp_path / "p.hdr")
    assert n_eg == 1 and res.E_v == pytest.approx(ev_eg, rel=3e-3)
    assert res.dgp == pytest.approx(_dgp_by_hand(res.E_v, [(s["L"], s["omega"], s["p"])]), rel=1e-12)
    assert _as_evalglare(res) == pytest.approx(dgp_eg, abs=EVALGLARE_DGP_TOLERANCE)


def test_eye_in_front_of_the_back_of_a_pane_is_kept(write_scene):
    """A pane (a one-sided polygon that transmits) facing away from the eye: the first surface
    along the line of sight is its back, which is no solid's inside, so the eye is evaluated;
    black self-luminous walls (100 lm/m2) give E_v = 100 lux less what the pane keeps out."""
    scene, sol = _solve(write_scene, ROOM.format(rho=0.0, lums="""
[materials.glass]
transmittance = 0.9
ior = 1.5
[[surfaces]]
polygon = [[0.1, 1.5, 0.1], [0.1, 1.5, 2.4], [2.9, 1.5, 2.4], [2.9, 1.5, 0.1]]
material = "glass"
"""))
    assert np.dot(np.cross([0, 0, 2.3], [2.8, 0, 0]), [0, 1, 0]) > 0  # the pane faces +y: away
    rep = view_glare.views_report(scene, sol)["eye"]
    assert rep["E_v"] is not None and 50.0 < rep["E_v"] < 100.0
