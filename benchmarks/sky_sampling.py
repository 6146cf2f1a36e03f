"""The sky in the solve: the openings sampled by solid angle (what `radiosity analyze` does for
one sky), stratified hemisphere rays alone (what it did before), and the sky split into
Tregenza's 145 patches and Reinhart's finer subdivisions (MF:2, 577; MF:4, 2305; the daylight
coefficients `radiosity annual` uses), on the daylit sample office.

Sky: sample_rooms/daylit_office/scene.toml (the CIE overcast sky, type 1, 10 klx; ground 0.2).
Rows: the work plane's daylight factor statistics and time (solve with cached form factors plus
the grid); the error is each method's per-point RMS difference in DF against a reference of
16384 rays a point over the openings (its own convergence checked by the row of 65536
hemisphere rays a point, an independent estimator of the same integral). The hemisphere rows
run the element first shot as before as well (its portal and pilot counts patched to 0).
Patches average the sky's luminance over each patch (`radiosity.daylight.annual
.patch_luminances`, the vector one hour multiplies the coefficients with), so their error is
the patch resolution's and their rays'.

    python benchmarks/sky_sampling.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import machine_line, table  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "sample_rooms" / "daylit_office" / "scene.toml"


def stratified(scene, settings, sky_rays, portal_rays=None):
    """(points, DF, seconds): the solve (cached form factors) and the work plane, the sky by
    ``portal_rays`` over the openings (None: the default; 0: none, the hemisphere's
    ``sky_rays`` alone, the element first shot as before too)."""
    from contextlib import ExitStack
    from unittest import mock

    from radiosity.transport import sky as sky_light
    from radiosity.pipeline import solve_scene
    from radiosity.results.grids import evaluate_grids

    with ExitStack() as stack:
        if portal_rays == 0:
            for name in ("ELEMENT_PORTAL_RAYS", "ELEMENT_PILOT_RAYS"):
                stack.enter_context(mock.patch.object(sky_light, name, 0))
        t0 = time.perf_counter()
        sol = solve_scene(scene, settings, use_cache=True)
        g = evaluate_grids(scene, sol, settings=settings, sky_rays=sky_rays, portal_rays=portal_rays)[0]
    return g.points, g.daylight_factor, time.perf_counter() - t0


def patches(scene, settings, mf):
    from radiosity.daylight.annual import patch_luminances
    from radiosity.daylight.coefficients import daylight_coefficients
    from radiosity.daylight.patches import reinhart
    from radiosity.daylight.sky_light import scene_daylight

    t0 = time.perf_counter()
    p = reinhart(mf)
    dc = daylight_coefficients(scene, p, settings)
    daylight = scene_daylight(scene)
    L = patch_luminances(daylight.sky, p, dc.frame, ground_luminance=daylight.sky.ground_luminance)
    e = dc.illuminance(0, L[None])[0]
    return dc.points[0], 100.0 * e / daylight.unobstructed, time.perf_counter() - t0


def main():
    from radiosity.pipeline import scene_settings
    from radiosity.scene.load import load_scene

    scene = load_scene(SCENE)
    settings = scene_settings(scene)
    stratified(scene, settings, 1024, 16)  # the form factors into the cache, the kernels compiled
    ref_pts, ref, t_ref = stratified(scene, settings, 4096, 16384)
    rows = []

    def row(name, pts, df, seconds):
        assert np.allclose(pts, ref_pts), "the methods must share the grid's points"
        rms = float(np.sqrt(np.mean((df - ref) ** 2)))
        rows.append([name, f"{df.mean():.2f}", f"{df.min():.2f}", f"{df.max():.2f}",
                     f"{rms:.3f}", f"{100 * rms / ref.mean():.2f} %", f"{seconds:.1f}"])

    row("openings, 16384 rays a point (reference)", ref_pts, ref, t_ref)
    row("hemisphere rays, 65536 a point (check)", *stratified(scene, settings, 65536, 0))
    for rays in (1024, 4096):
        row(f"hemisphere rays, {rays} a point (before)", *stratified(scene, settings, rays, 0))
    for rays in (256, 1024, 4096):
        note = " (the grids' default)" if rays == 1024 else ""
        row(f"openings, {rays} rays a point{note}", *stratified(scene, settings, 4096, rays))
    for mf, n in ((1, 145), (2, 577), (4, 2305)):
        row(f"patches, Reinhart MF:{mf} ({n})", *patches(scene, settings, mf))
    print(machine_line())
    print(table(["method", "DF_avg %", "DF_min %", "DF_max %", "RMS dDF (points)",
                 "RMS / DF_avg", "seconds"], rows,
                title="The work plane of the daylit office under the CIE overcast sky"))


if __name__ == "__main__":
    main()
