"""Large scenes: the matrix path and hierarchical radiosity side by side, 10k to 1M elements.

Scene: sample_rooms/office_floor/scene.toml (30 x 20 m, columns, partitions, 48 desks, 24 IES
downlights and 24 emitting panels, a work-plane grid at 0.25 m). Each size meshes it at
``max_element_area = A / N`` (A the surfaces' area) with patches of 4 elements, as the issue's
200k case (0.035 / 0.0088 m2). Every run is `radiosity.pipeline.analyze_scene` (solve, the work
plane, the files of `radiosity analyze`) in a fresh child process, so its peak memory
(ru_maxrss, the child's own; the largest of its own worker processes' is added, since the
matrix path's rows run in two spawned workers beside it) and CPU time (user + system, all
threads, its worker processes included) are its own; wall time is measured around it.

Columns: elements, method, wall s, CPU s, peak GB, links, links per element, sweeps, rounds,
the solve stage's own time, the work plane's E_avg, and against the matrix at the same meshing
(where it ran): the work plane's mean and 95th-percentile point difference.

The matrix path runs up to ``--matrix-max`` elements (default 250k). Its memory guard refuses
the 200k floor (it counts every element-patch pair dense), so the children that run it pass
``bypass_guard``: the guard is given a memory figure of 1 PB (`radiosity.mesh.budget.
available_memory` replaced in the child); the table says so.

``--mitsuba`` adds Mitsuba 3 (scalar_rgb) path tracing of the work plane at one size (default the
200k one): Mitsuba has no photometric-web emitter, so that comparison dims the IES downlights to
0 in both (the 24 emitting panels light the floor, through every bounce); irradiancemeters (10 cm
squares facing up) at 96 of the grid's points against our illuminance there, the same element
triangles and reflectances (benchmarks/render_vs_mitsuba.py builds its scenes the same way).

    python benchmarks/scale.py                        # 10k .. 1M, both methods (about 20 min)
    python benchmarks/scale.py --sizes 200000 --mitsuba
    python benchmarks/scale.py --sizes 2500,5000,10000,20000,40000 --solve-only   # the crossover
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import _common as C

FLOOR = C.ROOT / "sample_rooms" / "office_floor" / "scene.toml"
#: elements per patch, as the issue's 200k case
ELEMENTS_PER_PATCH = 4


def child(spec: dict) -> dict:
    """One analyze run (in a fresh process); returns its record."""
    import dataclasses

    if spec.get("bypass_guard"):
        import radiosity.mesh.budget as budget

        budget.available_memory = lambda: int(1e15)
    from radiosity.pipeline import analyze_scene, scene_settings
    from radiosity.scene.load import load_scene

    scene = load_scene(FLOOR)
    st = scene_settings(scene, transport=spec["method"])
    st = dataclasses.replace(st, max_patch_area=spec["patch"], max_element_area=spec["element"],
                             transport=spec["method"], backend="raycast")
    if spec.get("link_tolerance"):
        st = dataclasses.replace(st, link_tolerance=spec["link_tolerance"])
    out = Path(spec["out"])
    dim = spec.get("dim")
    t0 = time.perf_counter()
    if spec.get("solve_only"):
        from radiosity.pipeline import solve_scene

        sol = solve_scene(scene, st, workers=2, use_cache=False, dim=dim)
        wall = time.perf_counter() - t0
        cpu, peak = _usage()
        tr = sol.summary.get("transport", {})
        return {"elements": sol.summary["counts"]["elements"], "method": spec["method"], "wall": wall,
                "cpu": cpu, "peak_gb": peak, "links": tr.get("links"),
                "links_per_element": tr.get("links_per_element"), "rounds": tr.get("rounds"),
                "sweeps": sol.summary["solver"]["iterations"], "solve_s": sol.summary["timings"].get("solve"),
                "timings": sol.summary["timings"], "E_avg": None, "grid": None,
                "transport": {k: v for k, v in tr.items() if k not in ("history",)}, "energy": sol.summary["energy"]}
    report = analyze_scene(scene, out, st, dim=dim, workers=2, use_cache=False, reuse=False)
    wall = time.perf_counter() - t0
    summary = json.loads((out / "summary.json").read_text())
    import csv

    with open(out / "grids" / "workplane.csv") as f:
        rows = list(csv.DictReader(f))
    pts = np.array([[float(r["x"]), float(r["y"]), float(r["z"])] for r in rows])
    e = np.array([float(r["illuminance"]) for r in rows])
    np.savez(out / "workplane.npz", points=pts, illuminance=e)
    cpu, peak = _usage()
    tr = summary.get("transport", {})
    return {"elements": summary["counts"]["elements"], "method": spec["method"], "wall": wall,
            "cpu": cpu, "peak_gb": peak,
            "links": tr.get("links"), "links_per_element": tr.get("links_per_element"),
            "rounds": tr.get("rounds"), "sweeps": summary["solver"]["iterations"],
            "solve_s": summary["timings"].get("solve"), "timings": summary["timings"],
            "E_avg": report["grids"]["workplane"]["E_avg"], "grid": str(out / "workplane.npz"),
            "transport": {k: v for k, v in tr.items() if k not in ("history",)},
            "energy": summary["energy"]}


def _usage() -> tuple[float, float]:
    """(CPU s, peak GB) of this process and its finished worker processes: the CPU summed, the
    memory this process's peak plus the largest worker's (an upper bound of the two at once)."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime
    return cpu, (me.ru_maxrss + kids.ru_maxrss) * 1024 / 1e9


