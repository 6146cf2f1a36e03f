"""The Python API: the calls `radiosity <command>` makes, for scripts and notebooks.

    import radiosity

    scene = radiosity.load_scene("sample_rooms/office/scene.toml")
    solution = radiosity.solve(scene, preset="draft")
    solution.irradiance                      # (n, 3) lux, one row per element
    report = radiosity.analyze(scene, "out/office", preset="draft", dim={"downlight-1": 0.5})
    report.grids["workplane"]["illuminance"]  # (k,) lux at the work plane's points
    images = radiosity.render(scene, "out/render", solution=solution)   # {view: (h, w, 3)}

Every option is keyword-only and named as the command line's (``preset``, ``backend``,
``transport``, ``workers``, ``scheduler``, ``dim``, ``progress``, ...); the command line
(`cli.main`) parses its arguments, calls these functions and prints what they return. Bad input
raises `InputError` with the one-line message the command prints (``FILE: KEY: what is wrong``).
A scene's loading warnings (an IFC room open to the sky) are issued as `SceneWarning`\\ s.

Options that set the solver (``preset``, ``backend``, ``transport``, ``method``, ``hemicube``,
``rays``, ``subdivision_threshold`` and any other field of `radiosity.scene.settings.Settings`
given as a keyword) override the scene's ``[solve]`` table, in SI units; None leaves a setting
to the scene and its preset. An option this version's solver does not have is an InputError
naming it.
"""

from __future__ import annotations

import os
import time
import warnings
from pathlib import Path

from radiosity.scene.errors import InputError
from radiosity.results.analysis import Report
from radiosity.results.solution import Solution

__all__ = ["InputError", "Report", "SceneWarning", "Solution", "analyze", "analyze_batch", "annual",
           "export", "load_scene", "render", "report", "solve", "view"]


class SceneWarning(UserWarning):
    """What loading a scene noticed that is no error (``Scene.warnings``: an IFC room open to the
    sky through a gap no window declares), one warning per line."""


class Images(dict):
    """``{view name: (h, w, 3) float32}`` of `render`: linear RGB, the luminous value Y of a pixel
    its luminance in cd/m2 (what ``OUT/NAME.exr`` holds). ``files``: the paths written
    ([NAME.exr, NAME.png] per view; empty without an output folder)."""

    def __init__(self, images=(), files=()):
        super().__init__(images)
        self.files = list(files)


def load_scene(path, *, require_light: bool = True):
    """Read and validate a scene file (TOML): a `radiosity.scene.model.Scene`, lengths in metres.

    require_light False: a scene lit by nothing yet is accepted (``radiosity annual`` lights it
    by the weather's skies). Raises `InputError` (file, key, what is wrong) for every problem;
    issues a `SceneWarning` for each line of ``Scene.warnings``.
    """
    from radiosity.scene.load import load_scene as read

    scene = read(path, require_light=require_light)
    for line in scene.warnings:
        warnings.warn(line, SceneWarning, stacklevel=2)
    return scene


