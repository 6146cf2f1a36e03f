"""The documentation is the tool's: docs/ builds strictly with mkdocs, every scene key the loader
accepts is in docs/scene-file.md, every output name the writers produce is in docs/outputs.md,
the Python session of docs/api.md runs, and the README stays a page that points only inside
the repository.

How the scene keys are collected (from the code, not from a list written here):

1. Statically, from the source of the scene readers (every module of `radiosity/scene/` except
   `photometry/`, which tokenizes IES and EULUMDAT files, not TOML): a *table variable* is a name
   some Table method (`raw`, `has`, `string`, `number`, `vector`, `color`, `sub`, `error`) is
   called on in that function; a key is a string literal given as such a call's first argument,
   or given right after a table variable to any other call (``_factor(t, "maintenance_factor")``,
   ``_band(t, "surrounding", ...)``, ``_missing(t, "u")``). A key read through a variable
   (``for key in SOLVE_KEYS``) is not a literal: such call sites are listed too.
2. Dynamically, by recording every key a `Table` is asked for (`raw` and `has`, which every
   typed read goes through) with the table's path (indices dropped, the user's names in a
   `Table.names` table shown as NAME), while loading every sample room and the scenes below,
   which between them hold every table the loader reads.
3. The guard: every call site of step 1 that reads a key through a variable must have run in
   step 2, so a table or a loop that no scene exercises fails the test, naming its line (add it
   to a scene here), instead of being missed.

Every key of step 2 must appear as ```key``` in the section of docs/scene-file.md whose heading
names its top-level table (``[materials.NAME]``, ``[[surfaces]]``; a top-level table must have
such a section); every literal of step 1 must appear as ```key``` somewhere in that page (or be
a table with a section of its own).
"""

from __future__ import annotations

import ast
import json
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT

DOCS = ROOT / "docs"
TABLE_METHODS = {"raw", "has", "string", "number", "vector", "color", "sub", "error"}
READ_METHODS = {"raw", "has", "string", "number", "vector", "color"}


# --- the scene keys --------------------------------------------------------------------------


def _reader_modules():
    scene = ROOT / "radiosity" / "scene"
    return [f for f in sorted(scene.rglob("*.py"))
            if f.name != "table.py" and "photometry" not in f.relative_to(scene).parts]


def static_keys():
    """({literal key: [(file, line)]}, [(file, line, source)] of reads through a variable)."""
    literal, variable = {}, []
    for f in _reader_modules():
        tree = ast.parse(f.read_text())
        rel = str(f.relative_to(ROOT))
        for fn in [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]:
            calls = [n for n in ast.walk(fn) if isinstance(n, ast.Call)]
            tables = {c.func.value.id for c in calls if isinstance(c.func, ast.Attribute)
                      and c.func.attr in TABLE_METHODS and isinstance(c.func.value, ast.Name)}
            for c in calls:
                on_table = (isinstance(c.func, ast.Attribute) and c.func.attr in TABLE_METHODS
                            and isinstance(c.func.value, ast.Name) and c.func.value.id in tables)
                if on_table and c.args:
                    a = c.args[0]
                    if isinstance(a, ast.Constant) and isinstance(a.value, str):
                        literal.setdefault(a.value, []).append((rel, c.lineno))
                    elif c.func.attr in READ_METHODS:
                        variable.append((rel, c.lineno, ast.unparse(c)))
                for prev, a in zip(c.args, c.args[1:]):
                    if (isinstance(prev, ast.Name) and prev.id in tables and isinstance(a, ast.Constant)
                            and isinstance(a.value, str)):
                        literal.setdefault(a.value, []).append((rel, c.lineno))
    return literal, sorted(set(variable))


def _scene_files(tmp: Path) -> list[Path]:
    """The sample rooms and the scenes below, written into ``tmp``."""
    (tmp / "room.rad").write_text(textwrap.dedent("""
        void plastic grey 0 0 5 0.5 0.5 0.5 0 0
        grey polygon shelf 0 0 12  1 1 1  2 1 1  2 2 1  1 2 1
    """))
    (tmp / "blue.csv").write_text("nm,reflectance\n380,0.6\n480,0.6\n560,0.2\n780,0.1\n")
    office = ROOT / "sample_rooms" / "office"
    paths = sorted((ROOT / "sample_rooms").glob("*/*.toml"))
    for name, text in SCENES.items():
        p = tmp / f"{name}.toml"
        p.write_text(textwrap.dedent(text).replace("OFFICE", str(office)))
        paths.append(p)
    return paths


