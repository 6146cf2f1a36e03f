"""The spectral solve's cost and accuracy by band count, on the office (sample_rooms/office).

The office as it is (its two downlights and two emitting panels, its carpet, wood desk and grey
walls: the RGB reflectances upsampled to smooth spectra), its downlights given the CIE FL12
spectrum (a 3000 K tri-band lamp; the panels are white, D65): solved once in RGB (which fills
the form-factor cache), then with ``[solve] spectral_bands`` = 3, 9, 16 (the default) and 40
on the same, cached form factors (`radiosity.pipeline.solve_scene`; the spectral stage is the
bands' solve, the RGB solve's own system on all channels at once), each band count both ways:
"3 at a time" (the first version: the RGB kernel on each channel triple, one pass over the patch
matrix and one gather per triple; `radiosity.transport.system.CHANNELS_PER_SOLVE = 3`) and
"all at once" (the k-channel Gauss-Seidel kernel, one pass and one gather for all channels).

Reported per band count: the spectral stage's seconds (the fastest of ``--repeat`` runs), the
speed-up of "all at once" over "3 at a time" in the same run, its ratio to the RGB solve stage
(the fastest of the same runs), the channel count, the sweeps summed over the solve calls, the peak memory of the
process, and the accuracy of the element-averaged melanopic EDI and DER on the floor and the
desk against a reference solve on 200 bands (2 nm).

    python benchmarks/spectral.py            # about two minutes
    python benchmarks/spectral.py --quick    # draft mesh
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from dataclasses import replace

import numpy as np

import _common as C

BANDS = (3, 9, 16, 40)
REFERENCE = 200


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="draft preset")
    ap.add_argument("--repeat", type=int, default=3, help="timings: the fastest of this many runs")
    args = ap.parse_args()
    os.environ.setdefault("RADIOSITY_CACHE", tempfile.mkdtemp(prefix="radiosity-spectral-"))
    from radiosity.pipeline import scene_settings, solve_scene
    from radiosity.scene.load import load_scene
    from radiosity.scene.spectra import DEFAULT_DAYLIGHT_CCT, SpectralSetup, cie_daylight, named_spectrum
    from raytrace.optics.spectral import channel_totals

    base = load_scene(C.OFFICE)
    settings = scene_settings(base, preset="draft" if args.quick else None)
    fl12 = named_spectrum("cie:FL12")
    lums = [replace(l, spectrum=fl12, spectrum_name="cie:FL12") for l in base.luminaires]
    t0 = time.perf_counter()
    rgb = solve_scene(base, settings)  # fills the form-factor cache
    first = time.perf_counter() - t0
    labels = [s.label for s in base.surfaces]
    regions = {"floor": rgb.surface_id == labels.index("floor"),
               "desk": np.isin(rgb.material_id, [m.name for m in base.materials].index("desk"))}

    from radiosity.transport import system as sp

    def run(bands, per_call=None):
        scene = replace(base, luminaires=lums,
                        spectral=SpectralSetup(bands=bands, daylight=cie_daylight(DEFAULT_DAYLIGHT_CCT)))
        sp.CHANNELS_PER_SOLVE = per_call
        t = time.perf_counter()
        try:
            sol = solve_scene(scene, settings)
        finally:
            sp.CHANNELS_PER_SOLVE = None
        wall = time.perf_counter() - t
        lum, mel = channel_totals(sol.spectral.irradiance, bands)
        stats = {}
        for name, sel in regions.items():
            sel = sel & ~sol.hidden
            a = sol.area[sel]
            e, m = float((lum[sel] * a).sum() / a.sum()), float((mel[sel] * a).sum() / a.sum())
            stats[name] = (m, m / e)
        return sol, wall, stats

    run(3, 3)  # compiles the kernels of both paths before anything is timed
    run(3)
    ref_sol, ref_wall, ref = run(REFERENCE)
    print(f"office: {rgb.summary['counts']['elements']} elements, {rgb.summary['counts']['patches']} patches, "
          f"preset {settings.preset}; first solve (form factors) {first:.1f} s; the {REFERENCE}-band "
          f"reference {ref_sol.summary['timings']['spectral']:.2f} s")
    print()
    print("| bands | channels | solve | spectral stage (s) | speed-up | RGB solve (s) | ratio | sweeps | peak RSS (GB) "
          "| EDI floor (lx) | err | DER floor | err | EDI desk (lx) | err | DER desk | err |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for bands in BANDS:
        before = None
        for label, per_call in (("3 at a time", 3), ("all at once", None)):
            runs = [run(bands, per_call) for _ in range(args.repeat)]  # the fastest of the repeats
            sol, wall, st = min(runs, key=lambda r: r[0].summary["timings"]["spectral"])
            t_spec = sol.summary["timings"]["spectral"]
            t_rgb = min(r[0].summary["timings"]["solve"] for r in runs)
            rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2
            cells = []
            for name in ("floor", "desk"):
                (m, d), (m0, d0) = st[name], ref[name]
                cells += [f"{m:.1f}", f"{100 * (m / m0 - 1):+.2f} %", f"{d:.4f}", f"{100 * (d / d0 - 1):+.2f} %"]
            sweeps = sol.summary["spectral"]["sweeps"]
            speedup = "1" if before is None else f"{before / t_spec:.1f}"
            before = t_spec if before is None else before
            print(f"| {bands} | {2 * bands} | {label} | {t_spec:.2f} | {speedup} | {t_rgb:.2f} | {t_spec / t_rgb:.1f} | "
                  f"{sum(sweeps)} ({len(sweeps)} calls) | {rss:.2f} | " + " | ".join(cells) + " |")
    print()
    print(f"reference ({REFERENCE} bands): EDI floor {ref['floor'][0]:.1f} lx, DER {ref['floor'][1]:.4f}; "
          f"desk {ref['desk'][0]:.1f} lx, DER {ref['desk'][1]:.4f}")


if __name__ == "__main__":
    main()
