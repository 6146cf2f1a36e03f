"""The memory guard against what a solve really holds: the open-plan floor of issue 19 item 7.

Scene (written here): an open-plan office floor 30 x 20 x 3 m, eight 0.4 x 0.4 m columns, a
6 x 4 m service core, twelve 0.05 m thick partitions 1.5 m high, 24 desks, 96 point luminaires
(about 1,700 m2 of surface).

1. The guard's estimate (`radiosity.mesh.budget.check_budget` with a budget of 1 PB, so it
   only estimates) at the balanced preset and at max_patch_area = 0.035, max_element_area =
   0.0088 (about 205k elements): elements, patches, the row bound, the bytes it plans for, and
   what the dense estimate (E x P x 16 B, the guard before this change) said; whether this
   machine's budget (0.75 x the memory available now) lets it run.
2. Solves in a fresh child process each (``--measure``: balanced; ``--large``: also the 205k
   mesh, about 2.5 minutes and 6 GB): elements, non-zeros of F (per element), seconds, the
   child's peak RSS, the RSS growth over the process after imports and scene loading, and the
   guard's estimate for the same run.

    python benchmarks/memory_guard.py               # estimates only, seconds
    python benchmarks/memory_guard.py --measure     # + the balanced solve (about 30 s)
    python benchmarks/memory_guard.py --large       # + the 205k solve (run it once)
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import _common as C

sys.path.insert(0, str(C.ROOT))

LARGE = {"max_patch_area": 0.035, "max_element_area": 0.0088}


def open_plan_text() -> str:
    """The open-plan floor as a scene file (TOML)."""
    lines = ['[scene]', 'name = "open-plan floor 30 x 20 m"',
             '[materials.wall]', 'reflectance = 0.5', '[materials.floor]', 'reflectance = 0.2',
             '[materials.ceiling]', 'reflectance = 0.8', '[materials.desk]', 'reflectance = 0.4',
             '[[surfaces]]', 'box = { min = [0, 0, 0], max = [30, 20, 3] }', 'material = "wall"']

    def solid(lo, hi, material):
        lines.extend(['[[surfaces]]', f'box = {{ min = {lo}, max = {hi} }}', 'facing = "outward"',
                      f'material = "{material}"'])

    for x in (6.0, 12.0, 18.0, 24.0):  # columns
        for y in (6.0, 14.0):
            solid([x - 0.2, y - 0.2, 0], [x + 0.2, y + 0.2, 3], "wall")
    solid([13.0, 8.0, 0], [19.0, 12.0, 3], "wall")  # the core
    for i in range(6):  # partitions along x, two rows
        x = 2.0 + 4.5 * i
        solid([x, 4.0, 0], [x + 3.0, 4.05, 1.5], "wall")
        solid([x, 16.0, 0], [x + 3.0, 16.05, 1.5], "wall")
    for i in range(6):  # desks: two rows of pairs
        x = 2.5 + 4.5 * i
        for y in (1.5, 2.5, 17.0, 18.0):
            solid([x, y, 0.72], [x + 1.6, y + 0.8, 0.75], "desk")
    k = 0
    for x in [1.875 + 3.75 * i for i in range(8)]:  # 8 x 12 luminaires
        for y in [0.833 + 1.667 * j for j in range(12)]:
            if 12.8 < x < 19.2 and 7.8 < y < 12.2:
                continue  # above the core
            lines.extend(['[[luminaires]]', f'name = "l{k}"', f'position = [{x:.3f}, {y:.3f}, 2.9]',
                          'intensity = 600'])
            k += 1
    lines.extend(['[[grids]]', 'name = "workplane"', 'height = 0.8', 'spacing = 1.0', 'margin = 0.5'])
    return "\n".join(lines) + "\n"


def settings_for(scene, which: str):
    from radiosity.pipeline import scene_settings

    st = scene_settings(scene)
    return replace(st, **LARGE) if which == "large" else st


def estimates(path: Path):
    from radiosity.formfactors import choose_backend, probe_renderer
    from radiosity.mesh import budget
    from radiosity.scene.load import load_scene

    scene = load_scene(path)
    backend = choose_backend(probe_renderer()[0])
    avail = budget.available_memory()
    rows = []
    for which in ("balanced", "large"):
        st = settings_for(scene, which)
        for b in ("raycast", "hemicube"):
            est = budget.check_budget(scene, st, memory=1 << 50, backend=b)
            dense = est.elements * (est.patches * 16 + 400)  # the guard before: E P 16 B + mesh
            runs = est.bytes <= budget.MEMORY_FRACTION * avail
            rows.append([which, b + (" (auto)" if b == backend else ""), est.elements, est.patches,
                         est.row_entries, est.bytes / 1e9, dense / 1e9, "runs" if runs else "refused"])
    C.table(["mesh", "backend", "elements", "patches", "row bound", "estimate (GB)",
             "dense estimate before (GB)", f"here ({avail / 1e9:.1f} GB available)"], rows,
            title="1. The guard's estimate (counts from the areas; no meshing)")


def child(spec: dict) -> dict:
    """One solve (runs in a fresh process): counts, nnz, seconds, peak RSS, the estimate."""
    import radiosity.formfactors.stage as ff_stage
    import radiosity.pipeline as pipeline
    from radiosity.mesh import budget
    from radiosity.scene.load import load_scene

    scene = load_scene(spec["path"])
    st = settings_for(scene, spec["which"])
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    seen = {}
    inner_ff, inner_check = ff_stage.compute_form_factors, pipeline.check_budget

    def recording(*args, **kwargs):
        ff = inner_ff(*args, **kwargs)
        seen["nnz"] = int(ff.matrix.nnz)
        return ff

    def checking(*args, **kwargs):
        est = inner_check(*args, **kwargs)
        seen["estimate"] = est.bytes
        seen["row_bound"] = est.row_entries
        return est

    ff_stage.compute_form_factors, pipeline.check_budget = recording, checking
    t0 = time.perf_counter()
    sol = pipeline.solve_scene(scene, st, use_cache=False)
    seconds = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    n = sol.summary["counts"]["elements"]
    return {"which": spec["which"], "elements": n, "patches": sol.summary["counts"]["patches"],
            "nnz": seen["nnz"], "per_element": seen["nnz"] / n, "row_bound": seen["row_bound"],
            "seconds": seconds, "peak_mb": peak, "growth_mb": peak - base,
            "estimate_mb": seen["estimate"] / 1e6, "budget_fraction": budget.MEMORY_FRACTION}


def measured(path: Path, sizes):
    rows = []
    for which in sizes:
        proc = subprocess.run([sys.executable, __file__, "--child", json.dumps({"path": str(path), "which": which})],
                              capture_output=True, text=True, cwd=C.ROOT)
        if proc.returncode != 0:
            print(proc.stderr[-2000:])
            continue
        r = json.loads(proc.stdout.strip().splitlines()[-1])
        rows.append([which, r["elements"], r["patches"], r["nnz"], r["per_element"], r["row_bound"],
                     r["seconds"], r["peak_mb"], r["growth_mb"], r["estimate_mb"],
                     r["estimate_mb"] / max(r["growth_mb"], 1e-9)])
    C.table(["mesh", "elements", "patches", "nnz(F)", "nnz / element", "row bound", "seconds",
             "peak RSS (MB)", "growth over imports (MB)", "guard's estimate (MB)", "estimate / growth"],
            rows, title="2. Measured solves (fresh process each)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--measure", action="store_true")
    ap.add_argument("--large", action="store_true")
    ap.add_argument("--child")
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(json.loads(args.child))))
        return
    print(C.machine_line(), "\n", flush=True)
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "open_plan.toml"
        path.write_text(open_plan_text())
        estimates(path)
        sizes = (["balanced"] if args.measure or args.large else []) + (["large"] if args.large else [])
        if sizes:
            measured(path, sizes)


if __name__ == "__main__":
    main()
