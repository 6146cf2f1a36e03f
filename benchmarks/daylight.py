"""Daylight: the sky component's accuracy at the worst points of a grid, hemisphere rays
(before) against the openings' solid angles (after), and the daylit office's daylight factors
side by side with Radiance (rtrace under gensky's overcast sky), before and after.

Part A, the issue's case: a black room (4 x 4 x 3 m, rho = 0) under a 2 x 1 m roof opening or
beside a 2 x 1 m facade opening, unglazed or with a pane (tau 0.9, n 1.5), 49 work-plane points
(0.8 m, 0.5 m apart), under the uniform sky, the traditional overcast sky and the CIE clear sky
type 12 (sun low before the facade): the daylight factor is the sky component, whose reference
is the quadrature of the sky's luminance times the pane's T(theta) over the opening
(tests/test_daylight.py: `opening_integral`, `cie_relative`, `pane_transmittance`, written
there independently of the product). Rows: the median, 95th-percentile and largest relative
error over the points, and the grid evaluation's time a point, for
- "hemisphere 4096": stratified cosine-weighted rays only (the grids' method before: portal
  rays 0), and
- "openings 1024" (the grids' default at the balanced preset) and "openings 4096": the openings
  sampled over their solid angle; the room closed up by its opening is a shell, so no
  hemisphere rays are cast.

Part B, sample_rooms/daylit_office/scene.toml under the traditional CIE overcast sky
(L ~ 1 + 2 cos Z, gensky -c), E_h = 10 klx: the workplane's daylight factors from
`radiosity analyze` (balanced preset, fresh cache, in this process), once with the sky by the
hemisphere's rays alone (before: the element and grid portal counts patched to 0) and once as
shipped (after), against rtrace -I on the same points. The Radiance model:
benchmarks/_radiance_scene.py's polygons and ``plastic``, the panes as Radiance ``glass`` of the
same normal transmittance (Radiance's glass has n = 1.52, the scene's ior; its transmissivity tn
from the slab transmittance T_n by Radiance's own formula), gensky -c -B E_h/179 with its ground
(reflectance 0.2) as glow sources. rtrace: -ab 5 -ad 1024 -as 512 -aa 0.1 -ar 128 -lw 1e-4
(ambient file deleted first).

Part C, the same office with every opaque surface black (rho = 0): the work plane's sky
component through the two panes against rtrace -ab 1 -aa 0 -ad 65536 -as 0 (one bounce, no
ambient cache: the sky sampled through the glass at each point, about 0.4 % noise a point),
before and after; the grid evaluation's time.

    python benchmarks/daylight.py   # about 6 minutes (rtrace most of it); --parts a|b|c
"""

from __future__ import annotations

import argparse
import math
import resource
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]  # this checkout, and the tests' closed forms
OFFICE = ROOT / "sample_rooms" / "daylit_office" / "scene.toml"
RTRACE = "-ab 5 -ad 1024 -as 512 -aa 0.1 -ar 128 -lw 1e-4 -n 2"


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def part_a():
    from test_daylight import (GRID_49, OPENINGS, SUN_49, UP, _room, _solve, cie_relative,
                               hemisphere_integral, opening_integral, pane_transmittance)

    from radiosity.daylight.sky import Sky
    from radiosity.results.grids import evaluate_grids

    print("A. Black room, 2 x 1 m opening, 49 points: the sky component's relative error")
    print(f"{'opening':14s} {'sky':9s} {'method':22s} {'median':>8s} {'p95':>8s} {'max':>8s} {'ms/point':>9s}")
    methods = (("hemisphere 4096", 0), ("openings 1024", 1024), ("openings 4096", 4096))
    rows = []
    skies = {"uniform": (("uniform", None), lambda u: (u[:, 2] > 0) * 1.0),
             "overcast": (("overcast", None), lambda u: (u[:, 2] > 0) * (1 + 2 * u[:, 2]) / 3),
             "cie 12": (("cie", 12), lambda u: cie_relative(u, SUN_49))}
    for opening in ("roof", "facade"):
        n_o = np.array([0.0, 0.0, 1.0]) if opening == "roof" else np.array([0.0, -1.0, 0.0])
        for glazed in (False, True):
            with tempfile.TemporaryDirectory() as tmp:
                extra = f"[site]\nsun_direction = {SUN_49.tolist()}\nground_reflectance = 0.0"
                scene = _room(Path(tmp), opening, '[sky]\nmodel = "uniform"', grid=GRID_49, extra=extra,
                              glazing=(0.9, 1.5) if glazed else None)
                sol = _solve(scene)
                evaluate_grids(scene, sol, n_rays=1)  # compile and warm up
                for name, ((model, kind), relative) in skies.items():
                    sky = Sky(model=model, horizontal_illuminance=10000.0, up=UP, cie_type=kind, sun=SUN_49)
                    sc = replace(scene, sky=sky)

                    def weight(u, relative=relative):
                        return relative(u) * (pane_transmittance(np.abs(u @ n_o), 1.5, 0.9) if glazed else 1.0)

                    pts = None
                    for label, portal_rays in methods:
                        t0 = time.perf_counter()
                        g = evaluate_grids(sc, sol, n_rays=1, sky_rays=4096, portal_rays=portal_rays)[0]
                        dt = time.perf_counter() - t0
                        if pts is None:
                            pts = g.points
                            ref = np.array([100 * opening_integral(OPENINGS[opening], q, UP, weight, nodes=96)
                                            for q in pts]) / hemisphere_integral(relative, 400, 800)
                        rel = np.abs(g.daylight_factor / ref - 1)
                        where = f"{opening} {'glazed' if glazed else 'open'}"
                        line = (f"{where:14s} {name:9s} {label:22s} {100 * np.median(rel):7.2f}% "
                                f"{100 * np.percentile(rel, 95):7.2f}% {100 * rel.max():7.2f}% "
                                f"{1000 * dt / len(rel):9.1f}")
                        print(line, flush=True)
                        rows.append(line)
    return rows


