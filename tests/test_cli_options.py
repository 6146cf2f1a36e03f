"""Every option the README names is accepted by each command it is listed for, does what the
README says (``analyze --no-cache`` solves afresh), and ``--help`` describes every option."""

import argparse
import json
import re

import pytest

from cli.main import build_parser as cli_parser  # the parser under test
from conftest import ROOT, run_cli

README = ROOT / "README.md"


def _readme_options() -> dict[str, list[tuple[str, str | None]]]:
    """command -> [(option, example value or None)] from the README's "Commands" table and its
    "Options of `solve` and `analyze`" paragraph."""
    text = README.read_text()
    start = text.index("## Commands")
    section = text[start:text.index("\n## ", start + 1)]
    out: dict[str, list] = {}
    token = re.compile(r"(?<![\w-])(--?[a-z][\w-]*)(?:[ =]((?!-)[^\s\]\[|`]+(?:\|[^\s\]\[|`]+)*))?")
    for row in re.findall(r"^\| `radiosity (\w+) ([^`]*)` \|", section, flags=re.M):
        command, usage = row
        out.setdefault(command, []).extend(token.findall(usage.replace("\\|", " ")))
    para = section[section.index("Options of `solve` and `analyze`"):]
    para = para[:para.index("Exit codes")]
    shared = [m for m in re.findall(r"`([^`]+)`", para) if m.startswith("-")]
    assert len(shared) >= 10, shared   # the README paragraph was found and parsed
    for command in ("solve", "analyze"):
        for item in shared:
            out.setdefault(command, []).extend(token.findall(item))
    return {c: [(o, v or None) for o, v in opts] for c, opts in out.items()}


def _value(placeholder: str | None, action) -> list[str]:
    if action.nargs == 0:
        return []
    if action.choices:
        choice = placeholder.split("|")[0] if placeholder else None
        return [str(choice if choice in map(str, action.choices) else list(action.choices)[0])]
    if action.type in (int, float):
        return ["2"]
    return [placeholder or "x"]


def _subparsers(parser):
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return sub.choices


POSITIONAL = {"solve": ["s.toml"], "analyze": ["s.toml"], "batch": ["a.toml", "b.toml"],
              "render": ["s.toml"], "view": ["s.toml"], "export": ["out"],
              "annual": ["s.toml", "--weather", "w.epw"], "report": ["out"]}


def test_readme_lists_options_for_every_command():
    opts = _readme_options()
    assert set(opts) == set(POSITIONAL), sorted(opts)
    for command in ("solve", "analyze"):
        names = {o for o, _ in opts[command]}
        assert {"--preset", "--backend", "--method", "--hemicube", "--rays", "--workers",
                "--scheduler", "--no-cache", "--json", "-q"} <= names, names
    assert ("--dim", "NAME=F") in opts["analyze"]


@pytest.mark.parametrize("command", sorted(POSITIONAL))
def test_every_readme_option_is_accepted(command):
    """Parse COMMAND POSITIONAL -o out OPTION VALUE for each option the README lists for it."""
    parser = cli_parser()
    sub = _subparsers(parser)[command]
    actions = {s: a for a in sub._actions for s in a.option_strings}
    for option, placeholder in _readme_options()[command]:
        assert option in actions, f"README lists {option} for `{command}`; the parser lacks it"
        argv = [command, *POSITIONAL[command]]
        if option not in ("-o", "--out"):
            argv += ["-o", "out"]
        argv += [option, *_value(placeholder, actions[option])]
        args = parser.parse_args(argv)
        dest = actions[option].dest
        assert getattr(args, dest) not in (None, False, []), (argv, dest)


def test_help_describes_every_option():
    parser = cli_parser()
    for action in parser._actions:
        assert action.help, action
    for name, sub in _subparsers(parser).items():
        for action in sub._actions:
            assert action.help and action.help.strip(), f"{name}: {action.option_strings or action.dest}"
    proc = run_cli("analyze", "--help")
    assert proc.returncode == 0 and "--no-cache" in proc.stdout and "--subdivision-threshold" in proc.stdout


ROOM = """
[materials.wall]
reflectance = 0.6
[materials.lamp]
reflectance = 0.8
emittance = 1000
[[surfaces]]
box = { min = [0, 0, 0], max = [3, 2, 2.5] }
material = "wall"
[[surfaces]]
polygon = [[1, 0.5, 2.49], [1, 1.5, 2.49], [2, 1.5, 2.49], [2, 0.5, 2.49]]
material = "lamp"
[[grids]]
name = "floor"
origin = [0.5, 0.5, 0.8]
u = [2, 0, 0]
v = [0, 1, 0]
spacing = 0.5
[solve]
preset = "draft"
"""


def test_analyze_no_cache_solves_afresh(tmp_path):
    scene = tmp_path / "room.toml"
    scene.write_text(ROOM)
    out = tmp_path / "out"
    env = {"RADIOSITY_CACHE": str(tmp_path / "cache")}
    first = run_cli("analyze", scene, "-o", out, "--json", env=env)
    assert first.returncode == 0, first.stderr
    again = run_cli("analyze", scene, "-o", out, "--json", env=env)
    assert json.loads(again.stdout)["solution_reused"] is True   # the default reuses OUT
    fresh = run_cli("analyze", scene, "-o", out, "--json", "--no-cache", env=env)
    assert fresh.returncode == 0, fresh.stderr
    report = json.loads(fresh.stdout)
    assert report["solution_reused"] is False
    summary = json.loads((out / "summary.json").read_text())
    assert summary["form_factors"]["cached"] is False           # the cache was not read
    assert report["grids"]["floor"]["E_avg"] == pytest.approx(
        json.loads(first.stdout)["grids"]["floor"]["E_avg"], rel=1e-6)


def test_subdivision_threshold_zero_is_off(tmp_path):
    """`subdivision_threshold = 0` ("off" in the README) is accepted in [solve] and on the
    command line; it overrides a preset (fine) or scene value that turns refinement on."""
    scene = tmp_path / "room.toml"
    scene.write_text(ROOM.replace('preset = "draft"', 'preset = "draft"\nsubdivision_threshold = 0'))
    out = tmp_path / "a"
    proc = run_cli("solve", scene, "-o", out, "-q")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "summary.json").read_text())["settings"]["subdivision_threshold"] == 0
    scene.write_text(ROOM.replace('preset = "draft"', 'preset = "draft"\nsubdivision_threshold = 0.2'))
    out = tmp_path / "b"
    proc = run_cli("solve", scene, "-o", out, "-q", "--subdivision-threshold", "0")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "summary.json").read_text())["settings"]["subdivision_threshold"] == 0
    proc = run_cli("solve", scene, "-o", tmp_path / "c", "-q", "--subdivision-threshold", "-1")
    assert proc.returncode == 2 and "subdivision_threshold" in proc.stderr, proc.stderr
    scene.write_text(ROOM.replace('preset = "draft"', 'preset = "draft"\nsubdivision_threshold = -0.1'))
    proc = run_cli("solve", scene, "-o", tmp_path / "d", "-q")
    assert proc.returncode == 2 and "solve.subdivision_threshold" in proc.stderr, proc.stderr