def solve(scene, out=None, *, preset=None, backend=None, transport=None, method=None, hemicube=None,
          rays=None, subdivision_threshold=None, workers=None, scheduler=None, dim=None,
          progress: bool = False, cache: bool = True, log=None, **settings) -> Solution:
    """Solve a scene: what ``radiosity solve SCENE -o OUT`` runs.

    Parameters
    ----------
    scene : a Scene (`load_scene`) or the path of a scene file (loaded here, its loading timed in
        ``summary["timings"]["total"]``)
    out : a folder to write the solution set into (``solution.vtp``, ``solution.npz``,
        ``summary.json``, and ``caustics.vtp``, ``illumination_maps.{npz,vtp}`` where traced);
        None: nothing is written
    preset : "draft" | "balanced" | "fine" | "reference"; backend : "auto" | "hemicube" |
        "raycast"; transport : the solve's method, where this version has one; method :
        "gauss-seidel" | "jacobi" | "gmres"; hemicube : pixels across the top face; rays : per
        element and sensor point; subdivision_threshold : adaptive substructuring (0 = off);
        ``**settings`` : any other solver setting (``tolerance=1e-5``, ``max_patch_area`` in m2)
    workers : processes for the form factors (None: the cores)
    scheduler : a Dask scheduler's address (``"tcp://host:8786"``) or a dask.distributed
        Client: the form-factor rows are split over its workers
    dim : {luminaire name: factor >= 0}, a what-if dimming (the cached form factors and each
        luminaire's cached direct light are reused)
    progress : progress bars; cache : read and write the form-factor and direct-light caches
        (``--no-cache`` is cache=False); log : callable(str) for one line per stage

    Returns
    -------
    Solution: ``radiosity`` (n, 3) lm/m2, ``irradiance`` (n, 3) lux, ``illuminance`` (n,) lux,
    ``luminance`` (n,) cd/m2, ``direct``, ``caustic``, ``area``, ... and ``summary`` (what
    summary.json holds); ``mesh`` is the pyvista.PolyData of ``solution.vtp``.
    """
    from radiosity.pipeline import scene_digest, solve_scene, write_solution

    started = time.perf_counter()
    _check_out(out)
    scene = _scene(scene)
    chosen = _settings(scene, preset=preset, backend=backend, transport=transport, method=method,
                       hemicube=hemicube, rays=rays, subdivision_threshold=subdivision_threshold,
                       **settings)
    dim = _dim(scene, dim)
    with _client(scheduler) as client:
        sol = solve_scene(scene, chosen, workers=workers, progress=progress, use_cache=cache, log=log,
                          client=client, dim=dim)
    sol.summary["scene_sha256"] = scene_digest(scene)
    if dim:
        sol.summary["dimmed"] = dim
    if out is None:
        sol.summary["timings"]["total"] = time.perf_counter() - started
        return sol
    write_solution(sol, out, t_start=started)
    if log:
        log(f"wrote {out}/solution.vtp, solution.npz, summary.json "
            f"({sol.summary['timings']['total']:.1f} s)")
    return sol


def analyze(scene, out=None, *, preset=None, backend=None, transport=None, method=None, hemicube=None,
            rays=None, subdivision_threshold=None, workers=None, scheduler=None, dim=None,
            progress: bool = False, cache: bool = True, stills: bool = True, report=None, log=None,
            figures=None, **settings) -> Report:
    """Solve (or reuse ``out``'s solution of the same scene and settings) and evaluate the sensor
    grids, the views' glare and the standards' checks: what ``radiosity analyze SCENE -o OUT``
    runs.

    Parameters
    ----------
    scene : a Scene or the path of a scene file
    out : the folder written (``grids/NAME.csv``, ``grids/NAME.png``, ``report.json``, the
        solution set, ``views/NAME.png``); None: a temporary folder, removed once read back
    stills : render each view's still for the report (``--no-stills`` is stills=False)
    report : also write the lighting report to this .html or .pdf file
    figures : a started `radiosity.FigureProcess` to draw the grids' heat
        maps in, on another core (what the command line does; the caller closes it). A script
        that starts one must keep its work under ``if __name__ == "__main__":`` (the helper
        imports the main module)
    the others : as `solve`

    Returns
    -------
    Report: ``json`` (report.json), ``grids`` ({name: {column: (k,) float64}}, the grids' CSVs:
    x, y, z, illuminance, direct, indirect, caustic, daylight_factor where there is a sky, ...),
    ``to_csv(path)``.
    """
    _check_out(out)
    scene = _scene(scene)
    chosen = _settings(scene, preset=preset, backend=backend, transport=transport, method=method,
                       hemicube=hemicube, rays=rays, subdivision_threshold=subdivision_threshold,
                       **settings)
    dim = _dim(scene, dim)
    if out is None:
        import tempfile

        with tempfile.TemporaryDirectory(prefix="radiosity-analyze-") as tmp:
            return _analyze(scene, Path(tmp), chosen, dim, workers, scheduler, progress, cache, stills,
                            report, log, keep=False, figures=figures)
    return _analyze(scene, Path(out), chosen, dim, workers, scheduler, progress, cache, stills, report,
                    log, keep=True, figures=figures)