#: scenes that, with the sample rooms, hold every table and loop the loader has (step 3 of the
#: module docstring checks that they do)
SCENES = {
    "every_table": """
        [scene]
        name = "every table"
        length_unit = "m"
        up = [0, 0, 1]
        [materials.wall]
        reflectance = 0.6
        [materials.blue]
        spectrum = "blue.csv"
        [materials.glass]
        transmittance = 0.9
        ior = 1.52
        [materials.lamp]
        reflectance = 0.5
        emittance = 100
        [materials.mirror]
        reflectance = 0.05
        specular = 0.9
        roughness = 0.05
        [[surfaces]]
        name = "room"
        box = { min = [0, 0, 0], max = [6, 4, 3] }
        material = "wall"
        [[surfaces]]
        name = "furniture"
        mesh = "OFFICE/furniture.obj"
        materials = { desk = "blue" }
        material = "wall"
        flip = false
        motion = [0, 0, 0]
        [[surfaces]]
        radiance = "room.rad"
        materials = { grey = "wall" }
        skip = ["brightfunc"]
        [[surfaces]]
        name = "pane"
        polygon = [[5.99, 1, 1], [5.99, 1, 2], [5.99, 2, 2], [5.99, 2, 1]]
        material = "glass"
        [[luminaires]]
        name = "down"
        photometry = "OFFICE/downlight.ies"
        position = [2, 2, 2.9]
        aim = [0, 0, -1]
        rotation = 0
        dimming = 1.0
        color = [1, 1, 1]
        luminous_size = [0.2, 0.2]
        maintenance_factor = 0.8
        emergency = true
        emergency_factor = 0.5
        spectrum = "cie:FL12"
        [[luminaires]]
        name = "bulb"
        position = [4, 2, 2.5]
        intensity = 100
        [[grids]]
        name = "workplane"
        height = 0.8
        spacing = 0.5
        margin = 0.5
        required = { E_m = 300, U_o = 0.4 }
        UGR_L = 19
        [[grids]]
        name = "eye"
        kind = "vertical"
        facing = [1, 0, 0]
        spacing = 1.0
        melanopic_edi = 150
        melanopic_share = 0.75
        [[grids]]
        name = "cyl"
        kind = "cylindrical"
        spacing = 1.0
        [[grids]]
        name = "board"
        origin = [0.01, 1, 1]
        u = [0, 2, 0]
        v = [0, 0, 1]
        spacing = 0.25
        [[views]]
        name = "entrance"
        eye = [0.5, 0.5, 1.6]
        look_at = [5, 3, 1]
        up = [0, 0, 1]
        fov = 60
        resolution = [64, 36]
        aperture = 0.0
        focus_distance = 4.0
        samples = 4
        shutter = { open = 0, close = 1, function = "box" }
        [solve]
        preset = "draft"
        hemicube = 64
        tolerance = 1e-3
        subdivision_threshold = 0
        [photons]
        global = 1000
        caustic = 1000
        volume = 1000
        k = 20
        gather = 4
        max_radius = 0.5
        shadow_photons = false
        [medium]
        sigma_a = 0.01
        sigma_s = 0.02
        g = 0.3
        box = { min = [0, 0, 0], max = [6, 4, 3] }
        [site]
        latitude = 52.5
        longitude = 13.4
        timezone = 1
        north = 0
        ground_reflectance = 0.2
        time = "2026-06-21T12:00"
        [sky]
        model = "cie"
        type = 12
        horizontal_illuminance = 10000
        cct = 6504
        [sun]
        direct_normal_illuminance = 80000
        [maintenance]
        llmf = 0.9
        lsf = 1.0
        lmf = 0.9
        rsmf = 0.95
        [compliance]
        room_type = "office"
        walls = ["room"]
        ceilings = ["room"]
        [[task_areas]]
        name = "desk"
        origin = [1, 1, 0.8]
        u = [1.4, 0, 0]
        v = [0, 0.7, 0]
        spacing = 0.2
        posture = "seated"
        requirements = { E_m = 500, U_o = 0.6, UGR_L = 19, R_a = 80, E_z = 150, modelling = [0.3, 0.6] }
        surrounding = { E_m = 300, U_o = 0.4, width = 0.5 }
        background = { E_m = 100, U_o = 0.1, width = 3 }
        [[task_areas]]
        name = "bench"
        polygon = [[3, 1], [4, 1], [4, 2], [3, 2]]
        height = 0.9
        requirements = { E_m = 300, modelling = 0.3 }
        [[escape_routes]]
        name = "way out"
        path = [[0.5, 2], [5.5, 2]]
        width = 1.0
        spacing = 0.2
        requirements = { E_min = 1, ratio = 40 }
        [[open_areas]]
        name = "hall"
        polygon = [[0.5, 0.5], [5.5, 0.5], [5.5, 3.5], [0.5, 3.5]]
        border = 0.5
        spacing = 0.5
        requirements = { E_min = 0.5, ratio = 40 }
    """,
    "solve_keys": """
        [materials.wall]
        reflectance = 0.5
        emittance = 10
        [[surfaces]]
        box = { min = [0, 0, 0], max = [2, 2, 2] }
        material = "wall"
        facing = "inward"
        [solve]
        preset = "balanced"
        max_patch_area = 0.5
        max_element_area = 0.1
        rays = 256
        backend = "auto"
        method = "gauss-seidel"
        max_sweeps = 100
        specular_depth = 2
        specular_threshold = 1e-3
        min_element_area = 0.01
        max_elements = 10000
        max_subdivision_depth = 2
        map_texel = 0.05
        spectral_bands = 8
        [maintenance]
        factor = 0.8
        [sky]
        model = "uniform"
    """,
}


