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

The hierarchical column: the same zones with ``transport = "hierarchical"`` (each zone's own
hierarchy on its worker, `radiosity.transport.zone_hierarchy`) against the whole scene by the
hierarchy; per zone its links, links per element, seconds and the worker's memory. Every run's
error is measured against the whole scene by the matrix (the exact system of the same mesh):
each room's (surfaces named ROOM-...) mean illuminance and each surface's.

    python benchmarks/zones.py --preset balanced --link-tolerance 1e-5
    python benchmarks/zones.py --preset balanced --whole-only     # the whole runs, per room

A last table gives per room the whole matrix's and each hierarchy's mean illuminance (lux), the
error, and the room's worst surface.

Timings are noisy on a shared machine: compare the rows of one run.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from radiosity.transport.zone_parts import rss

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "sample_rooms" / "building" / "scene.toml"


def _errors(sol, ref, labels) -> tuple[float, float, float]:
    """(worst room, worst surface, element p95) relative error of ``sol``'s illuminance against
    ``ref``'s (area-weighted means)."""
    vis = ~ref.hidden
    Hr, Hs = ref.irradiance[:, 1], sol.irradiance[:, 1]

    def worst(groups):
        out = 0.0
        for g in np.unique(groups[vis]):
            sel = vis & (groups == g)
            a = ref.area[sel]
            out = max(out, abs((a * Hs[sel]).sum() / (a * Hr[sel]).sum() - 1))
        return out

    rooms = np.array([labels[s].split("-")[0] for s in ref.surface_id])
    rel = np.abs(Hs[vis] - Hr[vis]) / np.maximum(Hr[vis], 1e-12)
    return worst(rooms), worst(ref.surface_id), float(np.percentile(rel, 95))


