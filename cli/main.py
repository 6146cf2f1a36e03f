"""`radiosity <command>`: argparse front end. Parses the arguments, calls the Python API
(`radiosity.api`: solve, analyze, render, ...) and prints what it returns; holds no physics and
reaches no stage itself. Maps errors to exit codes.

Exit codes: 0 success, 2 bad input (one line naming the file and what is wrong), 1 anything else.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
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
    p.add_argument("--transport", choices=["auto", "matrix", "hierarchical"],
                   help="light transport: form-factor matrix or hierarchical links (default: the "
                   "scene's [solve] transport, else auto: the hierarchy for large scenes)")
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


def _log(args):
    return None if args.quiet or args.json else (lambda msg: print(msg, file=sys.stderr))


def _stderr(args):
    return None if args.quiet else (lambda msg: print(msg, file=sys.stderr))


def _parse_dim(items, scene_path) -> dict:
    from radiosity import InputError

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


def _solver(args) -> dict:
    """The options `solve` and `analyze` share, as the API's keywords."""
    return dict(preset=args.preset, backend=args.backend, method=args.method, hemicube=args.hemicube,
                rays=args.rays, subdivision_threshold=args.subdivision_threshold,
                transport=getattr(args, "transport", None), workers=args.workers, scheduler=args.scheduler,
                cache=not args.no_cache)


def cmd_solve(args) -> int:
    import radiosity

    log = _log(args)
    sol = radiosity.solve(args.scene, args.out, **_solver(args), progress=log is not None, log=log)
    if args.json:
        print(json.dumps(sol.summary, indent=2, default=str))
    return 0


def cmd_analyze(args) -> int:
    import radiosity

    # the helper that draws the heat maps starts first: it imports matplotlib on the other core
    # while this process imports the API and solves (radiosity.FigureProcess: a light module)
    helper = radiosity.FigureProcess
    with helper() if helper.worthwhile() else contextlib.nullcontext() as figures:
        scene = radiosity.load_scene(args.scene)
        dim = _parse_dim(args.dim, args.scene)
        log = _log(args)
        report = radiosity.analyze(scene, args.out, **_solver(args), dim=dim, progress=log is not None,
                                   log=log, stills=not args.no_stills, figures=figures)
    if args.json:
        print(json.dumps(report.json, indent=2))
    if args.report is not None:
        radiosity.report(args.out, args.report, log=log)
    return 0


def cmd_report(args) -> int:
    import radiosity

    radiosity.report(args.folder, args.out, log=lambda msg: print(msg, file=sys.stderr))
    return 0


def cmd_annual(args) -> int:
    import radiosity

    report = radiosity.annual(args.scene, args.weather, args.out, mf=args.mf, threshold=args.threshold,
                              from_irradiance=args.from_irradiance, sky_rays=args.sky_rays,
                              point_rays=args.point_rays, preset=args.preset, rays=args.rays,
                              cache=not args.no_cache, log=_log(args))
    if args.json:
        print(json.dumps(report.json, indent=2))
    return 0


def cmd_batch(args) -> int:
    import radiosity

    radiosity.analyze_batch(args.scenes, args.out, workers=args.workers, scheduler=args.scheduler,
                            preset=args.preset, progress=not args.quiet, log=_stderr(args))
    return 0


def cmd_render(args) -> int:
    import radiosity

    log = _stderr(args)
    radiosity.render(args.scene, args.out, view=args.view, samples=args.samples, exposure=args.exposure,
                     direct=args.direct, indirect=args.indirect, preset=args.preset,
                     progress=log is not None, log=log)
    return 0


def cmd_view(args) -> int:
    import radiosity

    radiosity.view(args.target, view=args.view, screenshot=args.screenshot, path=args.path,
                   frames=args.frames, out=args.out, exposure=args.exposure,
                   false_color=args.false_color, log=_stderr(args))
    return 0


def cmd_export(args) -> int:
    import radiosity

    radiosity.export(args.solution, args.out)
    return 0


def _check_out(args):
    """An output folder that is an existing file is bad input, caught before any work."""
    from radiosity import InputError

    out = getattr(args, "out", None)
    if out is not None and args.command in ("solve", "analyze", "batch", "render", "view", "annual") \
            and out.exists() and not out.is_dir():
        raise InputError(out, None, "the output folder exists and is a file")


def _show_warning(show):
    """warnings.showwarning that prints a scene's loading warnings as ``warning: LINE`` on stderr
    (even with -q) and hands every other warning to ``show``."""

    def showwarning(message, category, filename, lineno, file=None, line=None):
        from radiosity import SceneWarning

        if issubclass(category, SceneWarning):
            print(f"warning: {message}", file=sys.stderr)
        else:
            show(message, category, filename, lineno, file, line)

    return showwarning


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    import warnings

    from radiosity import InputError, SceneWarning

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always", SceneWarning)
            warnings.showwarning = _show_warning(warnings.showwarning)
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


def run() -> None:
    """The `radiosity` console script and ``python -m cli``: `main`, then the process ends at
    once. Python's own teardown (every module's finalizers, numba's and LLVM's, the GL driver's)
    takes about a second after an ``analyze`` (benchmarks/cli_cold.py) and writes nothing; the
    exit handlers still run (temporary folders, logging, a Dask cluster) and the streams are
    flushed. If another non-daemon thread is still alive, Python's normal exit joins it."""
    rc = main()
    import atexit
    import os
    import threading

    if any(t is not threading.main_thread() and t.is_alive() and not t.daemon for t in threading.enumerate()):
        sys.exit(rc)
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe: nothing more to say
            pass
    os._exit(rc)


if __name__ == "__main__":
    run()
