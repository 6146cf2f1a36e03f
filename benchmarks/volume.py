"""The volume render's time per frame: a spotlight beam in haze, against the same frame without
the medium (the baseline, measured in the same run).

The scene (arrays, no solve): a 6 x 4 x 3 m room of grey walls (rho 0.5), a spotlight of
5000 cd at the ceiling aimed straight down (a 15 degree half-angle cone, fading out by 20),
direct light by shadow rays (``direct="rays"``; the solution's indirect part is left at 0, so
the image is the beam, its pool on the floor and the haze). The haze: sigma_s = 0.05 per m,
sigma_a = 0.005 per m, g = 0.6.

Rows: no medium; the medium with single scattering only (equiangular distances + shadow rays);
with the volume photon map too (its tracing and kd-tree build counted in the frame). Columns:
seconds per frame (wall clock, the mean of two seeds) and the CPU seconds of all threads, the volume map's build (photon
tracing and kd-tree) within it, rays traced, the frame's mean luminance, its noise (the RMSE between two
renders of different seeds over sqrt 2, relative to the mean luminance) and peak memory.

    python benchmarks/volume.py                # 960 x 540, 4 samples per pixel
    python benchmarks/volume.py --quick        # 320 x 180
    python benchmarks/volume.py --sun          # sun shafts: the daylit office (sunny.toml)

``--sun``: the daylit office under the sun (sample_rooms/daylit_office/sunny.toml, solved at
the draft preset), its view "sun_patch" at the same resolution, ``direct="rays"`` (the sun's
shadow rays through the glazing); rows: no medium (the baseline), and a haze (sigma_s 0.02,
sigma_a 0.002 per m, g 0.7) with single scattering -- the sun's shafts through the facade and
the roof light and the sky's light in the solution left as it is. The volume photon map needs
the sun's photons (`raytrace.volume_photons`); it is left out of this case.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from _common import peak_rss_mb, table


class Spot:
    """I0 cd within ``inner`` degrees of the nadir (-z), a linear fade to 0 at ``outer``."""

    def __init__(self, I0=5000.0, inner=15.0, outer=20.0):
        self.I0, self.inner, self.outer = I0, math.radians(inner), math.radians(outer)

    def intensity_dir(self, d):
        gamma = np.arccos(np.clip(-np.asarray(d)[:, 2], -1.0, 1.0))
        return self.I0 * np.clip((self.outer - gamma) / (self.outer - self.inner), 0.0, 1.0)

    def flux(self):
        g = np.linspace(0.0, self.outer, 4001)
        f = self.intensity_dir(np.stack([np.zeros_like(g), np.sin(g), -np.cos(g)], axis=1)) * np.sin(g)
        return float(2 * math.pi * np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(g)))


def room_scene():
    from raytrace.emitters import PointEmitter
    from raytrace.scene_arrays import RenderScene

    x1, y1, z1 = 6.0, 4.0, 3.0
    quads = [
        [[0, 0, 0], [x1, 0, 0], [x1, y1, 0], [0, y1, 0]],
        [[0, 0, z1], [0, y1, z1], [x1, y1, z1], [x1, 0, z1]],
        [[0, 0, 0], [0, 0, z1], [x1, 0, z1], [x1, 0, 0]],
        [[0, y1, 0], [x1, y1, 0], [x1, y1, z1], [0, y1, z1]],
        [[0, 0, 0], [0, y1, 0], [0, y1, z1], [0, 0, z1]],
        [[x1, 0, 0], [x1, 0, z1], [x1, y1, z1], [x1, y1, 0]],
    ]
    q = np.array(quads, dtype=np.float64)
    nq = len(q)
    verts = q.reshape(-1, 3)
    corners = np.arange(4 * nq).reshape(nq, 4)
    tri = np.concatenate([corners[:, [0, 1, 2]], corners[:, [0, 2, 3]]])
    elem = np.concatenate([np.arange(nq), np.arange(nq)])
    half = np.concatenate([np.zeros(nq, np.int8), np.ones(nq, np.int8)])
    spot = PointEmitter(position=np.array([3.0, 2.0, 2.95]), table=Spot())
    zeros = np.zeros((nq, 3))
    return RenderScene(triangles=verts[tri], material=np.zeros(2 * nq, np.int64), corners=corners[elem],
                       half=half, vertex_radiance=np.zeros((4 * nq, 3)), element_radiance=zeros[elem],
                       emitted=zeros[elem], diffuse=np.full((1, 3), 0.5), specular=np.zeros((1, 3)),
                       transmittance=np.zeros((1, 3)), ior=np.ones(1) * 1.5, roughness=np.zeros(1),
                       thin=np.zeros(2 * nq, bool), motion=np.zeros((2 * nq, 3)), point_lights=(spot,))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="320 x 180 instead of 960 x 540")
    ap.add_argument("--samples", type=int, default=4, help="samples per pixel (default 4)")
    ap.add_argument("--photons", type=int, default=200_000, help="volume photons (default 200000)")
    ap.add_argument("--sun", action="store_true", help="the daylit office's sun shafts instead of the spotlight")
    args = ap.parse_args()
    if args.sun:
        return sun_shafts(args)
    from raytrace.camera import Camera
    from raytrace.integrator import RenderSettings, render
    from raytrace.medium import Medium
    from raytrace.optics.colour import LUMINOUS
    from raytrace.volume import VolumeSettings

    res = (320, 180) if args.quick else (960, 540)
    scene = room_scene()
    cam = Camera(eye=[0.4, 0.5, 1.6], look_at=[3.0, 2.0, 1.2], up=[0, 0, 1], fov=75, resolution=res)
    haze = Medium(sigma_a=0.005, sigma_s=0.05, g=0.6)
    cases = [("no medium (baseline)", None, None),
             ("haze, single scattering", haze, VolumeSettings(multiple=0)),
             (f"haze, single + volume map ({args.photons} photons)", haze, VolumeSettings(photons=args.photons))]
    # compile the kernels outside the timings
    render(scene, Camera(eye=cam.eye, look_at=[3.0, 2.0, 1.2], up=[0, 0, 1], fov=75, resolution=(8, 8)),
           RenderSettings(samples=1, direct="rays", medium=haze, volume=VolumeSettings(photons=1000)))
    rows = []
    base = None
    for name, medium, vs in cases:
        imgs, secs, cpus, rays = [], [], [], 0
        for seed in (0, 1):
            t0, c0 = time.perf_counter(), time.process_time()
            r = render(scene, cam, RenderSettings(samples=args.samples, direct="rays", seed=seed,
                                                  medium=medium, volume=vs))
            secs.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
            imgs.append(r.image @ LUMINOUS)
            rays = r.stats["rays"]["total"]
        mean = float(np.mean(imgs[0]))
        noise = float(np.sqrt(np.mean((imgs[0] - imgs[1]) ** 2) / 2) / max(mean, 1e-300))
        t = float(np.mean(secs))
        base = t if base is None else base
        vp = (r.stats.get("medium") or {}).get("volume_photons") or {}
        build = vp.get("trace_seconds", 0.0) + vp.get("tree_seconds", 0.0)
        rows.append([name, f"{t:.2f}", f"{np.mean(cpus):.2f}", f"{t / base:.2f}", f"{build:.2f}" if vp else "-",
                     f"{rays / 1e6:.1f}", f"{mean:.3g}", f"{100 * noise:.1f} %", f"{peak_rss_mb():.0f}"])
    table(["frame", "s / frame", "CPU s", "x baseline", "of which map build s", "M rays", "mean Y cd/m2",
           "noise (rel. RMSE)", "peak MiB"],
          rows, title=f"Spotlight beam in haze, {res[0]} x {res[1]}, {args.samples} samples per pixel, "
                      "direct light by shadow rays")


def sun_shafts(args):
    """The ``--sun`` case of the module docstring."""
    from dataclasses import replace

    from _common import ROOT
    from radiosity.pipeline import scene_settings, solve_scene
    from radiosity.results.render import camera_from_view, scene_arrays
    from radiosity.scene.load import load_scene
    from raytrace.integrator import RenderSettings, render
    from raytrace.medium import Medium
    from raytrace.optics.colour import LUMINOUS
    from raytrace.volume import VolumeSettings

    res = (320, 180) if args.quick else (960, 540)
    scene = load_scene(ROOT / "sample_rooms" / "daylit_office" / "sunny.toml")
    t0 = time.perf_counter()
    sol = solve_scene(scene, scene_settings(scene, preset="draft"), workers=1)
    arrays = scene_arrays(scene, sol, direct="rays")
    prep = time.perf_counter() - t0
    view = replace(scene.views[0], resolution=res)
    cam = camera_from_view(scene, view)
    haze = Medium(sigma_a=0.002, sigma_s=0.02, g=0.7)
    single = VolumeSettings(multiple=0)
    render(arrays, camera_from_view(scene, replace(view, resolution=(8, 8))),
           RenderSettings(samples=1, direct="rays", medium=haze, volume=single))  # compile
    rows, base = [], None
    for name, medium in (("no medium (baseline)", None), ("haze, the sun's single scattering", haze)):
        imgs, secs = [], []
        for seed in (0, 1):
            t0 = time.perf_counter()
            r = render(arrays, cam, RenderSettings(samples=args.samples, direct="rays", seed=seed,
                                                  medium=medium, volume=single))
            secs.append(time.perf_counter() - t0)
            imgs.append(r.image @ LUMINOUS)
        mean = float(np.mean(imgs[0]))
        noise = float(np.sqrt(np.mean((imgs[0] - imgs[1]) ** 2) / 2) / max(mean, 1e-300))
        t = float(np.mean(secs))
        base = t if base is None else base
        rows.append([name, f"{t:.2f}", f"{t / base:.2f}", f"{r.stats['rays']['total'] / 1e6:.1f}",
                     f"{mean:.4g}", f"{100 * noise:.1f} %", f"{peak_rss_mb():.0f}"])
    table(["frame", "s / frame", "x baseline", "M rays", "mean Y cd/m2", "noise (rel. RMSE)", "peak MiB"], rows,
          title=f"Sun shafts in the daylit office, {res[0]} x {res[1]}, {args.samples} samples per pixel, "
                f"direct light by shadow rays (solve + H_direct {prep:.0f} s, not counted)")


if __name__ == "__main__":
    main()