def _rooms_table(runs, whole, labels) -> None:
    """Per room: the whole matrix's mean illuminance, each hierarchy's and its error, and the
    room's worst surface by each (area-weighted means)."""
    vis = ~whole.hidden
    rooms = np.array([labels[s].split("-")[0] for s in whole.surface_id])
    hier = [n for n in runs if "hierarchy" in n]

    def mean(sol, sel):
        a = whole.area[sel]
        return float((a * sol.irradiance[sel, 1]).sum() / a.sum())

    print("\n| room | matrix lx | " + " | ".join(f"{n} lx | error | worst surface" for n in hier) + " |")
    print("|---|---|" + "---|---|---|" * len(hier))
    for g in np.unique(rooms[vis]):
        sel = vis & (rooms == g)
        ref = mean(whole, sel)
        cells = []
        for n in hier:
            sol = runs[n][0]
            worst = max(((mean(sol, sel & (whole.surface_id == s)) / mean(whole, sel & (whole.surface_id == s)) - 1,
                          labels[s]) for s in np.unique(whole.surface_id[sel])), key=lambda t: abs(t[0]))
            cells.append(f"{mean(sol, sel):.3f} | {100 * (mean(sol, sel) / ref - 1):+.2f} % | "
                         f"{worst[1]} {100 * worst[0]:+.2f} %")
        print(f"| {g} | {ref:.3f} | " + " | ".join(cells) + " |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--preset", default=None, help="the scene's preset unless given (draft, balanced, ...)")
    ap.add_argument("--link-tolerance", type=float, default=None, help="the hierarchy's (default: the preset's)")
    ap.add_argument("--max-patch-area", type=float, default=None, help="m2 (default: the scene's preset)")
    ap.add_argument("--elements-per-patch", type=int, default=1)
    ap.add_argument("--whole-only", action="store_true", help="only the whole scene, by the matrix and the hierarchy")
    args = ap.parse_args()
    cache = tempfile.mkdtemp(prefix="zones-bench-cache-")
    os.environ["RADIOSITY_CACHE"] = cache  # the workers inherit it; nothing read from an old run

    from radiosity.formfactors.stage import form_factors
    from radiosity.mesh.build import build_mesh
    from radiosity.pipeline import scene_settings, solve_scene
    from radiosity.scene.load import load_scene

    scene = load_scene(SCENE)
    over = {}
    if args.preset:
        over["preset"] = args.preset
    if args.link_tolerance:
        over["link_tolerance"] = args.link_tolerance
    if args.max_patch_area:
        over.update(max_patch_area=args.max_patch_area, max_element_area=args.max_patch_area / args.elements_per_patch)
    labels = [s.label for s in scene.surfaces]
    runs = {}
    for name, zones, transport, workers in (("whole matrix", "none", "matrix", 1), ("zoned matrix", None, "matrix", 0),
                                            ("whole hierarchy", "none", "hierarchical", 1),
                                            ("zoned hierarchy", None, "hierarchical", 0)):
        if args.whole_only and zones is None:
            continue
        settings = scene_settings(scene, transport=transport, **({"zones": zones} if zones else {}), **over)
        rss0 = rss()
        t0 = time.perf_counter()
        sol = solve_scene(scene, settings, workers=workers or args.workers, use_cache=zones is not None)
        runs[name] = (sol, time.perf_counter() - t0, rss() - rss0, settings)
    whole, _, _, whole_settings = runs["whole matrix"]
    mesh = build_mesh(scene, whole_settings.max_patch_area, whole_settings.max_element_area)
    ff, _ = form_factors(mesh, whole_settings, backend=whole.summary["form_factors"]["backend"])  # cached: bytes
    whole_bytes = sum(int(a.nbytes) for a in (ff.matrix.data, ff.matrix.indices, ff.matrix.indptr))

    print(f"{SCENE.relative_to(ROOT)}: {mesh.n_patches} patches, {mesh.n_elements} elements, "
          f"backend {whole.summary['form_factors']['backend']}, tolerance {whole_settings.tolerance:g}, "
          f"link_tolerance {whole_settings.link_tolerance:g}, rays {whole_settings.rays}")
    for name in ("zoned matrix", "zoned hierarchy"):
        if name not in runs:
            continue
        z = runs[name][0].summary["zones"]
        print(f"{name}: {z['count']} zones ({z['method']}) on {args.workers} workers, transport {z['transport']}, "
              f"{z['rounds']} rounds, last change {z['change']:.2e}, {z['exchanged_lm']:.1f} lm through the openings")
    print("\n| run | wall s | form factors s | solve s | links | bytes kept | memory added | worst room | "
          "worst surface | element p95 |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, (sol, wall, grown, _) in runs.items():
        t = sol.summary["timings"]
        tr = sol.summary.get("transport") or {}
        z = sol.summary.get("zones")
        kept = sum(p["bytes"] for p in z["per_zone"]) if z else tr.get("bytes", whole_bytes)
        mem = (f"max {max(p['rss_growth_bytes'] for p in z['per_zone']) / 1e6:.0f} MB a zone's worker" if z
               else f"{grown / 1e6:.0f} MB (this process)")
        room, surf, p95 = _errors(sol, whole, labels)
        links = tr.get("links", "")
        print(f"| {name} | {wall:.2f} | {t.get('form_factors', 0):.2f} | {t.get('solve', 0):.2f} | {links} | "
              f"{kept / 1e6:.2f} MB | {mem} | {100 * room:.3f} % | {100 * surf:.3f} % | {100 * p95:.3f} % |")
    per_el = [f"{n}: {runs[n][0].summary['transport']['links_per_element']:.1f}" for n in runs
              if "hierarchy" in n and runs[n][0].summary.get("transport")]
    print("\n| links/el | " + " | ".join(per_el) + " |")
    _rooms_table(runs, whole, labels)
    if args.whole_only:
        return
    zm, zh = runs["zoned matrix"][0].summary["zones"], runs["zoned hierarchy"][0].summary["zones"]
    print("\n| zone | elements | matrix: rows bytes | of the whole's | seconds | worker memory added | "
          "hierarchy: links | links/el | seconds | bytes kept | worker memory added | worker RSS |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for m, h in zip(zm["per_zone"], zh["per_zone"]):
        print(f"| {m['name']} | {m['elements']} | {m['bytes'] / 1e6:.3f} MB | {100 * m['bytes'] / whole_bytes:.0f} % | "
              f"{m['seconds']:.2f} | {m['rss_growth_bytes'] / 1e6:.0f} MB | {h['links']} | "
              f"{h['links_per_element']:.1f} | {h['seconds']:.2f} | {h['bytes'] / 1e6:.2f} MB | "
              f"{h['rss_growth_bytes'] / 1e6:.0f} MB | {h['rss_bytes'] / 1e6:.0f} MB |")
    print("\nerrors against the whole scene by the matrix (area-weighted mean illuminance per room, per surface; "
          "per element the 95th percentile)")


if __name__ == "__main__":
    main()