def _tn(T: float) -> float:
    """Radiance's glass transmissivity for a normal transmittance T (its documented formula)."""
    return (math.sqrt(0.8402528435 + 0.0072522239 * T * T) - 0.9166530661) / 0.0036261119 / T


def _ours(scene, out, *, portals: bool):
    """(points (k, 3), DF (k,), seconds, peak MB) of `radiosity analyze` with or without the
    openings sampled as portals (without: the hemisphere's rays alone, the method before)."""
    from contextlib import ExitStack
    from unittest import mock

    from radiosity.transport import sky as sky_light
    from radiosity.pipeline import analyze_scene

    with ExitStack() as stack:
        if not portals:
            for name in ("ELEMENT_PORTAL_RAYS", "ELEMENT_PILOT_RAYS", "GRID_PORTAL_RAYS"):
                stack.enter_context(mock.patch.object(sky_light, name, 0))
        t0 = time.perf_counter()
        report = analyze_scene(scene, out, use_cache=False)
        seconds = time.perf_counter() - t0
    rows = np.loadtxt(out / "grids" / "workplane.csv", delimiter=",", skiprows=1)
    return rows[:, :3], rows[:, 7], seconds, report


def _radiance_octree(scene, folder: Path, env):
    """The scene as a Radiance octree under gensky -c (benchmarks/_radiance_scene.py, the panes
    as Radiance glass of the same normal transmittance): (octree path, T_n, tn)."""
    import subprocess

    import _radiance_scene as RS

    from raytrace.optics.colour import RADIANCE_EFFICACY
    from raytrace.optics.fresnel import slab

    octree = RS.write_scene(scene, folder, env, name="room")
    rad = (folder / "room.rad").read_text()
    glass = [m for m in scene.materials if np.any(m.transmittance > 0)][0]
    T = float(slab(1.0, glass.ior, float(glass.transmittance[0]))[1])
    tn = _tn(T)
    old = f"void plastic {RS._ident(glass.name)}\n0\n0\n5 0 0 0 0 0\n"
    if old not in rad:
        raise RuntimeError("the glass material was not written as expected")
    rad = rad.replace(old, f"void glass {RS._ident(glass.name)}\n0\n0\n3 {tn:.6f} {tn:.6f} {tn:.6f}\n")
    e_h = scene.sky.horizontal_illuminance
    rho_g = scene.site.ground_reflectance
    rad += (f"\n!gensky 3 21 12 -c -B {e_h / RADIANCE_EFFICACY:.6f} -g {rho_g}\n"
            "skyfunc glow sky_glow\n0\n0\n4 1 1 1 0\nsky_glow source sky\n0\n0\n4 0 0 1 180\n"
            "skyfunc glow ground_glow\n0\n0\n4 1 1 1 0\nground_glow source ground\n0\n0\n4 0 0 -1 180\n")
    (folder / "room.rad").write_text(rad)
    with open(octree, "wb") as f:
        subprocess.run(["oconv", "room.rad"], cwd=folder, env=env, check=True, stdout=f)
    return octree, T, tn


def _office():
    from radiosity.scene.load import load_scene

    scene = load_scene(OFFICE)
    return replace(scene, sky=replace(scene.sky, model="overcast", cie_type=None))


