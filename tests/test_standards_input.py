"""Bad input to the standards' keys: one line naming the file and the key, exit code 2, through
the command line."""

from __future__ import annotations

import pytest

from conftest import run_cli

BASE = """
[materials.w]
reflectance = 0.5
{material}
[[surfaces]]
box = {{ min = [0, 0, 0], max = [4, 3, 3] }}
material = "w"
[[luminaires]]
name = "l"
position = [2, 1.5, 2.8]
intensity = 100
{luminaire}
{extra}
"""


def fails(tmp_path, *expected, material="", luminaire="", extra="", files=()):
    for name, text in files:
        (tmp_path / name).write_text(text)
    scene = tmp_path / "bad.toml"
    scene.write_text(BASE.format(material=material, luminaire=luminaire, extra=extra))
    out = tmp_path / "out"
    proc = run_cli("solve", scene, "-o", out)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "bad.toml" in lines[0] or any(n in lines[0] for n, _ in files), lines[0]
    for word in expected:
        assert word in lines[0], lines[0]
    assert not (out / "solution.npz").exists()
    return lines[0]


@pytest.mark.parametrize("extra, key", [
    ("[maintenance]\nfactor = 1.2", "maintenance.factor"),
    ("[maintenance]\nfactor = 0", "maintenance.factor"),
    ("[maintenance]\nllmf = 0.9\nlmf = -0.1", "maintenance.lmf"),
    ("[maintenance]\nrsmf = 1.01", "maintenance.rsmf")])
def test_a_maintenance_factor_outside_zero_one(tmp_path, extra, key):
    fails(tmp_path, key, "(0, 1]", extra=extra)


def test_maintenance_factor_and_parts_together(tmp_path):
    fails(tmp_path, "maintenance.llmf", "not both", extra="[maintenance]\nfactor = 0.8\nllmf = 0.9")


@pytest.mark.parametrize("luminaire, key", [
    ("maintenance_factor = 1.5", "luminaires[0].maintenance_factor"),
    ("emergency = true\nemergency_factor = 0", "luminaires[0].emergency_factor")])
def test_a_luminaires_factor_outside_zero_one(tmp_path, luminaire, key):
    fails(tmp_path, key, "(0, 1]", luminaire=luminaire)


def test_emergency_factor_without_emergency(tmp_path):
    fails(tmp_path, "luminaires[0].emergency_factor", "emergency = true", luminaire="emergency_factor = 0.5")


def test_a_route_wider_than_two_metres(tmp_path):
    fails(tmp_path, "escape_routes[0].width", "2 m", luminaire="emergency = true",
          extra='[[escape_routes]]\nname = "r"\npath = [[0.5, 1], [3.5, 1]]\nwidth = 2.5')


def test_routes_without_an_emergency_luminaire(tmp_path):
    fails(tmp_path, "escape_routes", "emergency = true",
          extra='[[escape_routes]]\nname = "r"\npath = [[0.5, 1], [3.5, 1]]\nwidth = 1')


def test_a_spectrum_file_with_negative_power(tmp_path):
    fails(tmp_path, "luminaires[0].spectrum", "negative", "line 3", luminaire='spectrum = "led.csv"',
          files=[("led.csv", "nm,power\n400,0.5\n500,-0.2\n600,1\n")])


def test_a_spectrum_file_with_no_visible_range(tmp_path):
    fails(tmp_path, "luminaires[0].spectrum", "no visible range", luminaire='spectrum = "ir.csv"',
          files=[("ir.csv", "850,1\n900,2\n950,1\n")])


def test_a_missing_spectrum_file(tmp_path):
    fails(tmp_path, "luminaires[0].spectrum", "not found", luminaire='spectrum = "nope.csv"')


def test_an_unknown_spectrum_name(tmp_path):
    fails(tmp_path, "luminaires[0].spectrum", "FL13", luminaire='spectrum = "cie:FL13"')


def test_a_reflectance_spectrum_of_one_or_more(tmp_path):
    fails(tmp_path, "materials.w.spectrum", "< 1", material='spectrum = "r.csv"',
          files=[("r.csv", "400,0.5\n700,1.2\n")])


def test_spectral_bands_out_of_range(tmp_path):
    fails(tmp_path, "solve.spectral_bands", "400", extra="[solve]\nspectral_bands = 1000")


def test_a_vertical_grid_without_facing(tmp_path):
    fails(tmp_path, "grids[0].facing", extra='[[grids]]\nname = "eye"\nkind = "vertical"\nspacing = 0.5')


def test_a_vertical_grid_facing_up(tmp_path):
    fails(tmp_path, "grids[0].facing", "horizontal",
          extra='[[grids]]\nname = "eye"\nkind = "vertical"\nfacing = [0, 0.2, 1]\nspacing = 0.5')


def test_an_unknown_task_requirement(tmp_path):
    fails(tmp_path, "task_areas[0].requirements.E_x", "unknown key",
          extra='[[task_areas]]\nname = "t"\npolygon = [[1, 1], [2, 1], [2, 2], [1, 2]]\nrequirements = { E_x = 5 }')


def test_an_unknown_room_type(tmp_path):
    fails(tmp_path, "compliance.room_type", "office", extra='[compliance]\nroom_type = "garage"')
