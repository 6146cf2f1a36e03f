"""The lighting report (`radiosity report`, `analyze --report`): the PDF's sections read back with
pypdf, the HTML page rendered by a real headless browser (every image decoded, the plan's
colours on screen), and EN 12464-1 pass/fail against the grid's statistics."""

from __future__ import annotations

import base64
import io
import json
import re
import shutil
import subprocess

import numpy as np
import pytest

from conftest import run_cli

SCENE = """[scene]
name = "Report room"
[materials.wall]
reflectance = 0.6
[materials.table]
reflectance = 0.4
[[surfaces]]
box = { min = [0, 0, 0], max = [4, 3, 2.8] }
material = "wall"
[[surfaces]]
box = { min = [2.4, 1.0, 0], max = [3.4, 2.0, 0.75] }
material = "table"
facing = "outward"
[[luminaires]]
name = "lamp-a"
position = [1.0, 1.5, 2.7]
intensity = 400
[[luminaires]]
name = "lamp-b"
position = [3.0, 1.5, 2.7]
intensity = 200
[[grids]]
name = "workplane"
height = 0.8
spacing = 0.25
margin = 0.25
required = { E_m = 100, U_o = 0.99 }
[solve]
preset = "draft"
"""


@pytest.fixture(scope="module")
def analyzed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("report")
    (tmp / "scene.toml").write_text(SCENE)
    done = run_cli("analyze", tmp / "scene.toml", "-o", tmp / "out", "--report", tmp / "out" / "report.html")
    assert done.returncode == 0, done.stderr
    return tmp


def test_pdf_has_every_section(analyzed):
    pypdf = pytest.importorskip("pypdf")
    done = run_cli("report", analyzed / "out", "-o", analyzed / "report.pdf")
    assert done.returncode == 0, done.stderr
    reader = pypdf.PdfReader(str(analyzed / "report.pdf"))
    text = "\n".join(p.extract_text() for p in reader.pages)
    for heading in ("Cover", "Luminaire schedule", "Grid: workplane", "EN 12464-1", "Surfaces"):
        assert heading in text, heading
    for name in ("lamp-a", "lamp-b"):
        assert name in text
    st = json.loads((analyzed / "out" / "report.json").read_text())["grids"]["workplane"]
    assert f"{st['E_avg']:.0f}" in text and f"{st['U0']:.2f}" in text
    assert any(len(page.images) for page in reader.pages)  # the plan is in the PDF


def test_en12464_rows_follow_the_statistics(analyzed):
    """E_m = 100 lx is met, U_o = 0.99 is not (a room lit from two points is not that uniform)."""
    from radiosity.results.report.content import gather

    c = gather(analyzed / "out")
    rows = {r[0]: r for r in c.grids[0].requirement}
    st = c.grids[0].stats
    assert rows["Maintained illuminance E_m (lx)"][3] is (st["E_avg"] >= 100) is True
    assert rows["Uniformity U_o"][3] is (st["U0"] >= 0.99) is False
    flux = {r["name"]: r["flux"] for r in c.luminaires}
    assert flux["lamp-a"] == pytest.approx(4 * np.pi * 400, rel=1e-6)


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")


def _chromium(*args):
    return subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                           "--force-device-scale-factor=1", *args], capture_output=True, text=True, timeout=120)


@pytest.mark.skipif(CHROMIUM is None, reason="needs a headless chromium (.ci/run installs Debian's)")
def test_html_renders_in_a_browser_with_the_plans_colours(analyzed):
    from PIL import Image

    page = analyzed / "out" / "report.html"
    html = page.read_text()
    assert "src=\"http" not in html and "href=\"http" not in html  # self-contained
    dom = _chromium("--virtual-time-budget=5000", "--dump-dom", page.as_uri()).stdout
    m = re.search(r'data-images-loaded="(\d+)" data-images-total="(\d+)"', dom)
    assert m and int(m.group(1)) == int(m.group(2)) >= 1
    shot = analyzed / "shot.png"
    _chromium("--window-size=1100,2600", f"--screenshot={shot}", page.as_uri())
    screen = np.asarray(Image.open(shot).convert("RGB"), dtype=np.int16)
    plan = np.asarray(Image.open(io.BytesIO(base64.b64decode(
        re.search(r'alt="plan of workplane"[^>]*src="data:image/png;base64,([^"]+)"', html).group(1)))).convert("RGB"),
        dtype=np.int16)
    # the map's colours: the lowest and the highest of its bands from E_min to E_max take the
    # colour map's colour at their middle; the plan shows them (map and colour bar), so must
    # the screen, at the image's own size
    import matplotlib

    from radiosity.results.report.figures import CMAP, FILL_LEVELS

    cmap = matplotlib.colormaps[CMAP]
    for level in (0.5 / FILL_LEVELS, 1 - 0.5 / FILL_LEVELS):
        colour = np.array(cmap(level)[:3]) * 255
        in_plan = int(np.all(np.abs(plan - colour) <= 6, axis=-1).sum())
        on_screen = int(np.all(np.abs(screen - colour) <= 6, axis=-1).sum())
        assert in_plan > 50, level
        assert on_screen >= 0.9 * in_plan, (level, in_plan, on_screen)


def test_report_of_a_folder_without_analysis_is_exit_2(tmp_path):
    done = run_cli("report", tmp_path, "-o", tmp_path / "r.html")
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and "summary.json" in done.stderr