def _table(df_rad, rad_label, rad_s, runs):
    print(f"{'run':26s} {'DF_avg':>7s} {'DF_min':>7s} {'DF_max':>7s} {'mean dDF':>9s} {'RMS dDF':>8s} "
          f"{'RMS rel':>8s} {'p95 rel':>8s} {'seconds':>8s}")
    print(f"{rad_label:26.26s} {df_rad.mean():7.2f} {df_rad.min():7.2f} "
          f"{df_rad.max():7.2f} {'(baseline)':>9s} {'':>8s} {'':>8s} {'':>8s} {rad_s:8.1f}")
    for label, (df, seconds) in runs.items():
        diff = df - df_rad
        rel = np.abs(df / df_rad - 1)
        print(f"{label:26s} {df.mean():7.2f} {df.min():7.2f} {df.max():7.2f} {diff.mean():9.3f} "
              f"{np.sqrt(np.mean(diff ** 2)):8.3f} {100 * np.sqrt(np.mean(rel ** 2)):7.2f}% "
              f"{100 * np.percentile(rel, 95):7.2f}% {seconds:8.1f}")


def part_b():
    import _radiance_scene as RS

    scene = _office()
    print("\nB. sample_rooms/daylit_office, traditional CIE overcast sky, 10 klx: workplane DF")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        runs = {}
        for label, portals in (("hemisphere rays (before)", False), ("openings (after)", True)):
            pts, df, seconds, _ = _ours(scene, tmp / ("out_" + str(portals)), portals=portals)
            runs[label] = (df, seconds)
            print(f"  {label}: {seconds:.1f} s", flush=True)
        mem = _peak_mb()
        env = RS.radiance_env()
        octree, T, tn = _radiance_octree(scene, tmp / "rad", env)
        normals = np.tile([0.0, 0.0, 1.0], (len(pts), 1))
        lux, rad_s, _ = RS.rtrace_illuminance(octree, pts, normals, RTRACE.split(), env,
                                              ambient_file=tmp / "rad" / "room.amb")
        df_rad = 100 * lux / scene.sky.horizontal_illuminance
    _table(df_rad, "rtrace " + RTRACE.split(" -n")[0], rad_s, runs)
    after, before = runs["openings (after)"][1], runs["hemisphere rays (before)"][1]
    print(f"after / before time: {after / before:.2f}; peak {mem:.0f} MB; glass T_n = {T:.3f} "
          f"(Radiance tn {tn:.3f}); {len(df_rad)} points")


def part_c():
    """The office with every opaque surface black: the work plane's sky component through the
    two panes (direct + caustic) against rtrace -ab 1 -aa 0 -ad 65536 (no ambient cache: one
    bounce that samples the sky through the glass at each point), before and after."""
    import _radiance_scene as RS

    from radiosity.pipeline import scene_settings, solve_scene
    from radiosity.results.grids import evaluate_grids
    from raytrace.optics.colour import LUMINOUS

    scene = _office()
    mats = [m if np.any(m.transmittance > 0) else replace(m, reflectance=np.zeros(3)) for m in scene.materials]
    scene = replace(scene, materials=mats)
    settings = scene_settings(scene)
    print("\nC. The same office, every opaque surface black: the sky component through the panes")
    runs = {}
    from contextlib import ExitStack
    from unittest import mock

    from radiosity.transport import sky as sky_light

    sol = solve_scene(scene, settings, use_cache=True)
    evaluate_grids(scene, sol, settings=settings, n_rays=1)  # compile
    for label, portals in (("hemisphere rays (before)", False), ("openings (after)", True)):
        with ExitStack() as stack:
            if not portals:
                stack.enter_context(mock.patch.object(sky_light, "GRID_PORTAL_RAYS", 0))
            t0 = time.perf_counter()
            g = evaluate_grids(scene, sol, settings=settings, n_rays=1)[0]
            seconds = time.perf_counter() - t0
        runs[label] = (100 * ((g.direct + g.caustic) @ LUMINOUS) / scene.sky.horizontal_illuminance, seconds)
    pts = g.points
    with tempfile.TemporaryDirectory() as tmp:
        env = RS.radiance_env()
        octree, _, _ = _radiance_octree(scene, Path(tmp), env)
        args = "-ab 1 -aa 0 -ad 65536 -as 0 -lw 1e-6 -n 2"
        lux, rad_s, _ = RS.rtrace_illuminance(octree, pts, np.tile([0.0, 0.0, 1.0], (len(pts), 1)),
                                              args.split(), env)
    _table(100 * lux / scene.sky.horizontal_illuminance, "rtrace " + args.split(" -lw")[0], rad_s, runs)
    print("(seconds: the grid's evaluation alone)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", default="abc", help="which parts to run (a, b, c; default abc)")
    ap.add_argument("--no-radiance", action="store_true", help="part A only")
    args = ap.parse_args()
    parts = "a" if args.no_radiance else args.parts
    if "a" in parts:
        part_a()
    if "b" in parts:
        part_b()
    if "c" in parts:
        part_c()


if __name__ == "__main__":
    main()
