"""Glare figures: the position-index gap (CIE 117 table vs Levin's fit), UGR against the CIE 190
tabular method (eulumdat-ugr), DGP against Radiance's evalglare on the office's fisheye renders.

1. Guth's position index on every node of CIE 117 Table 4.1 (p < 16) against Levin's fit
   (Radiance's glarendx.c): the largest and the median relative gap, and where the largest is.
2. A CIE 190 UGR table column (19 standard rooms, H = 2 m, spacing 0.25 H, reflectances
   70/50/20, crosswise) for a test luminaire (EULUMDAT, 600 x 600 mm flat luminous area): ours
   (the luminaires placed in 3-D, `radiosity.results.glare.ugr`, CIE 190's background from
   eulumdat-ugr) with the table and with Levin's fit, against eulumdat-ugr's own table; time of
   ours (19 rooms) and of eulumdat-ugr's full 19 x 10 table.
3. The office (sample_rooms/office, draft preset) seen from its view "corner" as a 180-degree
   angular fisheye at 128, 256 and 512 pixels (4 samples per pixel): render time, DGP time
   (ours) and evalglare 3.06's time on the same picture (.hdr, -vta), both glare-source rules
   (2000 cd/m2 fixed, 5 x the mean luminance), and each resolution's DGP against the 512 one.

    python benchmarks/glare.py      # about 2 minutes
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import _common as C

sys.path.insert(0, str(C.ROOT))
sys.path.insert(0, str(C.ROOT / "tests"))

from radiosity.results import dgp as D  # noqa: E402
from radiosity.results import glare  # noqa: E402


def position_index_gap():
    tr, hr = np.meshgrid(glare.GUTH_T_R, glare.GUTH_H_R, indexing="ij")
    d = np.stack([tr.ravel(), np.ones(tr.size), hr.ravel()], axis=1)
    d /= np.linalg.norm(d, axis=1)[:, None]
    f, u = np.array([0, 1.0, 0]), np.array([0, 0, 1.0])
    table = glare.position_index(d, f, u, "cie117")
    levin = glare.position_index(d, f, u, "levin")
    ok = np.isfinite(table) & (table < 16)
    gap = levin[ok] / table[ok] - 1
    k = int(np.argmax(np.abs(gap)))
    where = f"T/R {tr.ravel()[ok][k]:.1f}, H/R {hr.ravel()[ok][k]:.1f}"
    C.table(["nodes", "max |gap|", "at", "median |gap|", "mean gap"],
            [[int(ok.sum()), C.pct(abs(gap[k])), where, C.pct(np.median(np.abs(gap))), C.pct(gap.mean())]],
            title="1. Position index: Levin's fit / CIE 117 Table 4.1 - 1, on the table's nodes")


def cie190_column(tmp: Path):
    from eulumdat_ugr import UgrCalculator
    from eulumdat_ugr.background import _ROOM_CONFIGS, BackgroundLuminance
    from pyldt import LdtReader

    from radiosity.scene.photometry import read_ldt
    from radiosity.transport.luminaires import luminaire_frame
    from raytrace.emitters import PointEmitter
    from test_glare import _ldt_with_area

    g = np.arange(0, 181, 5.0)
    c = np.cos(np.radians(g)).clip(0)
    I = 300 * c ** 1.5 + 60 * np.sin(np.radians(2 * g)).clip(0) * (g <= 90)
    path = tmp / "lum.ldt"
    _ldt_with_area(path, [0], g, [I], 3000.0, [600, 600, 0, 0, 0, 0])
    ldt = LdtReader.read(path)
    t0 = time.perf_counter()
    ref = UgrCalculator.compute(ldt).values
    t_ref = time.perf_counter() - t0
    phot = read_ldt(path)
    frame = luminaire_frame(np.array([0, 0, -1.0]), 0.0)
    H, S = 2.0, 0.5
    rows, worst, worst_lev = [], 0.0, 0.0
    t0 = time.perf_counter()
    for room, (xh, yh) in enumerate(_ROOM_CONFIGS):
        t = (np.arange(round(xh * H / S / 2)) + 0.5) * S
        t = np.concatenate([-t[::-1], t])
        r = (np.arange(round(yh * H / S)) + 0.5) * S
        T, R = np.meshgrid(t, r)
        srcs = []
        for k, (x, y) in enumerate(zip(T.ravel(), R.ravel())):
            s = PointEmitter(position=np.array([x, y, H]), frame=frame, table=phot)
            object.__setattr__(s, "name", f"l{k}")
            srcs.append(s)
        lb = BackgroundLuminance.compute(ldt, len(srcs), 8.0 * (xh + yh), room_idx=room)["70/50/20"]
        args = (srcs, [phot.luminous] * len(srcs), np.zeros(3), np.array([0, 1.0, 0]), np.array([0, 0, 1.0]), lb)
        ours = glare.ugr(*args).ugr
        lev = glare.ugr(*args, method="levin").ugr
        worst = max(worst, abs(ours - ref[room, 0]))
        worst_lev = max(worst_lev, abs(lev - ours))
        rows.append([f"{xh:g}H x {yh:g}H", len(srcs), ref[room, 0], ours, ours - ref[room, 0], lev, lev - ours])
    t_ours = time.perf_counter() - t0
    C.table(["room", "luminaires", "eulumdat-ugr", "ours (table)", "diff", "ours (Levin)", "Levin - table"], rows,
            title="2. CIE 190 UGR, 70/50/20 crosswise, spacing 0.25 H (eulumdat-ugr's background)")
    C.table(["", "max |diff|", "time (s)"],
            [["ours (table) vs eulumdat-ugr", worst, t_ours], ["Levin vs table (ours)", worst_lev, "-"],
             ["eulumdat-ugr, 19 x 10 table", "-", t_ref]], title="2b. Summary")


def office_dgp(tmp: Path):
    from radiosity.pipeline import scene_settings, solve_scene
    from radiosity.scene.load import load_scene

    import pyradiance

    pkg = Path(pyradiance.__file__).resolve().parent
    env = dict(os.environ, RAYPATH=os.pathsep.join([".", str(pkg / "lib")]))

    def evalglare(hdr, *options):
        t0 = time.perf_counter()
        out = subprocess.run([str(pkg / "bin" / "evalglare"), *options, str(hdr)], capture_output=True,
                             text=True, env=env, timeout=300).stdout
        return float(out.split(":")[1].split()[0]), time.perf_counter() - t0

    scene = load_scene(C.OFFICE)
    t0 = time.perf_counter()
    sol = solve_scene(scene, scene_settings(scene, preset="draft"))
    print(f"office solved (draft) in {time.perf_counter() - t0:.1f} s\n", flush=True)
    view = scene.views[0]
    rows, results = [], {}
    for n in (128, 256, 512):
        t0 = time.perf_counter()
        img, cam = D.fisheye_image(scene, sol, view, resolution=n, samples=4)
        t_render = time.perf_counter() - t0
        hdr = tmp / f"office_{n}.hdr"
        D.write_fisheye_hdr(hdr, img, cam)
        for rule, kw, opts in (("2000 cd/m2", {}, ()), ("5 x mean", {"factor": 5.0}, ("-b", "5"))):
            t0 = time.perf_counter()
            ours = D.dgp(img, cam, **kw)
            t_ours = time.perf_counter() - t0
            ref, t_eg = evalglare(hdr, *opts)
            results[(n, rule)] = ours.dgp
            rows.append([n, rule, t_render, ours.E_v, len(ours.sources), ours.dgp, t_ours, ref, t_eg,
                         ours.dgp - ref])
    for r in rows:
        r.append(results[(r[0], r[1])] - results[(512, r[1])])
    C.table(["pixels", "rule", "render (s)", "E_v (lux)", "sources", "DGP ours", "ours (s)", "DGP evalglare",
             "evalglare (s)", "ours - evalglare", "vs 512 px"], rows,
            title=f"3. Office, view '{view.name}', 180-degree fisheye, 4 samples per pixel")


def main():
    print(C.machine_line(), "\n", flush=True)
    t0 = time.perf_counter()
    position_index_gap()
    with tempfile.TemporaryDirectory() as d:
        cie190_column(Path(d))
        office_dgp(Path(d))
    print(f"total {time.perf_counter() - t0:.1f} s, peak RSS {C.peak_rss_mb():.0f} MiB")


if __name__ == "__main__":
    main()