def _analyze(scene, out, chosen, dim, workers, scheduler, progress, cache, stills, report_file, log, keep,
             figures=None):
    from radiosity.pipeline import analyze_scene

    with _client(scheduler) as client:
        written = analyze_scene(scene, out, chosen, dim=dim or {}, workers=workers, progress=progress, log=log,
                                client=client, use_cache=cache, stills=stills, figures=figures)
    if log:
        for name, st in written["grids"].items():
            log(f"{name}: E_avg {st['E_avg']:.1f} lx, E_min {st['E_min']:.1f}, E_max {st['E_max']:.1f}, "
                f"U0 {st['U0']:.2f}, {st['points']} points")
        log(f"wrote {out}/report.json and {out}/grids/")
    if report_file is not None:
        _write_report(out, report_file, log)
    return Report.load(out, written, keep_folder=keep)


def report(folder, path, *, log=None) -> Path:
    """Write the lighting report of an analyzed folder (``radiosity report OUT -o FILE``): a
    self-contained .html page or a .pdf. Returns the path."""
    return _write_report(folder, path, log)


def _write_report(folder, path, log) -> Path:
    from radiosity.results.report import write_report_file

    target = write_report_file(folder, path)
    if log:
        log(f"wrote {target}")
    return target


def render(scene, out=None, *, solution=None, view=None, samples=None, exposure=None,
           direct: str = "solution", indirect: str = "solution", preset=None, progress: bool = False,
           log=None) -> Images:
    """Ray-trace the scene's ``[[views]]``: what ``radiosity render SCENE -o OUT`` runs.

    Parameters
    ----------
    scene : a Scene, the path of a scene file, or a folder written by `solve` (its scene file
        is read again from summary.json)
    out : where given, each view is written as ``OUT/NAME.exr`` (linear, cd/m2) and
        ``OUT/NAME.png`` (tone-mapped at ``exposure``, None: automatic)
    solution : the Solution to render (default: the folder's, or the scene solved here, from the
        caches where it can be)
    view : one ``[[views]]`` name (None: all); samples : per pixel (None: the view's)
    direct : "solution" | "rays"; indirect : "solution" | "gather" | "photons"; preset : the
        solve's and the photon maps' preset when the scene is solved here

    Returns
    -------
    Images: {view name: (h, w, 3) float32 linear RGB, Y = luminance in cd/m2}, ``files`` the
    paths written.
    """
    from radiosity.results.render import check_render_photons, rendered_views
    from raytrace.image import write_images

    _check_out(out)
    if solution is None:
        # photon maps that cannot fit in memory are refused before the solve
        scene, solution = _scene_and_solution(
            scene, preset=preset, log=log, check=lambda sc: check_render_photons(sc, indirect, preset))
    else:
        scene = _scene(scene)
    images = Images()
    for name, image in rendered_views(scene, solution, view=view, samples=samples, direct=direct,
                                      indirect=indirect, preset=preset, progress=progress, log=log,
                                      exposure=exposure):
        images[name] = image
        if out is not None:
            images.files += write_images(out, name, image, exposure=exposure)
    if log and out is not None:
        log("wrote " + ", ".join(str(p) for p in images.files))
    return images


