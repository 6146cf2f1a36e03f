"""The output set of a command (solution.vtp + solution.npz + summary.json) is replaced as a set:
every member carries one run id, a failing writer replaces nothing, and a reader refuses a new
solution with an old summary."""

import json

import numpy as np
import pytest

from radiosity.scene.errors import InputError
from radiosity.pipeline import solve_scene, write_solution
from radiosity.results.solution import Solution
from radiosity.scene.load import load_scene

ROOM = """
[materials.wall]
reflectance = 0.5
[materials.lamp]
reflectance = 0.0
emittance = {emittance}
[[surfaces]]
box = {{ min = [0, 0, 0], max = [2, 2, 2] }}
material = "wall"
[[surfaces]]
polygon = [[0.5, 0.5, 1.99], [0.5, 1.5, 1.99], [1.5, 1.5, 1.99], [1.5, 0.5, 1.99]]
material = "lamp"
[solve]
preset = "draft"
backend = "raycast"
"""


def _solve(write_scene, emittance):
    scene = load_scene(write_scene(ROOM.format(emittance=emittance), name=f"room{emittance}.toml"))
    return solve_scene(scene)


def _run_ids(out):
    import pyvista as pv

    with np.load(out / "solution.npz") as data:
        npz = str(data["run_id"])
    summary = json.loads((out / "summary.json").read_text())["run_id"]
    vtp = str(pv.read(out / "solution.vtp").field_data["run_id"][0])
    return npz, summary, vtp


def test_the_three_files_carry_one_run_id(write_scene, tmp_path):
    out = tmp_path / "out"
    write_solution(_solve(write_scene, 1000), out)
    first = _run_ids(out)
    assert first[0] == first[1] == first[2]
    write_solution(_solve(write_scene, 2000), out)
    second = _run_ids(out)
    assert second[0] == second[1] == second[2] != first[0]
    assert not list(out.glob(".staging-*")), "the staging folder is left behind"


def test_a_failing_writer_replaces_nothing(write_scene, tmp_path, monkeypatch):
    out = tmp_path / "out"
    write_solution(_solve(write_scene, 1000), out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    new = _solve(write_scene, 2000)

    original = Solution.writers

    def broken(self, run_id):
        def fail(tmp):
            raise OSError("disk full")
        return {**original(self, run_id), "summary.json": fail}

    monkeypatch.setattr(Solution, "writers", broken)
    with pytest.raises(OSError, match="disk full"):
        write_solution(new, out)
    after = {p.name: p.read_bytes() for p in out.iterdir()}
    assert after == before  # the vtp and npz written before the failure were not put in place
    old = Solution.load(out)
    assert old.emittance.max() == pytest.approx(1000)


def test_a_reader_refuses_a_new_solution_with_an_old_summary(write_scene, tmp_path, monkeypatch):
    out_a, out_b = tmp_path / "a", tmp_path / "b"
    write_solution(_solve(write_scene, 1000), out_a)
    write_solution(_solve(write_scene, 2000), out_b)
    (out_b / "summary.json").write_bytes((out_a / "summary.json").read_bytes())
    monkeypatch.setattr("radiosity.results.solution.LOAD_RETRY_SECONDS", 0.0)
    with pytest.raises(InputError, match="run_id"):
        Solution.load(out_b)
    assert Solution.load(out_a).emittance.max() == pytest.approx(1000)
