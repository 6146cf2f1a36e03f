"""`analyze` on the office, per preset: time per stage and workplane illuminance error.

Scene: sample_rooms/office/scene.toml (6 x 4 x 3 m, furniture.obj, two emitting ceiling panels,
three IES downlights), grid ``workplane`` (0.8 m above the floor, spacing 0.25 m, margin 0.5 m:
240 points).

Each run is ``analyze_scene(scene, OUT, scene_settings(scene, preset=P))`` in a fresh child
process with a fresh, empty form-factor cache (``RADIOSITY_CACHE`` set to a new temporary folder:
form factors and direct light are really computed) and an empty OUT (no solution reused). Before
the timed runs one untimed draft run warms the numba on-disk cache and the GL driver, so no preset
pays for JIT compilation. Stage times are ``report["timings"]`` (seconds).

Errors are per point against the reference run's workplane points: the lattice depends only on the
floor's outline (and points inside solids, which do not depend on the mesh), so the points are the
same for every preset; this is checked and the points are matched by coordinates. RMS and max of
|E / E_ref - 1| over the 240 points; "E_avg err" is E_avg / E_avg,ref - 1.

The reference is the ``reference`` preset when it finishes within --reference-timeout seconds
(default 420; it takes about 4 minutes on this machine); otherwise, or with --quick, the ``fine``
preset stands in, and the table says so.

    python benchmarks/analysis.py            # about 5 minutes
    python benchmarks/analysis.py --quick    # fine as the reference, under a minute
"""

from __future__ import annotations

import argparse

import _office_runs as R

PRESETS = ("draft", "balanced", "fine")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the reference preset (fine stands in)")
    ap.add_argument("--reference-timeout", type=float, default=420.0)
    args = ap.parse_args(argv)

    print(R.machine_line())
    print("scene:", R.OFFICE.relative_to(R.ROOT), "grid: workplane; fresh RADIOSITY_CACHE per run\n",
          flush=True)
    R.analyze_in_child(R.OFFICE, "draft")  # warm-up, untimed
    runs = {}
    for p in PRESETS:
        runs[p] = R.analyze_in_child(R.OFFICE, p)
        print(f"  {p}: {runs[p]['timings']['analyze_total']:.1f} s", flush=True)
    ref_name = "fine"
    if not args.quick:
        ref = R.analyze_in_child(R.OFFICE, "reference", timeout=args.reference_timeout)
        if ref is not None:
            runs["reference"] = ref
            ref_name = "reference"
            print(f"  reference: {ref['timings']['analyze_total']:.1f} s", flush=True)
        else:
            print(f"  reference: ran past {args.reference_timeout:.0f} s; fine stands in", flush=True)
    ref = runs[ref_name]

    rows, err_rows = [], []
    for p, r in runs.items():
        idx = R.match_points(ref["points"], r["points"])  # raises if the lattices differ
        E = r["E"][idx]
        st = r["grids"]["workplane"]
        t = r["timings"]
        rows.append([p] + [R.fmt(t.get(k), ".2f") for k in R.STAGES])
        rms, mx = R.rel_errors(E, ref["E"])
        s = r["settings"]
        err_rows.append([p, f"{s['max_patch_area']:.3g}", str(s["hemicube"]), str(s["rays"]),
                         f"{s['tolerance']:.0e}", R.fmt(t["analyze_total"], ".1f"),
                         R.fmt(st["E_avg"], ".1f"), R.fmt(st["E_min"], ".1f"), R.fmt(st["U0"], ".3f"),
                         R.pct(st["E_avg"] / ref["grids"]["workplane"]["E_avg"] - 1, 2),
                         R.pct(rms, 2), R.pct(mx, 2)])
    npts = len(ref["points"])
    R.table(["preset"] + [f"{k} (s)" for k in R.STAGES], rows,
            title="Office, analyze per preset: time per stage (fresh form-factor cache)")
    R.table(["preset", "patch m2", "hemicube", "rays", "tol", "total (s)", "E_avg (lx)", "E_min (lx)",
             "U0", "E_avg err", "RMS rel. err", "max rel. err"], err_rows,
            title=f"Office workplane ({npts} points, identical in every run), error against the "
                  f"{ref_name} preset" + ("" if ref_name == "reference" else
                                          " (substitute: the reference preset was not run)"))
    d = ref["direct"].mean()
    print(f"reference split: direct {d:.1f} lx + indirect {ref['indirect'].mean():.1f} lx (mean)")


if __name__ == "__main__":
    main()
