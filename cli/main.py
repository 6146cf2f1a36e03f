"""`radiosity <command>`: argparse front end. Holds no physics; maps errors to exit codes.

Exit codes: 0 success, 2 bad input (one line naming the file and what is wrong), 1 anything else.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="radiosity", description="Radiosity lighting simulation.")
    p.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("solve", help="solve a scene and write OUT/solution.{vtp,npz}, summary.json")
    s.add_argument("scene", type=Path)
    s.add_argument("-o", "--out", type=Path, required=True)
    s.add_argument("--preset", choices=["draft", "balanced", "fine", "reference"])
    s.add_argument("--backend", choices=["auto", "hemicube", "raycast"])
    s.add_argument("--method", choices=["gauss-seidel", "jacobi", "gmres"])
    s.add_argument("--hemicube", type=int, help="hemicube resolution (pixels across the top face)")
    s.add_argument("--rays", type=int, help="rays per element (raycast backend)")
    s.add_argument("--workers", type=int, help="processes for the form factors (default: cores)")
    s.add_argument("--no-cache", action="store_true", help="neither read nor write the form-factor cache")
    s.add_argument("--json", action="store_true", help="print summary.json on stdout")
    s.add_argument("-q", "--quiet", action="store_true", help="no progress output")

    e = sub.add_parser("export", help="write a solution's lit mesh to .vtp/.vtk/.vtu/.glb/.ply")
    e.add_argument("solution", type=Path, help="a folder written by `radiosity solve`")
    e.add_argument("-o", "--out", type=Path, required=True)
    return p


def cmd_solve(args) -> int:
    from radiosity.export import export
    from radiosity.pipeline import scene_settings, solve_scene
    from radiosity.scene import load_scene

    t0 = time.perf_counter()
    scene = load_scene(args.scene)
    settings = scene_settings(scene, preset=args.preset, backend=args.backend, method=args.method,
                              hemicube=args.hemicube, rays=args.rays)
    log = None if args.quiet or args.json else (lambda msg: print(msg, file=sys.stderr))
    sol = solve_scene(scene, settings, workers=args.workers, progress=not (args.quiet or args.json),
                      use_cache=not args.no_cache, log=log)
    t1 = time.perf_counter()
    export(sol, args.out / "solution.vtp")
    sol.summary["timings"]["export"] = time.perf_counter() - t1
    sol.summary["timings"]["total"] = time.perf_counter() - t0
    sol.save(args.out)
    if args.json:
        print(json.dumps(sol.summary, indent=2, default=str))
    elif log:
        log(f"wrote {args.out}/solution.vtp, solution.npz, summary.json "
            f"({sol.summary['timings']['total']:.1f} s)")
    return 0


def cmd_export(args) -> int:
    from radiosity.export import export
    from radiosity.solution import Solution

    sol = Solution.load(args.solution)
    export(sol, args.out)
    return 0


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    from radiosity.errors import InputError

    try:
        return {"solve": cmd_solve, "export": cmd_export}[args.command](args)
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