class _Recorder:
    """Every key a `radiosity.scene.table.Table` is asked for, while loading scenes."""

    def __init__(self):
        self.keys = set()     # (table path, key): path with indices dropped, user names as NAME
        self.sites = set()    # (file, line) of the readers' calls that asked
        self.named = {}       # path -> set of the user's names of a Table.names table

    def schema(self, key: str) -> str:
        path = re.sub(r"\[\d+\]", "", key or "")
        parts = path.split(".") if path else []
        for i in range(1, len(parts)):
            if parts[i] in self.named.get(".".join(parts[:i]), ()):
                parts[i] = "NAME"
        return ".".join(parts)

    def install(self, monkeypatch):
        from radiosity.scene import table

        rec = self
        raw, has, names = table.Table.raw, table.Table.has, table.Table.names

        def site():  # the first frame outside table.py and this recorder: the reader's call
            f = sys._getframe(1)
            while f is not None and f.f_code.co_filename in (table.__file__, __file__):
                f = f.f_back
            return (str(Path(f.f_code.co_filename).resolve().relative_to(ROOT)), f.f_lineno)

        def note(self, name):
            rec.sites.add(site())
            if not self.named:
                rec.keys.add((rec.schema(self.key), name))

        def raw_(self, name, default=None):
            note(self, name)
            return raw(self, name, default)

        def has_(self, name):
            note(self, name)
            return has(self, name)

        def names_(self):
            out = names(self)
            rec.named.setdefault(re.sub(r"\[\d+\]", "", self.key), set()).update(out)
            return out

        monkeypatch.setattr(table.Table, "raw", raw_)
        monkeypatch.setattr(table.Table, "has", has_)
        monkeypatch.setattr(table.Table, "names", names_)


@pytest.fixture(scope="module")
def scene_keys(tmp_path_factory):
    from radiosity.scene.load import load_scene

    tmp = tmp_path_factory.mktemp("scene-keys")
    rec = _Recorder()
    with pytest.MonkeyPatch.context() as mp:
        rec.install(mp)
        for path in _scene_files(tmp):
            load_scene(path)
    return rec


def _sections(text: str) -> list[tuple[str, str]]:
    """[(heading, body)] of a markdown page: each heading with the text up to the next heading of
    the same or a higher level."""
    heads = [(m.start(), len(m.group(1)), m.group(2)) for m in re.finditer(r"^(#{1,6}) (.+)$", text, re.M)]
    out = []
    for i, (pos, level, title) in enumerate(heads):
        end = next((p for p, l, _ in heads[i + 1:] if l <= level), len(text))
        out.append((title, text[pos:end]))
    return out


