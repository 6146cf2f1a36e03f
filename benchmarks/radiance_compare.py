"""The office side by side with Radiance's rtrace: time, workplane illuminance, error.

Needs ``pip install pyradiance`` (it ships rtrace, oconv, ies2rad, xform; RAYPATH is set to its
lib/ here). Scene: sample_rooms/office/scene.toml, grid ``workplane`` (0.8 m, spacing 0.25 m,
margin 0.5 m: 240 points). The Radiance model (benchmarks/_radiance_scene.py): the same polygons
(metres) as ``plastic`` of the same RGB reflectance (Lambertian), the emitting panels as ``illum``
of radiance M / pi / 179 with the light their diffusers reflect folded in (Radiance's sources
reflect nothing), the IES downlights through ``ies2rad -dm`` with their emitting face at the
luminaire's position; illuminance = 179 x rtrace's RGB W/m2, weighted with the radiosity tool's
own Y coefficients. Sensor points: the points of our own workplane CSV, normals +z.

Runs, one after the other in this process (CPU is shared: compare within one run):
1. radiosity analyze, balanced preset, fresh form-factor cache (form factors included), in a
   child process; its ``analyze_total`` is the time (the child's wall time, imports included, is
   printed too); then ``radiosity analyze --no-cache`` as a cold process (``_office_runs.cli_cold``),
   its whole wall time (issue 21, part 4: within 2 s and 1.25x its stages, at a third of rtrace
   -ab 5's error);
2. radiosity analyze, fine preset, fresh cache: our converged stand-in (benchmarks/analysis.py
   shows fine within ~0.2 % RMS of the reference preset, which takes ~4 minutes);
3. rtrace -I -h -ab 2 and -ab 5 with -ad 1024 -as 512 -aa 0.1 -ar 128 -n 2 -af (the issue's
   settings; the ambient file deleted before each run);
4. the Radiance reference: rtrace -I -ab 16 -ad 256 -aa 0 -lw 1e-7 -lr 32 -dt 0 -dc 1 -ds 0.05
   -n 2, twice (the second with the points in reverse order, so its random numbers differ) and
   averaged: no ambient cache, no interpolation, 16 bounces (0.7^16 ~ 0.3 % of the indirect light
   left out), every source shadow-tested (-dt 0 -dc 1: with the default -dt 0.05 rtrace skips the
   shadow test of minor sources, e.g. the chair back's shadow of the cabinet panel, up to 4.6 %
   too much direct light at a point); its noise is estimated from the two runs' difference.
The panels' reflected light (step before 3) is found with the reference's settings and is not
charged to any rtrace run's time. ``--ad N`` sets the reference's -ad (256; 512 halves its noise
variance, 0.29 % -> 0.20 % RMS, and adds about 100 s).

    python benchmarks/radiance_compare.py     # about 5 minutes
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from raytrace.optics.colour import LUMINOUS

import _office_runs as R
import _radiance_scene as RS

RTRACE_FAST = "-ad 1024 -as 512 -aa 0.1 -ar 128 -n 2"
RTRACE_REF = "-ab 16 -ad 256 -aa 0 -lw 1e-7 -lr 32 -dt 0 -dc 1 -ds 0.05 -n 2"
PANEL = RTRACE_REF  # the panels' irradiance, 64 points
DIRECT_EXACT = "-ab 0 -dt 0 -dc 1 -ds 0.01 -dj 0"


def main(argv=None):
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ad", type=int, default=256, help="-ad of the Radiance reference runs")
    args = ap.parse_args(argv)
    global RTRACE_REF
    RTRACE_REF = RTRACE_REF.replace("-ad 256", f"-ad {args.ad}")
    t_start = time.perf_counter()
    env = RS.radiance_env()
    from radiosity.scene.load import load_scene

    scene = load_scene(R.OFFICE)
    print(R.machine_line())
    print("scene:", R.OFFICE.relative_to(R.ROOT), flush=True)
    work = Path(tempfile.mkdtemp(prefix="radiance-office-"))

    R.analyze_in_child(R.OFFICE, "draft")  # warm-up (numba cache, GL driver), untimed
    bal = R.analyze_in_child(R.OFFICE, "balanced")
    print(f"  radiosity balanced: {bal['timings']['analyze_total']:.1f} s", flush=True)
    cold = R.cli_cold(R.OFFICE)  # `radiosity analyze --no-cache` as a user runs it (issue 21, part 4)
    print(f"  radiosity analyze --no-cache, cold process: {cold['wall']:.1f} s wall, stages "
          f"{cold['timings']['total']:.1f} s", flush=True)
    fine = R.analyze_in_child(R.OFFICE, "fine")
    print(f"  radiosity fine: {fine['timings']['analyze_total']:.1f} s", flush=True)
    pts = bal["points"]
    nrm = np.tile([0.0, 0.0, 1.0], (len(pts), 1))
    fine_E = fine["E"][R.match_points(pts, fine["points"])]

    # direct light only, before the panel reflection is folded in: the two models' direct light
    plain = RS.write_scene(scene, work, env, name="plain")
    E_direct, _, _ = RS.rtrace_illuminance(plain, pts, nrm, DIRECT_EXACT.split(), env)
    E_direct_dflt, _, _ = RS.rtrace_illuminance(plain, pts, nrm, ["-ab", "0"], env)

    extra, octree, history = RS.panel_reflection(scene, work, env, PANEL.split())
    H = [float(np.mean([h @ LUMINOUS for h in p])) for p in history]
    print(f"  panel irradiance (mean over panels, lux): pass 1 {H[0]:.1f}, pass 2 {H[1]:.1f}",
          flush=True)

    results = []
    for ab in (2, 5):
        E, sec, _ = RS.rtrace_illuminance(octree, pts, nrm, f"-ab {ab} {RTRACE_FAST}".split(), env,
                                          ambient_file=work / "office.amb")
        results.append(("rtrace", f"-ab {ab} {RTRACE_FAST} -af", sec, E))
        print(f"  rtrace -ab {ab}: {sec:.1f} s", flush=True)
    E1, s1, _ = RS.rtrace_illuminance(octree, pts, nrm, RTRACE_REF.split(), env)
    E2, s2, _ = RS.rtrace_illuminance(octree, pts[::-1], nrm, RTRACE_REF.split(), env)
    E2 = E2[::-1]
    ref = 0.5 * (E1 + E2)
    noise = float(np.sqrt(np.mean(((E1 - E2) / 2 / ref) ** 2)))  # std of the mean of the two
    print(f"  rtrace reference: {s1 + s2:.1f} s", flush=True)

    rows = []
    entries = [("radiosity analyze", "balanced, fresh cache", bal["timings"]["analyze_total"], bal["E"]),
               ("radiosity analyze", "fine, fresh cache (our reference)", fine["timings"]["analyze_total"],
                fine_E)]
    entries.append(("radiosity analyze --no-cache", "cold process, wall (stages "
                    f"{cold['timings']['total']:.1f} s)", cold["wall"], cold["E"][R.match_points(pts, cold["points"])]))
    entries += results
    entries.append(("rtrace", f"{RTRACE_REF}, 2 runs averaged (Radiance reference)", s1 + s2, ref))
    for tool, settings, sec, E in entries:
        st = R.stats(E)
        a_rms, a_max = R.rel_errors(E, ref)
        b_rms, b_max = R.rel_errors(E, fine_E)
        rows.append([tool, settings, R.fmt(sec, ".1f"), R.fmt(st["E_avg"], ".1f"), R.fmt(st["E_min"], ".1f"),
                     R.pct(a_rms), R.pct(a_max), R.pct(b_rms), R.pct(b_max)])
    R.table(["tool", "settings", "time (s)", "E_avg (lx)", "E_min (lx)", "RMS vs Radiance ref",
             "max vs Radiance ref", "RMS vs our fine", "max vs our fine"], rows,
            title=f"Office workplane, {len(pts)} points: radiosity analyze vs Radiance rtrace -I")

    d_rms, d_max = R.rel_errors(E_direct, bal["direct"])
    f_rms, f_max = R.rel_errors(E_direct_dflt, bal["direct"])
    print(f"direct light alone (panels' emission and downlights): rtrace {DIRECT_EXACT} E_avg "
          f"{E_direct.mean():.1f} lx, ours {bal['direct'].mean():.1f} lx: RMS {100 * d_rms:.2f} %, max "
          f"{100 * d_max:.2f} % per point (rtrace -ab 0 with its default -dt/-dc: RMS {100 * f_rms:.2f} %, "
          f"max {100 * f_max:.2f} %)")
    r_rms, r_max = R.rel_errors(fine_E, ref)
    print(f"the two references: our fine vs Radiance reference E_avg {100 * (fine_E.mean() / ref.mean() - 1):+.2f} %, "
          f"RMS {100 * r_rms:.2f} %, max {100 * r_max:.2f} %; Radiance reference noise (std of the "
          f"mean of two runs) {100 * noise:.2f} % RMS")
    t_bal = bal["timings"]["analyze_total"]
    t_ab5 = results[1][2]
    e_bal = R.rel_errors(bal["E"], ref)[0]
    e_ab5 = R.rel_errors(results[1][3], ref)[0]
    ok = t_ab5 / t_bal >= 5 and e_bal <= e_ab5
    print(f"target: analyze (balanced, {t_bal:.1f} s) at least 5x faster than rtrace -ab 5 ({t_ab5:.1f} s): "
          f"{t_ab5 / t_bal:.1f}x; RMS error vs the Radiance reference {100 * e_bal:.2f} % vs "
          f"{100 * e_ab5:.2f} % -> {'met' if ok else 'NOT met'}")
    e_cold = R.rel_errors(cold["E"][R.match_points(pts, cold["points"])], ref)[0]
    ratio = cold["wall"] / cold["timings"]["total"]
    ok = cold["wall"] <= 2.0 and ratio <= 1.25 and e_cold <= e_ab5 / 3
    print(f"target (issue 21, part 4): cold analyze --no-cache {cold['wall']:.2f} s wall within 2 s and "
          f"{ratio:.2f}x of its stages' total ({cold['timings']['total']:.2f} s) within 1.25x, RMS error "
          f"{100 * e_cold:.2f} % within a third of rtrace -ab 5's {100 * e_ab5:.2f} % "
          f"({100 * e_ab5 / 3:.2f} %); rtrace -ab 5 {t_ab5:.1f} s = {t_ab5 / cold['wall']:.1f}x the cold "
          f"process -> {'met' if ok else 'NOT met'}")
    print(f"(this script: {time.perf_counter() - t_start:.0f} s)")


if __name__ == "__main__":
    main()
