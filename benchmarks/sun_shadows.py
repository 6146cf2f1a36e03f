"""The cost of shadow rays that follow clear panes (`raytrace.panes.PaneShadows`) against plain
occlusion (the baseline, measured in the same run: the same render with `clear_panes` reporting
no pane, so every shadow ray is one occlusion query and stops at glass).

Scenes, solved at the draft preset and rendered with ``direct="rays"`` from their first view:
the glass lobby (a glass *solid* and mirrors: no clear pane, so the pane-aware rays take the
fast path) and the daylit office under the sun (sunny.toml: the facade glazing and the roof
light are clear panes, the sun's rays cross them). Columns: seconds per frame (the render only,
not the solve or H_direct), shadow rays, the frame's mean luminance (the plain-occlusion frame
misses the light through the panes), peak memory.

    python benchmarks/sun_shadows.py            # each view at 480 x 270, 4 samples per pixel
    python benchmarks/sun_shadows.py --quick    # 160 x 90
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from _common import ROOT, peak_rss_mb, table

SCENES = [("glass lobby", ROOT / "sample_rooms" / "glass_lobby" / "scene.toml"),
          ("daylit office, sun", ROOT / "sample_rooms" / "daylit_office" / "sunny.toml")]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="160 x 90 instead of 480 x 270")
    ap.add_argument("--samples", type=int, default=4, help="samples per pixel (default 4)")
    args = ap.parse_args()
    import raytrace.panes as panes
    from radiosity.pipeline import scene_settings, solve_scene
    from radiosity.results.render import camera_from_view, scene_arrays
    from radiosity.scene.load import load_scene
    from raytrace.integrator import RenderSettings, render
    from raytrace.optics.colour import LUMINOUS

    res = (160, 90) if args.quick else (480, 270)
    rows = []
    real = panes.clear_panes
    for name, path in SCENES:
        scene = load_scene(path)
        sol = solve_scene(scene, scene_settings(scene, preset="draft"), workers=1)
        arrays = scene_arrays(scene, sol, direct="rays")
        view = replace(scene.views[0], resolution=res)
        cam = camera_from_view(scene, view)
        n_panes = int(real(arrays).sum())
        render(arrays, camera_from_view(scene, replace(view, resolution=(8, 8))),
               RenderSettings(samples=1, direct="rays"))  # compile outside the timings
        base = None
        for label, fn in (("plain occlusion (baseline)", lambda s: np.zeros(len(s.triangles), bool)),
                          ("through clear panes", real)):
            panes.clear_panes = fn
            try:
                t0 = time.perf_counter()
                r = render(arrays, cam, RenderSettings(samples=args.samples, direct="rays", seed=0))
                t = time.perf_counter() - t0
            finally:
                panes.clear_panes = real
            base = t if base is None else base
            rows.append([name, f"{n_panes}", label, f"{t:.2f}", f"{t / base:.2f}",
                         f"{r.stats['rays']['shadow'] / 1e6:.2f}", f"{float(np.mean(r.image @ LUMINOUS)):.4g}",
                         f"{peak_rss_mb():.0f}"])
    table(["scene", "clear pane triangles", "shadow rays", "s / frame", "x baseline", "M shadow rays",
           "mean Y cd/m2", "peak MiB"], rows,
          title=f"Pane-aware shadow rays, {res[0]} x {res[1]}, {args.samples} samples per pixel, direct=\"rays\"")


if __name__ == "__main__":
    main()
