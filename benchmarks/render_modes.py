"""Photon maps, measured: photons traced and stored per second, kd-tree build, lookups per second.

For the Cornell box and the corridor with a mirror (sample_rooms/, solved at the draft preset:
the photon tracer reads only the geometry and materials):

1. Photon tracing (`raytrace.photons.trace`) of the global map at two counts, and of the
   caustic map (projection map included) where the scene has a specular material: photons
   emitted per second, photons stored per second, rays per second. Baseline in the same run:
   the bare Embree intersector's first-hit rays per second on rays of the same count leaving
   the sources (the floor under any tracer).
2. The kd-tree (scipy cKDTree, balanced): build time of the global map; the k-nearest
   cone-filtered estimate (`PhotonMap.irradiance`, k = 50) and the precomputed lookup
   (`PhotonMap.lookup`, Christensen 1999) in lookups per second at surface points where
   random rays land, with the lookup's mean relative difference from the full estimate.
   Baseline: brute-force k-nearest (numpy argpartition over all photons) on a few queries.

    python benchmarks/render_modes.py            # about 1-2 minutes on 2 cores
    python benchmarks/render_modes.py --quick    # smaller counts
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common  # noqa: E402

SCENES = {"cornell": _common.CORNELL, "corridor": _common.ROOT / "sample_rooms" / "corridor_mirror" / "scene.toml"}


def table(header, rows) -> str:
    widths = [max(len(str(h)), *(len(str(r[i])) for r in rows)) for i, h in enumerate(header)]
    line = lambda cells: "| " + " | ".join(str(c).ljust(w) for c, w in zip(cells, widths)) + " |"  # noqa: E731
    return "\n".join([line(header), "|" + "|".join("-" * (w + 2) for w in widths) + "|"] + [line(r) for r in rows])


def arrays_of(path):
    from radiosity.pipeline import scene_settings, solve_scene
    from radiosity.results.render import scene_arrays
    from radiosity.scene.load import load_scene

    scene = load_scene(path)
    sol = solve_scene(scene, scene_settings(scene, preset="draft"), use_cache=False)
    return scene_arrays(scene, sol)


def landing_points(ps, n, rng):
    """(points, normals) where n random rays from random photon-emission origins land."""
    from raytrace.photons.tracing import emit

    o, d, _, _, _ = emit(ps, n, rng)
    h = ps.isect.intersect(o, d, tmin=ps.offset)
    ok = np.flatnonzero(h.hit & ~h.backface)
    p = o[ok] + h.t[ok, None] * d[ok]
    return p, ps.normal[h.triangle[ok]]


def bench(name, path, counts, n_queries, trace_rows, tree_rows):
    from raytrace.photons import PhotonScene, ProjectionMap, trace
    from raytrace.photons.maps import PhotonMap
    from raytrace.photons.tracing import emit

    arrays = arrays_of(path)
    ps = PhotonScene(arrays)
    rng = np.random.default_rng(0)
    trace(ps, 2000, mode="global")  # numba warm-up
    for n in counts:
        o, d, _, _, _ = emit(ps, n, rng)
        t0 = time.perf_counter()
        ps.isect.intersect(o, d, tmin=ps.offset)
        t_base = time.perf_counter() - t0
        res = trace(ps, n, mode="global", seed=1)
        st = res.stats
        trace_rows.append([name, "global", n, f"{st['seconds']:.2f}", f"{n / st['seconds'] / 1e3:.0f}",
                           f"{st['stored'] / st['seconds'] / 1e3:.0f}", f"{st['rays'] / st['seconds'] / 1e6:.2f}",
                           f"{n / t_base / 1e6:.2f}"])
    if ps.scatters.any():
        n = counts[-1]
        t0 = time.perf_counter()
        proj = ProjectionMap(ps)
        t_proj = time.perf_counter() - t0
        res = trace(ps, n, mode="caustic", seed=2, projection=proj)
        st = res.stats
        trace_rows.append([name, f"caustic (+{t_proj:.2f} s projection map, "
                                 f"{100 * sum(proj.fraction.values()) / max(len(proj.fraction), 1):.1f} % of sphere)",
                           n, f"{st['seconds']:.2f}", f"{n / st['seconds'] / 1e3:.0f}",
                           f"{st['stored'] / st['seconds'] / 1e3:.0f}", f"{st['rays'] / st['seconds'] / 1e6:.2f}", "-"])
    # kd-tree
    res = trace(ps, counts[-1], mode="global", seed=3)
    hits = res.hits
    t0 = time.perf_counter()
    pmap = PhotonMap(hits, k=50, max_radius=0.05 * arrays.diagonal)
    t_build = time.perf_counter() - t0
    q, qn = landing_points(ps, n_queries, rng)
    pmap.irradiance(q[:100], qn[:100])  # numba warm-up
    t0 = time.perf_counter()
    E_full = pmap.irradiance(q, qn)
    t_full = time.perf_counter() - t0
    t0 = time.perf_counter()
    pmap.precompute()
    t_pre = time.perf_counter() - t0
    t0 = time.perf_counter()
    E_look = pmap.lookup(q, qn)
    t_look = time.perf_counter() - t0
    yf, yl = E_full[:, 1], E_look[:, 1]
    ok = yf > 0
    rel = float(np.mean(np.abs(yl[ok] - yf[ok]) / yf[ok])) if ok.any() else float("nan")
    bias = float(yl[ok].sum() / yf[ok].sum() - 1) if ok.any() else float("nan")
    # brute force baseline on a few queries
    nb = min(200, len(q))
    t0 = time.perf_counter()
    for x in q[:nb]:
        d2 = ((hits.position - x) ** 2).sum(axis=1)
        np.argpartition(d2, 50)[:50]
    t_brute = time.perf_counter() - t0
    tree_rows.append([name, len(hits), f"{t_build:.2f}", f"{len(q) / t_full / 1e3:.1f}",
                      f"{t_pre:.2f}", f"{len(q) / t_look / 1e3:.1f}", f"{100 * rel:.1f} / {100 * bias:+.1f}",
                      f"{nb / t_brute / 1e3:.2f}"])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--scenes", nargs="+", default=list(SCENES), choices=list(SCENES))
    p.add_argument("--counts", type=int, nargs="+", default=[50_000, 200_000])
    p.add_argument("--queries", type=int, default=50_000)
    p.add_argument("--quick", action="store_true")
    args = p.parse_args(argv)
    if args.quick:
        args.counts, args.queries = [20_000, 50_000], 10_000
    trace_rows, tree_rows = [], []
    for name in args.scenes:
        bench(name, SCENES[name], args.counts, args.queries, trace_rows, tree_rows)
    print("\nPhoton tracing (baseline: bare Embree first hits of as many source rays)\n")
    print(table(["scene", "map", "photons", "seconds", "k photons/s", "k stored/s", "M rays/s",
                 "baseline M rays/s"], trace_rows))
    print("\nkd-tree (k = 50, cone filter; baseline: brute-force k-nearest)\n")
    print(table(["scene", "photons", "build (s)", "k full lookups/s", "precompute (s)",
                 "k precomputed lookups/s", "lookup vs full: mean |diff| / bias (%)",
                 "baseline k lookups/s"], tree_rows))


if __name__ == "__main__":
    main()