def view(target, *, view=None, screenshot=None, path=None, frames: int = 48, out=None, exposure=None,
         false_color: bool = False, log=None) -> list:
    """Walk through a solution (``radiosity view SCENE|OUT``): a window (default), an off-screen
    ``screenshot`` (a PNG path) or a fly-through along ``path`` (view names; ``frames`` PNGs into
    ``out``, and an MP4 with the '.[video]' extra).

    target : a scene file (solved first, from the caches) or a folder written by `solve`;
    view : the camera, a ``[[views]]`` name (a screenshot takes the scene's first view without it).
    Returns the files written (the screenshot; the frames, in order), empty for a window.
    """
    from radiosity.results import viewer

    _check_out(out)
    scene, sol = _scene_and_solution(target, log=log)
    views = {v.name: v for v in scene.views}

    def pick(name):
        if name not in views:
            raise InputError(scene.path, "views", f"no view named '{name}' (have: {', '.join(views) or 'none'})")
        return views[name]

    camera = pick(view) if view else None
    if path:
        if out is None:
            raise InputError(None, "--path", "a fly-through needs -o DIR for its frames")
        names = path.split(",") if isinstance(path, str) else list(path)
        chosen = [pick(n.strip()) for n in names if n.strip()]
        written = viewer.fly_through(sol, chosen, frames, out, exposure=exposure, false_color=false_color)
        if log:
            why = viewer.video_support()
            log(f"wrote {len(written)} frames to {out}" + (f" (no MP4: {why})" if why else ", flythrough.mp4"))
        return written
    if screenshot:
        if camera is None and scene.views:
            camera = scene.views[0]  # the scene's own camera, as a user expects
        viewer.screenshot(sol, screenshot, view=camera, exposure=exposure, false_color=false_color, up=scene.up)
        return [Path(screenshot)]
    import sys

    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise InputError(None, "view", "no display to open a window on (DISPLAY is not set); "
                         "use --screenshot FILE.png, or --path V1,V2 --frames N -o DIR")
    viewer.open_viewer(sol, views=scene.views, exposure=exposure, false_color=false_color, up=scene.up)
    return []


def export(solution, path) -> Path:
    """Write a solution's lit mesh for other tools (``radiosity export OUT -o FILE``), by the
    suffix of ``path``: .vtp, .vtk, .vtu (VTK), .glb (glTF), .ply, or .html (a self-contained
    vtk.js page, the '.[web]' extra). ``solution``: a Solution or a folder written by `solve`.
    Returns the path."""
    from radiosity.results.export import export as write

    sol = solution if isinstance(solution, Solution) else Solution.load(solution)
    if Path(path).suffix.lower() == ".html":
        from radiosity.results.viewer import export_html

        export_html(sol, path)
        return Path(path)
    return write(sol, path)


def annual(scene, weather, out, *, mf: int = 1, threshold: float = 300.0, from_irradiance: bool = False,
           sky_rays: int = 256, point_rays: int = 1024, preset=None, rays=None, cache: bool = True,
           log=None) -> Report:
    """Climate-based daylight from a weather file (``radiosity annual SCENE --weather FILE -o
    OUT``): per point daylight autonomy, UDI and direct-sun hours (``OUT/annual/NAME.csv``), per
    grid sDA and ASE (IES LM-83) in ``OUT/report.json``.

    scene : a Scene or the path of a scene file (which needs no luminaire); weather : an EPW
    file (.epw or .epw.gz); mf : sky subdivision 1 (Tregenza's 145 patches), 2 or 4 (Reinhart);
    threshold : daylight autonomy threshold, lux; from_irradiance : sky and sun illuminance from
    the file's irradiance by Perez's efficacy (as Radiance's gendaymtx); sky_rays : per element;
    point_rays : per sensor point; rays : gather rays per sensor point.
    Returns a Report (``grids``: the annual CSVs' columns).
    """
    from radiosity.daylight.annual import annual as run_annual
    from radiosity.daylight.annual import write_annual
    from radiosity.daylight.weather import read_weather

    _check_out(out)
    if not _is_scene(scene):
        scene = load_scene(scene, require_light=False)
    if not scene.grids:
        raise InputError(scene.path, "grids", "the annual metrics need at least one [[grids]] entry")
    for name, value in (("threshold", threshold), ("sky_rays", sky_rays), ("point_rays", point_rays)):
        if value <= 0:
            raise InputError(scene.path, None, f"--{name.replace('_', '-')} must be positive")
    weather = read_weather(weather)
    chosen = _settings(scene, preset=preset, rays=rays)
    started = time.perf_counter()
    _, grids, summary = run_annual(scene, weather, mf=mf, settings=chosen, threshold=threshold,
                                   element_rays=sky_rays, point_rays=point_rays, log=log, use_cache=cache,
                                   from_irradiance=from_irradiance)
    summary["timings"]["total"] = time.perf_counter() - started
    written = write_annual(out, scene, weather, grids, summary, threshold=threshold)
    if log:
        for name, st in written["grids"].items():
            log(f"{name}: sDA {st['sDA']:.1f} %, ASE {st['ASE']:.1f} %, DA_avg {st['DA_avg']:.1f} %, "
                f"{st['points']} points")
        log(f"wrote {out}/report.json and {out}/annual/")
    return Report.load(out, written)


