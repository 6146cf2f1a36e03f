"""`radiosity` / ``python -m cli``: after the command the process ends at once (cli/main.py `run`:
no interpreter teardown), yet the exit code is main()'s, the output streams are flushed and the
exit handlers run (an atexit handler registered by a sitecustomize on the path writes a file)."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

ROOM = """
[materials.wall]
reflectance = 0.5
[materials.lamp]
reflectance = 0.0
emittance = 1000
[[surfaces]]
box = { min = [0, 0, 0], max = [2, 2, 2] }
material = "wall"
[[surfaces]]
polygon = [[0.5, 0.5, 1.99], [0.5, 1.5, 1.99], [1.5, 1.5, 1.99], [1.5, 0.5, 1.99]]
material = "lamp"
[solve]
preset = "draft"
backend = "raycast"
"""


def _run(tmp_path, *args, env=None):
    hook = tmp_path / "hook"
    hook.mkdir(exist_ok=True)
    marker = tmp_path / "atexit-ran"
    (hook / "sitecustomize.py").write_text(
        "import atexit\n"
        f"atexit.register(lambda: open({str(marker)!r}, 'w').write('ran'))\n")
    env = {**os.environ, "PYTHONPATH": f"{hook}{os.pathsep}{ROOT}", "RADIOSITY_CACHE": str(tmp_path / "cache"),
           **(env or {})}
    res = subprocess.run([sys.executable, "-m", "cli", *map(str, args)], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=600)
    return res, marker


def test_solve_exits_zero_with_its_output_flushed_and_exit_handlers_run(tmp_path):
    scene = tmp_path / "room.toml"
    scene.write_text(ROOM)
    res, marker = _run(tmp_path, "solve", scene, "-o", tmp_path / "out")
    assert res.returncode == 0, res.stderr
    assert "solution.vtp" in res.stdout + res.stderr  # the last progress line reached the pipe
    assert marker.read_text() == "ran"
    assert (tmp_path / "out" / "summary.json").is_file()


def test_bad_input_keeps_exit_code_2_and_one_line(tmp_path):
    res, marker = _run(tmp_path, "analyze", tmp_path / "missing.toml", "-o", tmp_path / "out")
    assert res.returncode == 2
    lines = [l for l in res.stderr.splitlines() if l.strip()]
    assert len(lines) == 1 and lines[0].startswith("radiosity: error:") and "missing.toml" in lines[0]
    assert marker.read_text() == "ran"


GRID = """
[[grids]]
name = "floor"
origin = [0.25, 0.25, 0.8]
u = [1.5, 0, 0]
v = [0, 1.5, 0]
spacing = 0.25
"""


def test_analyze_with_the_figure_process_writes_what_it_writes_without(tmp_path):
    """The heat maps drawn by the helper process (RADIOSITY_FIGURE_PROCESS=on) against this
    process (off): the same files, the same PNG bytes, no temporary left, exit handlers run; bad
    input with the helper started still exits 2 with one line."""
    scene = tmp_path / "room.toml"
    scene.write_text(ROOM + GRID)
    files = {}
    for mode in ("on", "off"):
        res, marker = _run(tmp_path, "analyze", scene, "-o", tmp_path / mode, env={"RADIOSITY_FIGURE_PROCESS": mode})
        assert res.returncode == 0, res.stderr
        assert marker.read_text() == "ran"
        marker.unlink()
        files[mode] = sorted(str(p.relative_to(tmp_path / mode)) for p in (tmp_path / mode).rglob("*") if p.is_file())
    assert files["on"] == files["off"] and "grids/floor.png" in files["on"]
    assert (tmp_path / "on/grids/floor.png").read_bytes() == (tmp_path / "off/grids/floor.png").read_bytes()
    res, marker = _run(tmp_path, "analyze", tmp_path / "missing.toml", "-o", tmp_path / "bad",
                       env={"RADIOSITY_FIGURE_PROCESS": "on"})
    assert res.returncode == 2
    assert [l for l in res.stderr.splitlines() if l.strip()] == [
        f"radiosity: error: {tmp_path / 'missing.toml'}: scene file not found"]
