"""`radiosity <command>`: argparse front end. Holds no physics; maps errors to exit codes.

Exit codes: 0 success, 2 bad input (one line naming the file and what is wrong), 1 anything else.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


PRESETS = ["draft", "balanced", "fine", "reference"]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="radiosity", description="Radiosity lighting simulation.")
    p.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND",
                         help="solve, analyze, annual, batch, render, view, export or report "
                         "(COMMAND --help for its options)")

    s = sub.add_parser("solve", help="solve a scene and write OUT/solution.{vtp,npz}, summary.json",
                       description="Mesh, form factors, direct light and solve; writes OUT/solution.vtp, "
                       "OUT/solution.npz and OUT/summary.json.")
    s.add_argument("scene", type=Path, help="the scene file (.toml)")
    s.add_argument("-o", "--out", type=Path, required=True, help="output folder (created if missing)")
    _solver_options(s)

    a = sub.add_parser("analyze", help="solve if needed, then sensor grids: OUT/grids/*.csv|png, OUT/report.json",
                       description="Solve (or reuse OUT's solution of the same scene and settings), then "
                       "evaluate the sensor grids: OUT/grids/NAME.csv, OUT/grids/NAME.png, OUT/report.json.")
    a.add_argument("scene", type=Path, help="the scene file (.toml)")
    a.add_argument("-o", "--out", type=Path, required=True, help="output folder (created if missing)")
    _solver_options(a)
    a.add_argument("--dim", action="append", default=[], metavar="NAME=FACTOR",
                   help="dim a luminaire for a what-if run (repeatable); reuses cached form factors")
    a.add_argument("--report", type=Path, metavar="FILE", help="also write the lighting report (.html or .pdf)")
    a.add_argument("--no-stills", action="store_true",
                   help="do not render the views' stills for the report (OUT/views/NAME.png, about 2 s a view)")

    rp = sub.add_parser("report", help="the lighting report of an analyzed folder: FILE.html or FILE.pdf",
                        description="Cover, luminaire schedule, a plan with the false-colour map and "
                        "isolines per grid, EN 12464-1 checks, daylight factors, glare, renders and "
                        "surfaces, from a folder `radiosity analyze` wrote.")
    rp.add_argument("folder", type=Path, help="a folder written by `radiosity analyze`")
    rp.add_argument("-o", "--out", type=Path, required=True, help="the report: .html (self-contained) or .pdf")

    b = sub.add_parser("batch", help="analyze many scenes in parallel on dask.distributed",
                       description="`analyze` for many scenes on dask.distributed: OUT/<scene>/ each and "
                       "OUT/batch.csv.")
    b.add_argument("scenes", type=Path, nargs="+", help="scene files (.toml)")
    b.add_argument("-o", "--out", type=Path, required=True, help="output folder (created if missing)")
    b.add_argument("--workers", type=int, default=None, help="LocalCluster workers (default: cores)")
    b.add_argument("--scheduler", help="address of an existing Dask scheduler (tcp://host:8786)")
    b.add_argument("--preset", choices=PRESETS, help="solver preset for every scene (default: each scene's)")
    b.add_argument("-q", "--quiet", action="store_true", help="no progress output")

    r = sub.add_parser("render", help="ray-trace the scene's views: OUT/NAME.exr (cd/m2) and OUT/NAME.png",
                       description="Distributed ray tracing of the scene's [[views]]: OUT/NAME.exr (linear, "
                       "cd/m2) and OUT/NAME.png.")
    r.add_argument("scene", type=Path, help="a scene file (solved first) or a folder written by solve")
    r.add_argument("-o", "--out", type=Path, required=True, help="output folder (created if missing)")
    r.add_argument("--view", help="the [[views]] entry to render (default: all)")
    r.add_argument("--samples", type=int, help="samples per pixel (default: the view's, 16)")
    r.add_argument("--exposure", type=float, help="PNG exposure (default: automatic)")
    r.add_argument("--direct", choices=["solution", "rays"], default="solution",
                   help="direct light from the solution, or recomputed by shadow rays")
    r.add_argument("--indirect", choices=["solution", "gather", "photons"], default="solution",
                   help="diffuse light at the first hit: read from the solution, or two-pass (shadow rays, "
                   "caustic photon map and a final gather reading the solution or the global photon map)")
    r.add_argument("--preset", choices=PRESETS, help="solver preset when the scene is solved first")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress output")

    v = sub.add_parser("view", help="walk through a solution (window, screenshot or fly-through)",
                       description="Interactive walkthrough window; --screenshot FILE.png off-screen; "
                       "--path V1,V2 --frames N -o DIR a fly-through (+ MP4 with '.[video]').")
    v.add_argument("target", type=Path, help="a scene file (solved first) or a folder written by solve")
    v.add_argument("--screenshot", type=Path, help="render off-screen to this PNG and exit")
    v.add_argument("--view", help="camera: a [[views]] name")
    v.add_argument("--path", help="fly through these views: V1,V2,...")
    v.add_argument("--frames", type=int, default=48, help="frames of the fly-through")
    v.add_argument("-o", "--out", type=Path, help="folder for the fly-through frames")
    v.add_argument("--exposure", type=float, help="exposure (default: automatic)")
    v.add_argument("--false-color", action="store_true", help="false-colour luminance")
    v.add_argument("-q", "--quiet", action="store_true", help="no progress output")

    n = sub.add_parser("annual", help="annual daylight metrics from a weather file: OUT/annual/*.csv, OUT/report.json",
                       description="Hourly Perez skies from an EPW weather file through daylight coefficients: "
                       "per point DA, UDI and direct-sun hours in OUT/annual/NAME.csv, per grid sDA and "
                       "ASE (IES LM-83) in OUT/report.json.")
    n.add_argument("scene", type=Path, help="the scene file (.toml)")
    n.add_argument("--weather", type=Path, required=True, help="an EPW weather file (.epw or .epw.gz)")
    n.add_argument("-o", "--out", type=Path, required=True, help="output folder (created if missing)")
    n.add_argument("--mf", type=int, default=1, choices=[1, 2, 4],
                   help="sky subdivision: 1 Tregenza's 145 patches, 2 or 4 Reinhart's 577 or 2305")
    n.add_argument("--threshold", type=float, default=300.0, help="daylight autonomy threshold, lux")
    n.add_argument("--from-irradiance", action="store_true",
                   help="sky and sun illuminance from the file's irradiance by Perez's efficacy "
                   "(as Radiance's gendaymtx), not from its illuminance fields")
    n.add_argument("--sky-rays", type=int, default=256, help="sky rays per element")
    n.add_argument("--point-rays", type=int, default=1024, help="sky rays per sensor point")
    n.add_argument("--preset", choices=PRESETS, help="solver preset (default: the scene's, else balanced)")
    n.add_argument("--rays", type=int, help="gather rays per sensor point (and per element for raycast)")
    n.add_argument("--no-cache", action="store_true", help="neither read nor write the form-factor cache")
    n.add_argument("--json", action="store_true", help="print the report as JSON on stdout")
    n.add_argument("-q", "--quiet", action="store_true", help="no progress output")

    e = sub.add_parser("export", help="write a solution's lit mesh to .vtp/.vtk/.vtu/.glb/.ply/.html",
                       description="The lit mesh for other tools, by the suffix of -o.")
    e.add_argument("solution", type=Path, help="a folder written by `radiosity solve`")
    e.add_argument("-o", "--out", type=Path, required=True,
                   help="the file to write: .vtp, .vtk, .vtu, .glb, .ply or .html")
    return p


def _solver_options(p):
    """The options `solve` and `analyze` share (the README's "Options of solve and analyze")."""
    p.add_argument("--preset", choices=PRESETS, help="solver preset (default: the scene's, else balanced)")
    p.add_argument("--backend", choices=["auto", "hemicube", "raycast"], help="form-factor backend")
    p.add_argument("--method", choices=["gauss-seidel", "jacobi", "gmres"], help="linear solver")
    p.add_argument("--hemicube", type=int, help="hemicube resolution (pixels across the top face)")
    p.add_argument("--rays", type=int, help="rays per element and per sensor point")
    p.add_argument("--subdivision-threshold", type=float, metavar="T",
                   help="adaptive substructuring threshold (relative luminance step); 0 = off")
    p.add_argument("--workers", type=int, help="processes for the form factors (default: cores); with "
                   "[solve] zones or [[zones]], the LocalCluster's workers (default: one per zone, at most the cores)")
    p.add_argument("--scheduler", help="split the form-factor rows (hemicube, ray-cast and adaptive) "
                   "over an existing Dask cluster (tcp://host:8786); each worker makes its own GL "
                   "context or Embree scene; summary.json names where they ran); with [solve] zones or "
                   "[[zones]], the zones go to its workers")
    p.add_argument("--no-cache", action="store_true",
                   help="neither read nor write the caches (form factors, direct light); "
                   "analyze also solves afresh instead of reusing OUT's solution")
    p.add_argument("--json", action="store_true", help="print the summary (report) as JSON on stdout")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress output")


def _settings(args, scene):
    from radiosity.pipeline import scene_settings

    return scene_settings(scene, preset=args.preset, backend=args.backend, method=args.method,
                          hemicube=args.hemicube, rays=args.rays,
                          subdivision_threshold=args.subdivision_threshold)


def _warn(scene):
    """The scene's loading warnings (an IFC room open to the sky), one line each on stderr;
    returns the scene."""
    for line in getattr(scene, "warnings", ()):
        print(f"warning: {line}", file=sys.stderr)
    return scene


def _log(args):
    return None if args.quiet or args.json else (lambda msg: print(msg, file=sys.stderr))


class _client:
    """A dask Client for --scheduler, or None; closed on exit."""

    def __init__(self, args):
        self.address = getattr(args, "scheduler", None)
        self.client = None

    def __enter__(self):
        if self.address:
            from dask.distributed import Client

            self.client = Client(self.address)
        return self.client

    def __exit__(self, *exc):
        if self.client is not None:
            self.client.close()
        return False


def _parse_dim(items, scene_path) -> dict:
    from radiosity.scene.errors import InputError

    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            factor = float(value)
        except ValueError:
            factor = -1.0
        if not sep or not name or not factor >= 0:
            raise InputError(scene_path, "--dim", f"'{item}' is not NAME=FACTOR with FACTOR >= 0")
        out[name] = factor
    return out


def cmd_solve(args) -> int:
    from radiosity.pipeline import scene_digest, solve_scene, write_solution
    from radiosity.scene.load import load_scene

    t0 = time.perf_counter()
    scene = _warn(load_scene(args.scene))
    settings = _settings(args, scene)
    log = _log(args)
    with _client(args) as client:
        sol = solve_scene(scene, settings, workers=args.workers, progress=log is not None,
                          use_cache=not args.no_cache, log=log, client=client)
    sol.summary["scene_sha256"] = scene_digest(scene)
    write_solution(sol, args.out, t_start=t0)
    if args.json:
        print(json.dumps(sol.summary, indent=2, default=str))
    elif log:
        log(f"wrote {args.out}/solution.vtp, solution.npz, summary.json "
            f"({sol.summary['timings']['total']:.1f} s)")
    return 0


def cmd_analyze(args) -> int:
    from radiosity.pipeline import analyze_scene
    from radiosity.scene.load import load_scene

    scene = _warn(load_scene(args.scene))
    dim = _parse_dim(args.dim, args.scene)
    log = _log(args)
    with _client(args) as client:
        report = analyze_scene(scene, args.out, _settings(args, scene), dim=dim, workers=args.workers,
                               progress=log is not None, log=log, client=client,
                               use_cache=not args.no_cache, stills=not args.no_stills)
    if args.json:
        print(json.dumps(report, indent=2))
    elif log:
        for name, st in report["grids"].items():
            log(f"{name}: E_avg {st['E_avg']:.1f} lx, E_min {st['E_min']:.1f}, E_max {st['E_max']:.1f}, "
                f"U0 {st['U0']:.2f}, {st['points']} points")
        log(f"wrote {args.out}/report.json and {args.out}/grids/")
    if args.report is not None:
        from radiosity.results.report import write_report_file

        write_report_file(args.out, args.report)
        if log:
            log(f"wrote {args.report}")
    return 0


def cmd_report(args) -> int:
    from radiosity.results.report import write_report_file

    path = write_report_file(args.folder, args.out)
    print(f"wrote {path}", file=sys.stderr)
    return 0


def cmd_annual(args) -> int:
    from radiosity.daylight.annual import annual, write_annual
    from radiosity.daylight.weather import read_weather
    from radiosity.scene.errors import InputError
    from radiosity.pipeline import scene_settings
    from radiosity.scene.load import load_scene

    scene = _warn(load_scene(args.scene, require_light=False))
    if not scene.grids:
        raise InputError(args.scene, "grids", "the annual metrics need at least one [[grids]] entry")
    for name in ("threshold", "sky_rays", "point_rays"):
        if getattr(args, name) <= 0:
            raise InputError(args.scene, None, f"--{name.replace('_', '-')} must be positive")
    weather = read_weather(args.weather)
    settings = scene_settings(scene, preset=args.preset, rays=args.rays)
    log = _log(args)
    t0 = time.perf_counter()
    _, grids, summary = annual(scene, weather, mf=args.mf, settings=settings, threshold=args.threshold,
                               element_rays=args.sky_rays, point_rays=args.point_rays, log=log,
                               use_cache=not args.no_cache, from_irradiance=args.from_irradiance)
    summary["timings"]["total"] = time.perf_counter() - t0
    report = write_annual(args.out, scene, weather, grids, summary, threshold=args.threshold)
    if args.json:
        print(json.dumps(report, indent=2))
    elif log:
        for name, st in report["grids"].items():
            log(f"{name}: sDA {st['sDA']:.1f} %, ASE {st['ASE']:.1f} %, DA_avg {st['DA_avg']:.1f} %, "
                f"{st['points']} points")
        log(f"wrote {args.out}/report.json and {args.out}/annual/")
    return 0


def cmd_batch(args) -> int:
    from radiosity.batch import run_batch

    rows = run_batch(args.scenes, args.out, workers=args.workers, scheduler=args.scheduler,
                     preset=args.preset, progress=not args.quiet)
    failed = sum(r["status"] != "ok" for r in rows)
    if not args.quiet:
        print(f"wrote {args.out}/batch.csv: {len(rows)} rows, {failed} failed", file=sys.stderr)
    return 0


def _scene_and_solution(target: Path, *, preset=None, log=None, check=None):
    """(scene, solution) for a scene file (solved, from the caches when it can) or an OUT folder;
    ``check(scene)``, where given, runs on the scene before it is solved."""
    from radiosity.scene.errors import InputError
    from radiosity.pipeline import scene_settings, solve_scene
    from radiosity.scene.load import load_scene
    from radiosity.results.solution import Solution

    if target.is_dir():
        sol = Solution.load(target)
        scene_path = Path(sol.summary.get("scene", ""))
        if not scene_path.is_file():
            raise InputError(target / "summary.json", "scene", f"the scene file '{scene_path}' is gone")
        return load_scene(scene_path), sol
    scene = _warn(load_scene(target))
    if check is not None:
        check(scene)
    return scene, solve_scene(scene, scene_settings(scene, preset=preset), log=log)


def cmd_render(args) -> int:
    from radiosity.results.render import check_render_photons, render_views

    log = None if args.quiet else (lambda msg: print(msg, file=sys.stderr))
    # photon maps that cannot fit in memory are refused before the solve
    scene, sol = _scene_and_solution(args.scene, preset=args.preset, log=log,
                                     check=lambda sc: check_render_photons(sc, args.indirect, args.preset))
    paths = render_views(scene, sol, args.out, view=args.view, samples=args.samples,
                         exposure=args.exposure, direct=args.direct, indirect=args.indirect,
                         preset=args.preset, progress=log is not None,
                         log=log)
    if log:
        log("wrote " + ", ".join(str(p) for p in paths))
    return 0


def cmd_view(args) -> int:
    from radiosity.results import viewer
    from radiosity.scene.errors import InputError

    log = None if args.quiet else (lambda msg: print(msg, file=sys.stderr))
    scene, sol = _scene_and_solution(args.target, log=log)
    views = {v.name: v for v in scene.views}

    def pick(name):
        if name not in views:
            raise InputError(scene.path, "views", f"no view named '{name}' (have: {', '.join(views) or 'none'})")
        return views[name]

    view = pick(args.view) if args.view else None
    if args.path:
        if args.out is None:
            raise InputError(None, "--path", "a fly-through needs -o DIR for its frames")
        path = [pick(n.strip()) for n in args.path.split(",") if n.strip()]
        frames = viewer.fly_through(sol, path, args.frames, args.out, exposure=args.exposure,
                                    false_color=args.false_color)
        if log:
            why = viewer.video_support()
            log(f"wrote {len(frames)} frames to {args.out}" + (f" (no MP4: {why})" if why else ", flythrough.mp4"))
        return 0
    if args.screenshot:
        if view is None and scene.views:
            view = scene.views[0]  # the scene's own camera, as a user expects
        viewer.screenshot(sol, args.screenshot, view=view, exposure=args.exposure,
                          false_color=args.false_color, up=scene.up)
        return 0
    import os

    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise InputError(None, "view", "no display to open a window on (DISPLAY is not set); "
                         "use --screenshot FILE.png, or --path V1,V2 --frames N -o DIR")
    viewer.open_viewer(sol, views=scene.views, exposure=args.exposure, false_color=args.false_color,
                       up=scene.up)
    return 0


def cmd_export(args) -> int:
    from radiosity.results.export import export
    from radiosity.results.solution import Solution

    sol = Solution.load(args.solution)
    if args.out.suffix.lower() == ".html":
        from radiosity.results.viewer import export_html

        export_html(sol, args.out)
    else:
        export(sol, args.out)
    return 0


def _check_out(args):
    """An output folder that is an existing file is bad input, caught before any work."""
    from radiosity.scene.errors import InputError

    out = getattr(args, "out", None)
    if out is not None and args.command in ("solve", "analyze", "batch", "render", "view", "annual") \
            and out.exists() and not out.is_dir():
        raise InputError(out, None, "the output folder exists and is a file")


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    from radiosity.scene.errors import InputError

    try:
        _check_out(args)
        return {"solve": cmd_solve, "analyze": cmd_analyze, "batch": cmd_batch,
                "render": cmd_render, "view": cmd_view, "export": cmd_export,
                "report": cmd_report, "annual": cmd_annual}[args.command](args)
    except InputError as exc:
        print(f"radiosity: error: {exc.one_line()}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("radiosity: interrupted; outputs already written are intact", file=sys.stderr)
        return 130
    except Exception as exc:  # an internal error: one line unless --debug
        if args.debug:
            raise
        msg = str(exc).splitlines()[0] if str(exc) else ""
        print(f"radiosity: internal error: {type(exc).__name__}: {msg} (rerun with --debug)",
              file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