def run_child(spec: dict, timeout: float, *, reuse: bool = False) -> dict:
    """The child's record (also kept as OUT/record.json; ``reuse``: read it back if there)."""
    saved = Path(spec["out"]) / "record.json"
    if reuse and saved.is_file():
        return json.loads(saved.read_text())
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, __file__, "--child", json.dumps(spec)], capture_output=True,
                          text=True, timeout=timeout, env={**os.environ, "PYTHONPATH": str(C.ROOT)})
    if proc.returncode != 0:
        return {"method": spec["method"], "error": (proc.stderr.strip().splitlines() or ["?"])[-1],
                "wall": time.perf_counter() - t0}
    record = json.loads(proc.stdout.strip().splitlines()[-1])
    saved.parent.mkdir(parents=True, exist_ok=True)  # a --solve-only child writes no folder
    saved.write_text(json.dumps(record))
    return record


def areas_for(target: int) -> tuple[float, float]:
    """(max_patch_area, max_element_area) m2 for about ``target`` elements of the floor."""
    from radiosity.mesh.budget import estimate, polygon_areas
    from radiosity.scene.load import load_scene

    areas = polygon_areas(load_scene(FLOOR))
    e = float(areas.sum()) / target
    for _ in range(20):  # the estimate counts the grids' ceilings: adjust to the target
        n = estimate(areas, ELEMENTS_PER_PATCH * e, e).elements
        if abs(n / target - 1) < 0.01:
            break
        e *= n / target
    return ELEMENTS_PER_PATCH * e, e


