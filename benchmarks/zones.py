"""The zoned solve against the whole: sample_rooms/building (two storeys, four rooms, two doors
and a stair opening) solved whole in this process and zoned on a LocalCluster of W workers
(`radiosity.transport.zones`), in the same run.

Printed: wall time, form-factor and solve time of each; the exchange rounds and their last change;
per zone its elements, worker, form-factor and solve seconds, the bytes of its rows (CSR arrays:
what the worker keeps) against the whole scene's rows, and what building the zone's rows added
to its worker's resident memory (psutil); the zoned solution's error against the whole's: per
element (max, 95th percentile) and per surface (area-weighted mean illuminance, max).

    python benchmarks/zones.py                          # the sample at its draft mesh, 2 workers
    python benchmarks/zones.py --max-patch-area 0.1 --workers 2

Timings are noisy on a shared machine: compare the two rows of one run.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "sample_rooms" / "building" / "scene.toml"


def _rss() -> int:
    import psutil

    return int(psutil.Process().memory_info().rss)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--max-patch-area", type=float, default=None, help="m2 (default: the scene's preset)")
    ap.add_argument("--elements-per-patch", type=int, default=1)
    args = ap.parse_args()
    cache = tempfile.mkdtemp(prefix="zones-bench-cache-")
    os.environ["RADIOSITY_CACHE"] = cache  # the workers inherit it; nothing read from an old run

    from radiosity.formfactors.stage import form_factors
    from radiosity.mesh.build import build_mesh
    from radiosity.pipeline import scene_settings, solve_scene
    from radiosity.scene.load import load_scene

    scene = load_scene(SCENE)
    over = {}
    if args.max_patch_area:
        over = {"max_patch_area": args.max_patch_area,
                "max_element_area": args.max_patch_area / args.elements_per_patch}
    whole_settings = scene_settings(scene, zones="none", **over)
    zoned_settings = scene_settings(scene, **over)

    rss0 = _rss()
    t0 = time.perf_counter()
    whole = solve_scene(scene, whole_settings, workers=1)  # one process (its rows cached for the bytes)
    t_whole = time.perf_counter() - t0
    rss_whole = _rss() - rss0
    mesh = build_mesh(scene, whole_settings.max_patch_area, whole_settings.max_element_area)
    ff, _ = form_factors(mesh, whole_settings, backend=whole.summary["form_factors"]["backend"])
    whole_bytes = sum(int(a.nbytes) for a in (ff.matrix.data, ff.matrix.indices, ff.matrix.indptr))

    t0 = time.perf_counter()
    zoned = solve_scene(scene, zoned_settings, workers=args.workers, use_cache=False)
    t_zoned = time.perf_counter() - t0
    z = zoned.summary["zones"]
    tw, tz = whole.summary["timings"], zoned.summary["timings"]

    print(f"{SCENE.relative_to(ROOT)}: {mesh.n_patches} patches, {mesh.n_elements} elements, "
          f"backend {whole.summary['form_factors']['backend']}, tolerance {whole_settings.tolerance:g}")
    print(f"zones: {z['count']} ({z['method']}) on {args.workers} workers, {z['rounds']} rounds, "
          f"last change {z['change']:.2e}, {z['exchanged_lm']:.1f} lm through the openings\n")
    print("| run | wall s | form factors s | solve s | rows bytes | memory added |")
    print("|---|---|---|---|---|---|")
    print(f"| whole, 1 process | {t_whole:.2f} | {tw['form_factors']:.2f} | {tw['solve']:.2f} | "
          f"{whole_bytes / 1e6:.2f} MB | {rss_whole / 1e6:.0f} MB (this process) |")
    print(f"| zoned, {args.workers} workers (cluster start included) | {t_zoned:.2f} | {tz['form_factors']:.2f} | "
          f"{tz['solve']:.2f} | {sum(p['bytes'] for p in z['per_zone']) / 1e6:.2f} MB in all | "
          f"max {max(p['rss_growth_bytes'] for p in z['per_zone']) / 1e6:.0f} MB a zone |\n")
    print("| zone | elements | worker | form factors s | solve s (all rounds) | seconds | rows bytes | of the whole's | "
          "worker memory added | worker RSS |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for p in z["per_zone"]:
        print(f"| {p['name']} | {p['elements']} | {p['worker'].rsplit(':', 1)[-1]} | {p['form_factor_seconds']:.2f} | "
              f"{p['solve_seconds']:.2f} | {p['seconds']:.2f} | {p['bytes'] / 1e6:.3f} MB | "
              f"{100 * p['bytes'] / whole_bytes:.0f} % | {p['rss_growth_bytes'] / 1e6:.0f} MB | "
              f"{p['rss_bytes'] / 1e6:.0f} MB |")

    vis = ~whole.hidden
    Hw, Hz = whole.irradiance[vis, 1], zoned.irradiance[vis, 1]
    rel = np.abs(Hz - Hw) / np.maximum(Hw, 1e-12)
    worst = 0.0
    for s in np.unique(whole.surface_id[vis]):
        sel = whole.surface_id[vis] == s
        a = whole.area[vis][sel]
        ew, ez = (a * Hw[sel]).sum() / a.sum(), (a * Hz[sel]).sum() / a.sum()
        worst = max(worst, abs(ez - ew) / ew)
    print(f"\nzoned against whole: per element max {100 * rel.max():.4f} %, 95th percentile "
          f"{100 * np.percentile(rel, 95):.4f} %; per surface max {100 * worst:.4f} %")


if __name__ == "__main__":
    main()