def _table_section(sections, table: str) -> str | None:
    """The section whose heading names ``[table]``, ``[[table]]`` or ``[table.NAME]``."""
    for title, body in sections:
        if re.search(rf"\[\[?{re.escape(table)}(\.NAME)?\]\]?", title):
            return body
    return None


def test_static_key_scan_finds_the_readers_and_their_loops():
    """The static scan sees literal keys in every reader and the loops over key constants (a
    check of the scan itself: it would otherwise pass by finding nothing)."""
    literal, variable = static_keys()
    for key in ("length_unit", "reflectance", "photometry", "spacing", "sigma_s", "latitude",
                "maintenance_factor", "surrounding", "u", "room_type", "skip", "storey"):
        assert key in literal, key
    sources = " ".join(s for _, _, s in variable)
    assert "t.has(key)" in sources and "table.raw(name)" in sources and "mapping.string(k)" in sources


def test_every_read_through_a_variable_ran(scene_keys):
    """Step 3: each reader call that reads a key through a variable ran while the scenes loaded."""
    _, variable = static_keys()
    missed = [f"{f}:{line}: {src}" for f, line, src in variable if (f, line) not in scene_keys.sites]
    assert not missed, "no scene of tests/test_docs.py exercises: " + "; ".join(missed)


def test_every_scene_key_is_in_the_scene_file_page(scene_keys):
    text = (DOCS / "scene-file.md").read_text()
    sections = _sections(text)
    missing = []
    for path, key in sorted(scene_keys.keys):
        table = (path.split(".")[0] if path else key)
        if not path:   # a top-level table: its own section
            if _table_section(sections, key) is None:
                missing.append(f"[{key}] (no section)")
            continue
        body = _table_section(sections, table)
        if body is None:
            missing.append(f"[{table}] (no section)")
        elif f"`{key}`" not in body:
            missing.append(f"{path}.{key}")
    literal, _ = static_keys()
    missing += [f"{key} (read at {where[0][0]}:{where[0][1]})" for key, where in sorted(literal.items())
                if f"`{key}`" not in text and _table_section(sections, key) is None]
    assert not missing, "docs/scene-file.md lacks: " + ", ".join(sorted(set(missing)))


def test_scene_key_recorder_records_paths_and_leaves_names_out(scene_keys):
    """The recorder itself: keys under their table's path, the user's names (materials, a mesh's
    renaming table) as NAME and not as keys."""
    keys = scene_keys.keys
    assert ("materials.NAME", "reflectance") in keys and ("surfaces.box", "min") in keys
    assert ("views.shutter", "function") in keys and ("", "escape_routes") in keys
    assert not any(k in ("wall", "desk", "grey") for _, k in keys)


# --- the output names ------------------------------------------------------------------------


