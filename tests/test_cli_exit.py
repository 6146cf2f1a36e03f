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


def _run(tmp_path, *args):
    hook = tmp_path / "hook"
    hook.mkdir(exist_ok=True)
    marker = tmp_path / "atexit-ran"
    (hook / "sitecustomize.py").write_text(
        "import atexit\n"
        f"atexit.register(lambda: open({str(marker)!r}, 'w').write('ran'))\n")
    env = {**os.environ, "PYTHONPATH": f"{hook}{os.pathsep}{ROOT}", "RADIOSITY_CACHE": str(tmp_path / "cache")}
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