def analyze_batch(scenes, out, *, workers=None, scheduler=None, preset=None, progress: bool = True,
                  log=None) -> list:
    """`analyze` for many scenes on dask.distributed (``radiosity batch SCENES... -o OUT``; not
    named ``batch``, which is the module `radiosity.batch`):
    ``OUT/<scene>/`` each and ``OUT/batch.csv``; a failing scene's error is in its row and the
    others still finish. scheduler : an existing scheduler's address (default: a LocalCluster of
    ``workers`` processes). Returns batch.csv's rows as dicts (``scene``, ``grid``, ``E_avg``,
    ``E_min``, ``E_max``, ``U0``, ``U1``, ``seconds``, ``status``, ``error``)."""
    from radiosity.batch import run_batch

    _check_out(out)
    rows = run_batch(scenes, out, workers=workers, scheduler=scheduler, preset=preset, progress=progress)
    if log:
        failed = sum(r["status"] != "ok" for r in rows)
        log(f"wrote {out}/batch.csv: {len(rows)} rows, {failed} failed")
    return rows


# -- helpers ---------------------------------------------------------------------------------


def _is_scene(obj) -> bool:
    from radiosity.scene.model import Scene

    return isinstance(obj, Scene)


def _scene(scene):
    """A Scene as given, or loaded from its path (warnings issued)."""
    return scene if _is_scene(scene) else load_scene(scene)


def _settings(scene, **options):
    """The resolved `radiosity.scene.settings.Settings`: the scene's ``[solve]`` and preset,
    overridden by the options given (None: not given). Any Settings field flows through; a name
    that is none is an InputError naming it."""
    from radiosity.pipeline import scene_settings
    from radiosity.scene.settings import Settings

    given = {k: v for k, v in options.items() if v is not None}
    fields = Settings.__dataclass_fields__
    for name in given:
        if name not in fields:
            raise InputError(None, name, "is not a solver setting of this version "
                             f"(have: {', '.join(f for f in fields if f != 'max_sweeps')})")
    return scene_settings(scene, **given)


def _dim(scene, dim):
    """{luminaire: factor} checked (factors >= 0), or None."""
    if not dim:
        return None
    out = {}
    for name, factor in dict(dim).items():
        try:
            value = float(factor)
        except (TypeError, ValueError):
            value = -1.0
        if not value >= 0:
            raise InputError(scene.path, "dim", f"'{name}={factor}' is not NAME=FACTOR with FACTOR >= 0")
        out[str(name)] = value
    return out


def _check_out(out):
    """An output folder that is an existing file is bad input, caught before any work."""
    if out is not None:
        out = Path(out)
        if out.exists() and not out.is_dir():
            raise InputError(out, None, "the output folder exists and is a file")


def _scene_and_solution(target, *, preset=None, log=None, check=None):
    """(scene, solution) for a Scene or scene file (solved, from the caches when it can) or an OUT
    folder; ``check(scene)``, where given, runs on the scene before it is solved."""
    from radiosity.pipeline import scene_settings, solve_scene
    from radiosity.scene.load import load_scene as read

    if not _is_scene(target) and Path(target).is_dir():
        sol = Solution.load(target)
        scene_path = Path(sol.summary.get("scene", ""))
        if not scene_path.is_file():
            raise InputError(Path(target) / "summary.json", "scene", f"the scene file '{scene_path}' is gone")
        return read(scene_path), sol
    scene = _scene(target)
    if check is not None:
        check(scene)
    return scene, solve_scene(scene, scene_settings(scene, preset=preset), log=log)


class _client:
    """A dask Client for a scheduler address (closed on exit), the Client given, or None."""

    def __init__(self, scheduler):
        self.scheduler = scheduler
        self.client = None

    def __enter__(self):
        if isinstance(self.scheduler, str) and self.scheduler:
            from dask.distributed import Client

            self.client = Client(self.scheduler)
            return self.client
        return self.scheduler or None

    def __exit__(self, *exc):
        if self.client is not None:
            self.client.close()
        return False