def _json_keys(data, out: set, names: set) -> None:
    """Every key of a JSON document, recursively (through lists too), the user's names left out."""
    if isinstance(data, dict):
        for k, v in data.items():
            if k not in names:
                out.add(k)
            _json_keys(v, out, names)
    elif isinstance(data, list):
        for v in data:
            _json_keys(v, out, names)


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """{file kind: the names its writers produced}, from real runs through the Python API (draft,
    no cache): the daylit office (a sky, a view, a grid; adaptive rounds on), the scene with every
    table (the standards: maintenance, task areas, cylindrical and vertical grids, an escape
    route, an open area, spectra; a what-if dimming), the glass lobby (illumination maps, beams),
    the corridor on the hemicube (Wallace's passes; left out where no GL context can be made),
    the annual run, and the batch writer's columns."""
    import radiosity
    from radiosity.batch import COLUMNS

    tmp = tmp_path_factory.mktemp("outputs")
    _scene_files(tmp)
    rooms = ROOT / "sample_rooms"
    out = tmp / "out"
    runs = [
        lambda: radiosity.analyze(rooms / "daylit_office" / "scene.toml", out / "daylit", preset="draft",
                                  cache=False, subdivision_threshold=0.3),
        lambda: radiosity.analyze(tmp / "every_table.toml", out / "every", preset="draft", cache=False,
                                  dim={"bulb": 0.5}),
        lambda: radiosity.analyze(rooms / "glass_lobby" / "scene.toml", out / "lobby", preset="draft",
                                  cache=False, stills=False),
        lambda: radiosity.annual(rooms / "daylit_office" / "scene.toml",
                                 rooms / "weather" / "greensboro_nc_723170_tmy3.epw.gz", out / "annual",
                                 preset="draft", sky_rays=16, point_rays=64, cache=False),
    ]
    for run in runs:
        run()
    try:
        radiosity.solve(rooms / "corridor_mirror" / "scene.toml", out / "hemicube", preset="draft",
                        backend="hemicube", cache=False)
    except radiosity.InputError:  # no GL context on this machine: the hemicube's keys go unchecked
        pass
    names = set()
    for path in [rooms / "daylit_office" / "scene.toml", tmp / "every_table.toml",
                 rooms / "glass_lobby" / "scene.toml", rooms / "corridor_mirror" / "scene.toml"]:
        scene = radiosity.load_scene(path)
        for items in (scene.grids, scene.views, scene.luminaires, scene.task_areas, scene.escape_routes,
                      scene.open_areas, scene.materials):
            names |= {x.name for x in items}
        names |= {s.label for s in scene.surfaces}
        # the tabular UGR's luminaire types are named by their photometry files (or intensities)
        names |= {x.photometry.name for x in scene.luminaires if x.photometry is not None}
        names |= {f"{float(x.intensity):g} cd" for x in scene.luminaires if x.intensity is not None}
    import pyvista as pv

    kinds = {}
    for f in sorted(out.rglob("*")):
        if f.suffix == ".json":
            _json_keys(json.loads(f.read_text()), kinds.setdefault(f.name, set()), names)
        elif f.suffix == ".csv":
            kinds.setdefault(f"{f.parent.name}/NAME.csv", set()).update(f.read_text().splitlines()[0].split(","))
        elif f.suffix == ".npz":
            with np.load(f) as data:
                kinds.setdefault(f.name, set()).update(re.sub(r"^\d+_", "N_", k) for k in data.files)
        elif f.suffix == ".vtp":
            mesh = pv.read(f)
            kinds.setdefault(f.name, set()).update(list(mesh.cell_data) + list(mesh.point_data)
                                                   + list(mesh.field_data))
    kinds["batch.csv"] = set(COLUMNS)
    return kinds


def _spans(text: str) -> set:
    """The word tokens inside the page's backtick spans (`views.NAME.still` gives views, NAME,
    still)."""
    return {tok for span in re.findall(r"`([^`]+)`", text) for tok in re.split(r"[^\w]+", span) if tok}


def test_the_runs_wrote_every_kind_of_file(written):
    """A check of the collection itself: every file kind the page documents was written."""
    expected = {"solution.vtp", "solution.npz", "summary.json", "report.json", "caustics.vtp",
                "illumination_maps.vtp", "illumination_maps.npz", "grids/NAME.csv", "annual/NAME.csv",
                "batch.csv"}
    assert expected <= set(written), sorted(set(written))
    assert {"DF_avg", "UGR", "DGP", "compliance", "E_min_band", "EDI_avg", "E_z_avg", "sDA",
            "rounds"} <= written["report.json"] | written["summary.json"]


def test_every_output_name_is_in_the_outputs_page(written):
    sections = _sections((DOCS / "outputs.md").read_text())
    missing = []
    for kind, found in sorted(written.items()):
        body = "".join(b for title, b in sections if kind in title)
        if not body:
            missing.append(f"{kind} (no section)")
            continue
        tokens = _spans(body)
        missing += [f"{kind}: {name}" for name in sorted(found) if name not in tokens]
    assert not missing, "docs/outputs.md lacks: " + ", ".join(missing)


# --- the Python API's session ----------------------------------------------------------------


