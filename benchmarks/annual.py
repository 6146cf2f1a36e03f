"""Annual daylight: our daylight coefficients against Radiance's (rcontrib + gendaymtx +
dctimestep, from pyradiance's binaries) on the same room and weather file.

Room: 6 x 4 x 3 m, a 4 x 1.5 m unglazed opening in the south facade (a gap in the wall), floor
0.2, walls 0.5, ceiling 0.7, a work plane at 0.8 m (0.5 m spacing, 0.5 m margin); weather:
sample_rooms/weather/greensboro_nc_723170_tmy3.epw.gz (Greensboro NC, TMY3). Both sides use
Tregenza's 145 patches and the ground (gendaymtx -m 1; reinhart.cal bins, the ground first), the same occupied
hours (8:00-18:00), and lux = 179 x Radiance's W/m2.

Ours twice in the same run: the sensor points' sky by stratified hemisphere rays ("before",
``portals=False``) and by the grids' sampler of the openings' solid angles ("after",
`radiosity.transport.sky.sky_irradiance` with the patches as a `PatchSky`); and each sampler's
noise per point: the spread of a point's sky-only annual mean over four seeds (standard
deviation over the mean; the 95th percentile and the largest over the points).

Printed: time of each side (ours: mesh, form factors, coefficients, sky matrix, sun rays and
metrics; Radiance's: rcontrib, gendaymtx, dctimestep), and the error of our hourly sky-only
illuminance (gendaymtx -s, our sun switched off) and of the metrics against Radiance's, which
(with -ab 6 -ad 8192 -lw 1e-5) serves as the reference. Radiance's two-phase sun is smeared
over its patches; ours is traced (direct) and smeared over 3 patches (interreflected): the
full-sky DA differs also for that reason.

    python benchmarks/annual.py [--quick]
"""

from __future__ import annotations

import argparse
import gzip
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import machine_line, table  # noqa: E402
from _radiance_scene import radiance_env, write_scene  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
WEATHER = ROOT / "sample_rooms" / "weather" / "greensboro_nc_723170_tmy3.epw.gz"


def room_text(spacing=0.5) -> str:
    W, L, H = 6.0, 4.0, 3.0
    x0, x1, z0, z1 = 1.0, 5.0, 0.9, 2.4

    def poly(p, m):
        return f'[[surfaces]]\npolygon = {p}\nmaterial = "{m}"\n'

    s = ('[scene]\nname = "south_office"\n[materials.floor]\nreflectance = 0.2\n'
         '[materials.wall]\nreflectance = 0.5\n[materials.ceiling]\nreflectance = 0.7\n')
    s += poly([[0, 0, 0], [W, 0, 0], [W, L, 0], [0, L, 0]], "floor")
    s += poly([[0, 0, H], [0, L, H], [W, L, H], [W, 0, H]], "ceiling")
    s += poly([[W, 0, 0], [W, 0, H], [W, L, H], [W, L, 0]], "wall")
    s += poly([[W, L, 0], [W, L, H], [0, L, H], [0, L, 0]], "wall")
    s += poly([[0, L, 0], [0, L, H], [0, 0, H], [0, 0, 0]], "wall")
    # south wall (y = 0, facing +y) around the opening
    def south(a, b, c, d):
        return poly([[a, 0, c], [a, 0, d], [b, 0, d], [b, 0, c]], "wall")
    s += south(0, W, 0, z0) + south(0, W, z1, H) + south(0, x0, z0, z1) + south(x1, W, z0, z1)
    s += f'[[grids]]\nname = "work"\nheight = 0.8\nspacing = {spacing}\nmargin = 0.5\n[solve]\npreset = "draft"\n'
    return s


