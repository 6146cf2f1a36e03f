"""The office at growing patch counts: time per stage, peak memory, sweeps, non-zeros of F.

Scene: sample_rooms/office/scene.toml with elements = patches: `scene_settings(scene)` (the
balanced preset: hemicube 128, 1024 rays, tolerance 1e-4, Gauss-Seidel), then
`dataclasses.replace(settings, max_patch_area=a, max_element_area=a)` with `a` chosen so the mesh
has about 1k, 5k and 20k patches (--sizes).

Each run is `solve_scene(scene, settings, workers=2, use_cache=False)` followed by
`radiosity.results.export.export(sol, tmpdir / "x.vtp")`, in a fresh child process so its peak RSS
(`resource.getrusage(RUSAGE_SELF).ru_maxrss`) is its own; with the hemicube backend the two form-
factor workers are processes of their own, reported apart (RUSAGE_CHILDREN: the largest; below
`parallel.MIN_PARALLEL_ELEMENTS` elements the rows are computed in the solving process itself).
Stage times come from `sol.summary["timings"]` (meshing, form_factors, solve) plus the export;
sweeps from `summary["solver"]["iterations"]`; nnz(F) is read from the FormFactors that
`compute_form_factors` returns (a wrapper in the child records it; nothing else changes).

The solve stage is split further (wrappers around the functions `solve_scene` calls): building
K (`patch_matrix`), the sweeps (`solve_patches`), and the gather to elements with the energy
balance (`gather_elements`, `energy_balance`).

Backends: the default ("auto", which picks raycast on llvmpipe) at every size, and the hemicube
at the sizes in --hemicube-sizes (default 1k and 5k; add 20000 for the 20k hemicube, which takes
longer than 5 minutes here: a run longer than --timeout seconds, default 300, is stopped and
reported as such).

    python benchmarks/office_scaling.py                   # about 1.5 minutes
    python benchmarks/office_scaling.py --hemicube-sizes 1000,5000,20000   # + up to 5 minutes
    python benchmarks/office_scaling.py --quick           # 1k and 5k only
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

import _common as C


def child(spec: dict) -> dict:
    """One solve + export (runs in a fresh process)."""
    import dataclasses

    import radiosity.formfactors.stage as ff_stage
    import radiosity.transport.system as system
    from radiosity.results.export import export
    from radiosity.pipeline import scene_settings, solve_scene
    from radiosity.scene.load import load_scene

    scene = load_scene(C.OFFICE)
    a, mesh = C.mesh_area_for(scene, spec["patches"])
    settings = dataclasses.replace(scene_settings(scene), max_patch_area=a, max_element_area=a,
                                   backend=spec["backend"])
    seen = {}
    inner = ff_stage.compute_form_factors

    def recording(*args, **kwargs):
        ff = inner(*args, **kwargs)
        seen["nnz"] = int(ff.matrix.nnz)
        seen["backend"] = ff.backend
        return ff

    ff_stage.compute_form_factors = recording
    # the solve stage, split: K = patch_matrix(F), the sweeps, the gather to elements + balance
    parts = {}

    def timing(fn, key):
        def wrapper(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                parts[key] = parts.get(key, 0.0) + time.perf_counter() - t0
        return wrapper

    system.patch_matrix = timing(system.patch_matrix, "K")
    system.solve_patches = timing(system.solve_patches, "sweeps")
    system.gather_elements = timing(system.gather_elements, "gather")
    system.flux_balance = timing(system.flux_balance, "gather")
    rss0 = C.peak_rss_mb()
    sol = solve_scene(scene, settings, workers=2, use_cache=False)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        export(sol, Path(tmp) / "x.vtp")
        t_export = time.perf_counter() - t0
    s = sol.summary
    return {"patches": s["counts"]["patches"], "elements": s["counts"]["elements"],
            "hidden": s["counts"]["hidden_elements"], "a": a, "backend": seen.get("backend"),
            "timings": dict(s["timings"], export=t_export), "solve_parts": parts,
            "sweeps": s["solver"]["iterations"],
            "converged": s["solver"]["converged"], "nnz": seen.get("nnz"),
            "rss_before_mb": rss0, "peak_rss_mb": C.peak_rss_mb(),
            "worker_peak_rss_mb": C.peak_rss_mb(resource.RUSAGE_CHILDREN)}


def run_child(patches, backend, timeout):
    spec = json.dumps({"patches": patches, "backend": backend})
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as cache:
        env["RADIOSITY_CACHE"] = cache
        t0 = time.perf_counter()
        try:
            p = subprocess.run([sys.executable, __file__, "--child", spec], capture_output=True,
                               text=True, timeout=timeout, env=env, cwd=C.ROOT)
        except subprocess.TimeoutExpired:
            return {"error": f"stopped after {timeout} s"}
        wall = time.perf_counter() - t0
    if p.returncode != 0:
        return {"error": f"exit {p.returncode}: {p.stderr.strip().splitlines()[-1:]}"}
    out = json.loads(p.stdout.strip().splitlines()[-1])
    out["wall"] = wall
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,5000,20000", help="target patch counts")
    ap.add_argument("--hemicube-sizes", default="1000,5000",
                    help="sizes also run with the hemicube (default 1000,5000; '' for none)")
    ap.add_argument("--timeout", type=int, default=300, help="seconds per run (default 300)")
    ap.add_argument("--quick", action="store_true", help="sizes 1000,5000")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(child(json.loads(args.child))))
        return
    if args.quick:
        args.sizes = args.hemicube_sizes = "1000,5000"
    sizes = [int(x) for x in args.sizes.split(",") if x]
    hemi = {int(x) for x in args.hemicube_sizes.split(",") if x}
    print(C.machine_line())
    print("office, elements = patches, balanced preset otherwise (R = 128, N = 1024, "
          "tolerance 1e-4), workers = 2, no cache; each run in a fresh process")
    print()
    runs = []
    for n in sizes:
        for backend in ["auto"] + (["hemicube"] if n in hemi else []):
            r = run_child(n, backend, args.timeout)
            runs.append((n, backend, r))
            msg = r.get("error") or f"{r['wall']:.1f} s"
            print(f"  {n} {backend}: {msg}", file=sys.stderr, flush=True)
    from radiosity.formfactors.parallel import MIN_PARALLEL_ELEMENTS

    rows = []
    for n, backend, r in runs:
        if "error" in r:
            rows.append([f"~{n}", backend, "-", "-", "-", "-", "-", "-", "-", "-", "-", r["error"],
                         "-"])
            continue
        t = r["timings"]
        name = backend if backend != "auto" else f"auto ({r['backend']})"
        sp = r["solve_parts"]
        rows.append([str(r["patches"]), name, f"{t['meshing']:.2f}", f"{t['form_factors']:.1f}",
                     f"{t['solve']:.2f} ({sp.get('K', 0):.2f} / {sp.get('sweeps', 0):.2f} / "
                     f"{sp.get('gather', 0):.2f})", f"{t['export']:.2f}",
                     ", ".join(f"{k} {v:.1f}" for k, v in t.items() if k not in
                               ("meshing", "form_factors", "solve", "export")) or "-",
                     f"{sum(t.values()):.1f}", f"{r['peak_rss_mb']:.0f}",
                     f"{r['worker_peak_rss_mb']:.0f}" if r["backend"] == "hemicube"
                     and r["elements"] >= MIN_PARALLEL_ELEMENTS else "-",
                     f"{r['sweeps']}{'' if r['converged'] else ' (not converged)'}",
                     f"{r['nnz'] / 1e6:.2f} M", f"{r['nnz'] / r['elements'] / r['patches']:.1%}"])
    C.table(["patches", "backend", "meshing s", "form factors s",
             "solve s (K / sweeps / gather)", "export s", "other stages s",
             "total s", "peak RSS MiB", "worker peak MiB", "sweeps", "nnz(F)", "density"], rows,
            title="Office scaling (elements = patches, workers = 2, tolerance 1e-4)")


if __name__ == "__main__":
    main()