def compare(a: dict, b: dict) -> tuple[float, float]:
    """(mean difference, 95th-percentile point difference) of b's work plane against a's."""
    if a.get("grid") is None or b.get("grid") is None:
        return None, None
    ga, gb = np.load(a["grid"]), np.load(b["grid"])
    ea, eb = ga["illuminance"], gb["illuminance"]
    if len(ea) != len(eb) or not np.allclose(ga["points"], gb["points"]):
        return float("nan"), float("nan")
    return float(eb.mean() / ea.mean() - 1), float(np.percentile(np.abs(eb / np.maximum(ea, 1e-9) - 1), 95))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", default="10000,40000,100000,200000,500000,1000000",
                   help="target element counts (comma separated)")
    p.add_argument("--matrix-max", type=int, default=250_000, help="largest size the matrix path runs at")
    p.add_argument("--methods", default="matrix,hierarchical")
    p.add_argument("--link-tolerance", type=float, help="override the preset's link_tolerance")
    p.add_argument("--timeout", type=float, default=3600.0, help="seconds a run may take")
    p.add_argument("--solve-only", action="store_true",
                   help="solve only (no work plane, no files): the crossover of `transport = auto`")
    p.add_argument("--mitsuba", action="store_true", help="compare the work plane with Mitsuba 3")
    p.add_argument("--mitsuba-size", type=int, default=200_000)
    p.add_argument("--mitsuba-spp", type=int, default=1 << 18, help="samples per work-plane tile")
    p.add_argument("--reuse", metavar="DIR", help="an earlier run's output folder: reuse its runs where saved")
    p.add_argument("--child", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child:
        print(json.dumps(child(json.loads(args.child))))
        return 0
    print(C.machine_line())
    sizes = [int(s) for s in args.sizes.split(",")]
    methods = args.methods.split(",")
    tmp = Path(args.reuse) if args.reuse else Path(tempfile.mkdtemp(prefix="radiosity-scale-"))
    results = {}
    rows = []
    for n in sizes:
        patch, element = areas_for(n)
        for method in methods:
            if method == "matrix" and n > args.matrix_max:
                continue
            spec = {"method": method, "patch": patch, "element": element, "out": str(tmp / f"{method}-{n}"),
                    "bypass_guard": method == "matrix", "link_tolerance": args.link_tolerance,
                    "solve_only": args.solve_only}
            print(f"running {method} at about {n} elements (element {element:.4g} m2) ...", flush=True)
            r = run_child(spec, args.timeout, reuse=args.reuse is not None)
            results[(n, method)] = r
            if "error" in r:
                rows.append([n, method, "-", "-", "-", "-", "-", "-", "-", "-", "-", "-", r["error"][:60]])
                continue
            ref = results.get((n, "matrix"))
            d_mean, d_p95 = compare(ref, r) if ref and "error" not in ref and method != "matrix" else (None, None)
            if args.solve_only and ref and "error" not in ref and method != "matrix":
                d_mean = r["energy"]["absorbed_lm"] / ref["energy"]["absorbed_lm"] - 1  # flux absorbed
            rows.append([r["elements"], method + (" (guard bypassed)" if method == "matrix" else ""),
                         r["wall"], r["cpu"], r["peak_gb"], r["links"], r["links_per_element"], r["sweeps"],
                         r["rounds"], r["solve_s"], r["E_avg"], C.pct(d_mean) if d_mean is not None else "-",
                         C.pct(d_p95) if d_p95 is not None else "-"])
            C.table(["elements", "method", "wall s", "CPU s", "peak GB", "links", "links/el", "sweeps", "rounds",
                     "solve s", "E_avg lx", "vs matrix mean", "vs matrix p95"], rows[-1:])
    C.table(["elements", "method", "wall s", "CPU s", "peak GB", "links", "links/el", "sweeps", "rounds",
             "solve s", "E_avg lx", "vs matrix mean", "vs matrix p95"], rows,
            title="office floor, analyze (solve + work plane + files), one child process per run")
    stage_rows = []
    for (n, method), r in results.items():
        if "error" in r:
            continue
        t = r["timings"]
        stage_rows.append([r["elements"], method] + [t.get(k) for k in ("meshing", "form_factors", "direct_light",
                                                                       "solve", "grids", "export")])
        if method == "hierarchical":
            ht = r["transport"].get("timings", {})
            stage_rows[-1] += [ht.get("tree"), ht.get("refine"), ht.get("solve")]
        else:
            stage_rows[-1] += ["-", "-", "-"]
    C.table(["elements", "method", "meshing", "form factors / leaf rays", "direct", "solve", "grids", "export",
             "tree", "refine", "push-pull"], stage_rows, title="stage times, seconds")
    if args.mitsuba:
        mitsuba_compare(args, tmp)
    print(f"outputs in {tmp}")
    return 0


# --- Mitsuba 3 ---------------------------------------------------------------------------------

#: side of the irradiancemeter squares at the compared work-plane points, m
METER = 0.1
#: work-plane points compared with Mitsuba (every k-th of the grid's)
MITSUBA_POINTS = 96


def mitsuba_compare(args, tmp: Path):
    """Mitsuba 3 irradiancemeters at work-plane points against our grid, downlights off."""
    from radiosity.scene.load import load_scene

    mi = mitsuba_module()
    scene = load_scene(FLOOR)
    dim = {lum.name: 0.0 for lum in scene.luminaires}
    patch, element = areas_for(args.mitsuba_size)
    ours = {}
    for method in ("hierarchical", "matrix"):
        if method == "matrix" and args.mitsuba_size > args.matrix_max:
            continue
        spec = {"method": method, "patch": patch, "element": element, "out": str(tmp / f"mitsuba-{method}"),
                "bypass_guard": method == "matrix", "dim": dim, "link_tolerance": args.link_tolerance}
        print(f"running {method} at about {args.mitsuba_size} elements, downlights off ...", flush=True)
        r = run_child(spec, args.timeout, reuse=args.reuse is not None)
        if "error" in r:
            print(method, "failed:", r["error"])
            continue
        ours[method] = r
    g = np.load(ours["hierarchical"]["grid"])
    pick = np.linspace(0, len(g["points"]) - 1, MITSUBA_POINTS).astype(int)
    points = g["points"][pick]
    saved = tmp / f"mitsuba-reference-{args.mitsuba_spp}.npz"  # 18 min at load 8: kept for --reuse
    if args.reuse and saved.is_file() and np.allclose(np.load(saved)["points"], points):
        z = np.load(saved)
        ref, noise, t_mi = z["illuminance"], z["noise"], float(z["seconds"])
    else:
        t0 = time.perf_counter()
        ref, noise = mitsuba_points(mi, Path(ours["hierarchical"]["grid"]).parent, points, args.mitsuba_spp)
        t_mi = time.perf_counter() - t0
        np.savez(saved, points=points, illuminance=ref, noise=noise, seconds=t_mi)
    rows = []
    for method, r in ours.items():
        e = np.load(r["grid"])["illuminance"][pick]
        rel = e / ref - 1
        rows.append([r["elements"], method, len(points), ref.mean(), e.mean(), C.pct(e.mean() / ref.mean() - 1),
                     C.pct(np.percentile(np.abs(rel), 95)), C.pct(np.abs(rel).max()), C.pct(np.median(noise / ref)),
                     r["wall"], t_mi])
    C.table(["elements", "method", "points", "Mitsuba mean lx", "ours mean lx", "mean diff", "p95 point",
             "worst point", "Mitsuba noise (1 sd)", "our wall s", "Mitsuba s"], rows,
            title=f"work plane against Mitsuba 3 scalar_rgb path tracing (downlights off: the 24 panels), "
                  f"{args.mitsuba_spp} samples per point")


def mitsuba_module():
    try:
        import mitsuba as mi
    except ImportError as exc:
        raise SystemExit("Mitsuba 3 is not installed: pip install mitsuba") from exc
    mi.set_variant("scalar_rgb")
    return mi


def mitsuba_points(mi, sol_dir: Path, points: np.ndarray, spp: int):
    """((k,) lux, (k,) lux one standard deviation): Mitsuba's irradiance at work-plane points
    (a METER-wide square facing up at each, an irradiancemeter; two half renders estimate the
    noise), the solved scene's element triangles per material with diffuse BSDFs of the same
    (effective) reflectance and area emitters of radiance E / pi on the emitting elements."""
    import trimesh

    from radiosity.results.solution import Solution
    from raytrace.optics.colour import LUMINOUS

    sol = Solution.load(sol_dir)
    folder = Path(tempfile.mkdtemp(prefix="mitsuba-floor-"))
    tri, elem = _element_triangles(sol)
    desc = {"type": "scene", "integrator": {"type": "path", "max_depth": -1}}
    for mid in np.unique(sol.material_id):
        sel = sol.material_id[elem] == mid
        if not sel.any():
            continue
        t = tri[sel]
        mesh = trimesh.Trimesh(vertices=t.reshape(-1, 3), faces=np.arange(len(t) * 3).reshape(-1, 3), process=False)
        path = folder / f"m{mid}.ply"
        mesh.export(path)
        rho = sol.reflectance[sol.material_id == mid][0]
        emit = sol.emittance[sol.material_id == mid][0]
        shape = {"type": "ply", "filename": str(path), "face_normals": True,
                 "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [float(v) for v in rho]}}}
        if np.any(emit > 0):
            shape["emitter"] = {"type": "area", "radiance": {"type": "rgb",
                                                             "value": [float(v) / np.pi for v in emit]}}
        desc[f"m{mid}"] = shape
    for k, (x, y, z) in enumerate(points):
        desc[f"meter{k:04d}"] = {
            "type": "rectangle",
            "to_world": mi.ScalarTransform4f().translate([float(x), float(y), float(z)]).scale([0.5 * METER, 0.5 * METER, 1.0]),
            # the sampler's seed makes every sensor distinct (the parser shares equal dictionaries)
            "sensor": {"type": "irradiancemeter", "sampler": {"type": "independent", "sample_count": spp, "seed": k},
                       "film": {"type": "hdrfilm", "width": 1, "height": 1, "rfilter": {"type": "box"},
                                "pixel_format": "rgb"}}}
    sc = mi.load_dict(desc)
    out = np.zeros(len(points))
    noise = np.zeros(len(points))
    for i, sensor in enumerate(sc.sensors()):
        # the scene's sensors are not in the dictionary's order: match each to its point
        box = sensor.get_shape().bbox()
        centre = 0.5 * (np.array(box.min) + np.array(box.max))
        k = int(np.argmin(np.linalg.norm(points - centre, axis=1)))
        halves = [float(np.array(mi.render(sc, sensor=i, spp=spp // 2, seed=h)).reshape(-1, 3)[0] @ LUMINOUS)
                  for h in (1, 2)]
        out[k] = 0.5 * (halves[0] + halves[1])
        noise[k] = 0.5 * abs(halves[0] - halves[1])
    return out, noise


def _element_triangles(sol):
    c = sol.elem_corners
    quad = c[:, 3] >= 0
    a = sol.vertices[c[:, [0, 1, 2]]]
    b = sol.vertices[c[quad][:, [0, 2, 3]]]
    keep = ~sol.hidden
    elem = np.concatenate([np.arange(len(c)), np.flatnonzero(quad)])
    tri = np.concatenate([a, b])
    sel = keep[elem]
    return tri[sel], elem[sel]


if __name__ == "__main__":
    sys.exit(main())