def test_the_api_session_of_the_docs_runs(tmp_path, monkeypatch):
    """docs/api.md's python blocks, run in order in one namespace (matplotlib's Agg backend, the
    office at the draft preset, as the page has it), in a folder where `sample_rooms` is the
    repository's. Then what the session printed is checked against independent figures: the
    Report's arrays (read back from the CSVs) against report.json's statistics (computed from
    the grid's own arrays in memory), and the what-if dimming against superposition (light is
    linear: the office dimmed to half of downlight-1 is the whole office less half of
    downlight-1 alone, point by point)."""
    import matplotlib

    matplotlib.use("Agg")
    import radiosity

    (tmp_path / "sample_rooms").symlink_to(ROOT / "sample_rooms")
    monkeypatch.chdir(tmp_path)
    blocks = re.findall(r"```python\n(.*?)```", (DOCS / "api.md").read_text(), re.S)
    assert len(blocks) >= 6
    ns: dict = {}
    for block in blocks:
        exec(compile(block, str(DOCS / "api.md"), "exec"), ns)
    assert (tmp_path / "out/office/workplane-map.png").is_file()
    assert (tmp_path / "out/office-dimmed/change.png").is_file()
    solution, report, dimmed = ns["solution"], ns["report"], ns["dimmed"]
    assert isinstance(solution, radiosity.Solution) and solution.irradiance.shape[1] == 3
    assert solution.mesh.n_cells == len(solution.area)
    np.testing.assert_allclose(solution.mesh.cell_data["illuminance"], solution.illuminance)
    for rep in (report, dimmed):
        for name, grid in rep.grids.items():
            st = rep.json["grids"][name]
            assert len(grid["illuminance"]) == st["points"]
            np.testing.assert_allclose(grid["illuminance"].mean(), st["E_avg"], rtol=1e-5)
            np.testing.assert_allclose(grid["illuminance"].min(), st["E_min"], rtol=1e-5)
            np.testing.assert_allclose(grid["direct"] + grid["indirect"] + grid["caustic"],
                                       grid["illuminance"], rtol=1e-5, atol=1e-3)
    without = radiosity.analyze(ns["scene"], "out/office-without", preset="draft",
                                dim={"downlight-1": 0.0}, stills=False)
    base = ns["before"]
    d1 = base - without.grids["workplane"]["illuminance"]   # downlight-1's light at each point
    assert d1.min() > 0
    expected = base - 0.5 * d1
    np.testing.assert_allclose(ns["after"], expected, rtol=1e-5)  # the CSV's six digits (measured 1.4e-6)


# --- the site and the README -----------------------------------------------------------------


def test_the_docs_build_strictly(tmp_path):
    """`mkdocs build --strict` (material theme): a broken link, a missing page or a page left out
    of the navigation fails. Skipped only where mkdocs is not installed (CI installs it: the
    [dev] extra)."""
    pytest.importorskip("mkdocs")
    pytest.importorskip("material")
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir",
                           str(tmp_path / "site")], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert (tmp_path / "site" / "scene-file" / "index.html").is_file()


def test_every_docs_page_is_in_the_navigation():
    yaml = pytest.importorskip("yaml")

    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text())
    listed = set()

    def walk(items):
        for item in items:
            for value in (item.values() if isinstance(item, dict) else [item]):
                if isinstance(value, list):
                    walk(value)
                else:
                    listed.add(value)

    walk(config["nav"])
    pages = {str(p.relative_to(DOCS)) for p in DOCS.rglob("*.md")}
    assert pages == listed, (sorted(pages - listed), sorted(listed - pages))


README = ROOT / "README.md"


def test_the_readme_is_a_page_that_points_only_inside_the_repository():
    """At most 200 lines; the two set-up commands first, exactly; every link a file or folder of
    the repository (no ../, nothing a clone lacks); no web link but to the docs' own pages."""
    text = README.read_text()
    assert len(text.splitlines()) <= 200, len(text.splitlines())
    first_block = re.search(r"```\w*\n(.*?)```", text, re.S).group(1)
    assert first_block.splitlines()[:2] == [
        "pip install -e . && radiosity solve sample_rooms/office/scene.toml -o out/office",
        "pip install -e '.[dev]' && python -m pytest"]
    assert "../" not in text and "shared/" not in text
    links = re.findall(r"\]\(([^)\s]+)\)", text)
    assert links, "the README links into docs/"
    for link in links:
        assert not re.match(r"[a-z]+://", link), f"the README points outside the repository: {link}"
        target = (ROOT / link.split("#")[0]).resolve()
        assert target.exists() and ROOT in target.parents, link