def radiance_annual(scene, points, normals, epw_plain, folder, env, args):
    """({"all", "sky": (8760, k) lux with the sun and sky only; "dc": (k, 146) Radiance's
    daylight coefficients (ground first); "all_smx", "sky_smx": (146, 8760) cd/m2 sky
    matrices}, seconds by step)."""
    from raytrace.optics.colour import LUMINOUS, RADIANCE_EFFICACY

    folder = Path(folder)
    write_scene(scene, folder, env, name="room")
    (folder / "skyglow.rad").write_text("void glow skyglow\n0\n0\n4 1 1 1 0\n\n"
                                        "skyglow source skydome\n0\n0\n4 0 0 1 360\n")
    with open(folder / "dc.oct", "wb") as f:
        subprocess.run(["oconv", "room.rad", "skyglow.rad"], cwd=folder, env=env, check=True, stdout=f)
    t = {}
    pts = "\n".join(f"{p[0]} {p[1]} {p[2]} {n[0]} {n[1]} {n[2]}" for p, n in zip(points, normals)) + "\n"
    t0 = time.perf_counter()
    dc = subprocess.run(["rcontrib", "-I+", "-h", "-fa", *args, "-e", "MF:1", "-f", "reinhart.cal", "-b", "rbin",
                         "-bn", "Nrbins", "-m", "skyglow", "dc.oct"], cwd=folder, env=env, input=pts.encode(),
                        capture_output=True, check=True)
    t["rcontrib"] = time.perf_counter() - t0
    (folder / "dc.mtx").write_bytes(b"#?RADIANCE\nNROWS=%d\nNCOLS=146\nNCOMP=3\nFORMAT=ascii\n\n" % len(points)
                                    + dc.stdout)
    subprocess.run(["epw2wea", str(epw_plain), "w.wea"], cwd=folder, env=env, check=True, capture_output=True)
    out = {"dc": np.array(dc.stdout.split(), dtype=np.float64).reshape(len(points), -1, 3) @ LUMINOUS}
    for tag, extra in (("all", []), ("sky", ["-s"])):
        t0 = time.perf_counter()
        with open(folder / f"{tag}.smx", "wb") as f:
            subprocess.run(["gendaymtx", "-m", "1", *extra, "w.wea"], cwd=folder, env=env, check=True, stdout=f,
                           stderr=subprocess.PIPE)
        t[f"gendaymtx {tag}"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        res = subprocess.run(["dctimestep", "-h", "-oa", "dc.mtx", f"{tag}.smx"], cwd=folder, env=env,
                             check=True, capture_output=True)
        t[f"dctimestep {tag}"] = time.perf_counter() - t0
        v = np.array(res.stdout.split(), dtype=np.float64).reshape(len(points), -1, 3)
        out[tag] = (RADIANCE_EFFICACY * v @ LUMINOUS).T  # (8760, k)
        text = (folder / f"{tag}.smx").read_text().split("\n\n", 1)[1]
        out[tag + "_smx"] = RADIANCE_EFFICACY * np.array(text.split(), dtype=np.float64).reshape(-1, len(out[tag]), 3) @ LUMINOUS
    return out, t


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="coarser Radiance settings and fewer rays")
    a = ap.parse_args(argv)
    from radiosity.daylight import annual as ann
    from radiosity.daylight.weather import read_weather
    from radiosity.scene.load import load_scene

    print(machine_line())
    env = radiance_env()
    with tempfile.TemporaryDirectory(prefix="radiosity-annual-") as tmp:
        tmp = Path(tmp)
        path = tmp / "room.toml"
        path.write_text(room_text())
        scene = load_scene(path, require_light=False)
        weather = read_weather(WEATHER)
        hours = np.nonzero(weather.occupied(*ann.OCCUPIED))[0]
        rows = []
        for er, pr in ((64, 1024), (256, 4096)) if not a.quick else ((64, 1024),):
            for portals in (False, True):
                t0 = time.perf_counter()
                dc, grids, summary = ann.annual(scene, weather, element_rays=er, point_rays=pr, use_cache=False,
                                                portals=portals)
                ours_s = time.perf_counter() - t0
                sky, sun_local, sun_lux, sun_patches = ann.hourly_sky(weather, dc.patches, hours)
                E_sky = dc.illuminance(0, sky)
                E_all = E_sky + dc.illuminance(0, 0 * sky, sun_patches) + ann.sun_direct(
                    dc.points[0], dc.normals[0], dc.rays, dc.frame, sun_local, sun_lux)
                label = "openings (after)" if portals else "hemisphere (before)"
                rows.append((f"ours {er}/{pr} rays, {label}", ours_s, E_sky, E_all, grids[0]))
        noise = []
        for portals in (False, True):  # a point's sky-only annual mean over four seeds
            means = []
            for seed in range(4):
                d, _, _ = ann.annual(scene, weather, element_rays=64, point_rays=1024, use_cache=True,
                                     portals=portals, seed=seed)
                sky, _, _, _ = ann.hourly_sky(weather, d.patches, hours)
                means.append((sky @ d.direct[0].T).mean(0))
            means = np.array(means)
            spread = means.std(0, ddof=1) / means.mean(0)
            noise.append(["openings (after)" if portals else "hemisphere (before)",
                          f"{100 * np.median(spread):.2f} %", f"{100 * np.percentile(spread, 95):.2f} %",
                          f"{100 * spread.max():.2f} %"])
        table(["points' sampler, 1024 rays", "median", "95th percentile", "max"], noise,
              title="Noise per point: the sky component's annual mean, spread over 4 seeds (std / mean)")
        pts, nrm = dc.points[0], dc.normals[0]
        epw = tmp / "w.epw"
        epw.write_bytes(gzip.decompress(WEATHER.read_bytes()))
        args = ["-ab", "4", "-ad", "2048", "-lw", "1e-4"] if a.quick else ["-ab", "6", "-ad", "8192", "-lw", "1e-5"]
        t0 = time.perf_counter()
        rad, rt = radiance_annual(scene, pts, nrm, epw, tmp / "rad", env, args)
        rad_s = time.perf_counter() - t0
        R_all, R_sky = rad["all"][hours], rad["sky"][hours]
        mr = ann.metrics(R_all, np.zeros_like(R_all))
        out = []
        for name, sec, E_sky, E_all, g in rows:
            rel = E_sky.mean(0) / R_sky.mean(0) - 1
            mean_err = np.abs(rel)
            mo = ann.metrics(E_all, np.zeros_like(E_all))
            out.append([name, f"{sec:.1f}", f"{100 * rel.mean():+.2f} %", f"{100 * mean_err.mean():.2f} %",
                        f"{100 * mean_err.max():.2f} %",
                        f"{np.abs(mo['DA'] - mr['DA']).mean():.2f}", f"{mo['sDA']:.1f} / {mr['sDA']:.1f}"])
        out.append([f"Radiance rcontrib {' '.join(args)}", f"{rad_s:.1f}", "reference", "-", "-", "-",
                    f"{mr['sDA']:.1f}"])
        table(["method", "time (s)", "sky-only annual mean: mean err", "mean |err|", "max |err|", "DA mean |diff| (pts)",
               "sDA ours / Radiance (%)"], out,
              title=f"Annual daylight, {len(pts)} points, {len(hours)} occupied hours, Tregenza 145 + ground")
        # where the difference comes from: the coefficients under a uniform sky and ground
        # (L = 1 everywhere), and each side's coefficients under the other side's sky matrix
        ours_dc = np.concatenate([(dc.direct[0] + dc.indirect[0])[:, -1:], (dc.direct[0] + dc.indirect[0])[:, :-1]], 1)
        sky_o, _, _, _ = ann.hourly_sky(weather, dc.patches, hours)
        sky_o = np.concatenate([sky_o[:, -1:], sky_o[:, :-1]], 1).T  # ground first, as gendaymtx
        sky_e, _, _, _ = ann.hourly_sky(weather, dc.patches, hours, from_irradiance=True)
        sky_e = np.concatenate([sky_e[:, -1:], sky_e[:, :-1]], 1).T
        sky_r = rad["sky_smx"][:, hours]
        base = (rad["dc"] @ sky_r).mean(1)
        table(["comparison (last row of ours)", "mean err", "mean |err|", "max |err|"], [
            [name, f"{100 * x.mean():+.2f} %", f"{100 * np.abs(x).mean():.2f} %", f"{100 * np.abs(x).max():.2f} %"]
            for name, x in (("coefficients, uniform sky and ground", ours_dc.sum(1) / rad["dc"].sum(1) - 1),
                            ("our coefficients x Radiance's sky matrix", (ours_dc @ sky_r).mean(1) / base - 1),
                            ("Radiance's coefficients x our sky matrix", (rad["dc"] @ sky_o).mean(1) / base - 1),
                            ("Radiance's coefficients x our sky, lux from W/m2 (as gendaymtx)",
                             (rad["dc"] @ sky_e).mean(1) / base - 1),
                            ("ours x ours (the table above)", (ours_dc @ sky_o).mean(1) / base - 1))],
            title="Sky-only annual mean illuminance against Radiance's, split")
        print("Radiance steps (s): " + ", ".join(f"{k} {v:.1f}" for k, v in rt.items()))
        print("ours (s): " + ", ".join(f"{k} {v:.1f}" for k, v in summary["timings"].items())
              + "; coefficients: " + ", ".join(f"{k} {v:.1f}" for k, v in
                                               summary["coefficients"]["timings"].items()))


if __name__ == "__main__":
    main()
