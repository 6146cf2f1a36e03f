"""Daylight glare probability from a fisheye image, as Radiance's evalglare computes it, and
the fisheye itself: the render of a view, the luminaires drawn in, a Radiance picture of it.

DGP (Wienold and Christoffersen 2006)
-------------------------------------
    DGP = 5.87e-5 E_v + 9.18e-2 log10(1 + sum_s L_s^2 omega_s / (E_v^1.87 P_s^2)) + 0.16

with the coefficients as the paper publishes them (and EN 17037 quotes them), `dgp_formula`;
evalglare 3.06 (the build pyradiance ships) uses 0.092 and 0.159 instead, which puts its DGP
0.001 - 2e-4 log10(1 + sum / E_v^1.87) below ours on the same image (0.001 without glare
sources, 0 at a sum of 1e5 E_v^1.87). It is taken
from a 180-degree angular fisheye (`raytrace.camera.Camera` with ``projection="angular"``,
Radiance's -vta), capped at 1. The low-light factor exp(0.024 E_v - 4) / (1 + exp(0.024 E_v - 4))
below 1000 lux (Wienold 2009, evalglare 1.03 to 2.x) is applied only with ``low_light=True``:
the evalglare that pyradiance ships (3.x) no longer applies it, and the 2006 formula has none.
E_v = sum L cos(theta) omega over the hemisphere in front of the eye.
Glare-source pixels, by the default rule of evalglare 3.x (the build pyradiance ships, 3.06):
luminance above a fixed 2000 cd/m2; or, with ``factor`` (evalglare's -b with a value up to 100,
whose 2.x default was 5), above ``factor`` x the image's mean luminance (solid-angle weighted
over the hemisphere), the rule of Wienold and Christoffersen's paper. Pixels closer than
0.1 rad to each other join one source (single linkage, evalglare's search radius); pixels of a source at or above
50,000 cd/m2 are split into sources of their own (evalglare's peak extraction). Each source's
L_s is its solid-angle weighted mean luminance, omega_s its solid angle, P_s the position index
at its solid-angle weighted mean pixel position: Levin's fit above the line of sight, Iwata's
1 + f r below it (r = sqrt(tan^2 phi + tan^2 theta_h) capped at 3, f = 0.8, or 1.2 for r > 0.6),
at most 16. `dgp` works on any fisheye image; the report gives DGP only where the scene has a
``[sky]``, from `fisheye_image`: the render of the solution, with the luminaires that have a
luminous opening drawn in as disks of their solid angle and luminance (`draw_luminaires`; the
renderer's luminaires are points, which a camera ray never meets). `write_fisheye_hdr` writes
the image as a Radiance picture with its -vta view, for evalglare.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from radiosity.results.glare import luminaire_shape, position_index, ugr, visible_from
from raytrace.optics.colour import LUMINOUS, RADIANCE_EFFICACY

#: DGP (Wienold and Christoffersen 2006, as published)
DGP_C1, DGP_C2, DGP_C3, DGP_EV_EXPONENT = 5.87e-5, 9.18e-2, 0.16, 1.87
#: evalglare's defaults: the glare-source threshold (cd/m2; 3.x), merge radius (rad), peak limit
GLARE_THRESHOLD = 2000.0
GLARE_MERGE_ANGLE = 0.1
GLARE_PEAK_LUMINANCE = 50000.0
#: fisheye render for DGP: pixels across, samples per pixel
FISHEYE_RESOLUTION = 256
FISHEYE_SAMPLES = 4


def evalglare_position_index(directions, forward, up) -> np.ndarray:
    """evalglare's position index (m,): Levin's fit above the line of sight, Iwata's 1 + f r
    below it, at most 16 (see the module docstring). directions (m, 3) unit."""
    d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    f, u = np.asarray(forward, float), np.asarray(up, float)
    p = position_index(d, f, u, "levin")
    side = np.cross(f, u)
    phi = np.arcsin(np.clip(d @ u, -1, 1))  # vertical angle, > 0 above the line of sight
    theta_h = np.arcsin(np.clip(d @ side, -1, 1))  # horizontal angle
    below = phi < 0
    r = np.sqrt(np.tan(phi) ** 2 + np.tan(theta_h) ** 2)
    fact = np.where(r > 0.6, 1.2, 0.8)
    p = np.where(below, 1.0 + fact * np.minimum(r, 3.0), p)
    return np.minimum(np.where(np.isfinite(p), p, 16.0), 16.0)


@dataclass
class DGPResult:
    """dgp, E_v (lux, from the image), the threshold (cd/m2), the low-light factor applied (1
    unless asked for), and per glare source its luminance (cd/m2), solid angle (sr), position
    index and pixel count."""

    dgp: float
    E_v: float
    threshold: float
    low_light_factor: float
    sources: list = field(default_factory=list)


def _clusters(dirs: np.ndarray, angle: float) -> np.ndarray:
    """Labels (k,) of single-linkage clusters of unit directions (k, 3) closer than ``angle``."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    k = len(dirs)
    if k == 0:
        return np.zeros(0, dtype=np.int64)
    pairs = cKDTree(dirs).query_pairs(2.0 * math.sin(angle / 2.0), output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(k, k)) if len(pairs) \
        else coo_matrix((k, k))
    return connected_components(graph, directed=False)[1]


def dgp_formula(E_v: float, luminance, solid_angle, position_index) -> float:
    """DGP (capped at 1) at the vertical illuminance ``E_v`` (lux) of glare sources of
    ``luminance`` (k,) cd/m2, ``solid_angle`` (k,) sr and ``position_index`` (k,); k may be 0.
    No low-light factor (see `dgp`)."""
    L, w, p = (np.asarray(a, dtype=np.float64).reshape(-1) for a in (luminance, solid_angle,
                                                                      position_index))
    total = float(np.sum(L * L * w / (p * p)))
    value = DGP_C1 * E_v + DGP_C3
    if total > 0 and E_v > 0:
        value += DGP_C2 * math.log10(1.0 + total / E_v ** DGP_EV_EXPONENT)
    return min(value, 1.0)


def dgp(image, camera, *, threshold: float = GLARE_THRESHOLD, factor: float | None = None,
        merge_angle: float = GLARE_MERGE_ANGLE, peak: float = GLARE_PEAK_LUMINANCE,
        low_light: bool = False) -> DGPResult:
    """DGP of a fisheye image (see the module docstring for the rule).

    image : (h, w, 3) linear RGB, cd/m2 (Y by `LUMINOUS`), or (h, w) luminance, cd/m2
    camera : the `raytrace.camera.Camera` the image was taken with (an angular fisheye)
    threshold : fixed glare-source threshold, cd/m2 (used where ``factor`` is None)
    factor : the threshold is ``factor`` x the mean luminance instead (evalglare 2.x: 5)
    low_light : multiply by the low-light factor below 1000 lux (evalglare 2.x)
    """
    img = np.asarray(image, dtype=np.float64)
    L = img @ LUMINOUS if img.ndim == 3 else img
    h, w = L.shape
    if (w, h) != tuple(camera.resolution):
        raise ValueError(f"image is {w} x {h} pixels, the camera {camera.resolution}")
    dirs = camera.pixel_directions()
    omega = camera.pixel_solid_angles()
    f = camera.forward
    cos = dirs @ f
    valid = camera.inside() & (cos >= 0.0)
    E_v = float(np.sum((cos * omega * L)[valid]))
    mean = float(np.sum((omega * L)[valid]) / np.sum(omega[valid]))
    thr = float(threshold) if factor is None else float(factor) * mean
    glare = valid & (L > thr)
    iy, ix = np.nonzero(glare)
    gd, gl, gw = dirs[iy, ix], L[iy, ix], omega[iy, ix]
    label = _clusters(gd, merge_angle)
    if len(gl) and gl.max() >= peak:  # peak extraction: the brightest pixels of each source
        hot = gl >= peak
        sub = _clusters(gd[hot], merge_angle)
        label = label.copy()
        label[hot] = label.max() + 1 + sub
    sources = []
    for s in np.unique(label):
        m = label == s
        om = float(gw[m].sum())
        lum = float((gw[m] * gl[m]).sum() / om)
        cx = float((gw[m] * (ix[m] + 0.5)).sum() / om)
        cy = float((gw[m] * (iy[m] + 0.5)).sum() / om)
        _, cd = camera.rays(np.array([[cx, cy]]))
        p = float(evalglare_position_index(cd, f, camera.true_up)[0])
        sources.append({"L": lum, "omega": om, "p": p, "pixels": int(m.sum())})
    value = dgp_formula(E_v, [g["L"] for g in sources], [g["omega"] for g in sources],
                        [g["p"] for g in sources])
    low = 1.0
    if low_light and E_v < 1000.0:
        low = math.exp(0.024 * E_v - 4.0) / (1.0 + math.exp(0.024 * E_v - 4.0))
    return DGPResult(dgp=value * low, E_v=E_v, threshold=thr, low_light_factor=low, sources=sources)


def fisheye_camera(view, resolution: int = FISHEYE_RESOLUTION):
    """The 180-degree angular fisheye (square, ``resolution`` pixels across) at a view's eye."""
    from raytrace.camera import Camera

    return Camera(eye=view.eye, look_at=view.look_at, up=view.up, fov=180.0,
                  resolution=(resolution, resolution), projection="angular")


def draw_luminaires(image, camera, sources) -> np.ndarray:
    """The luminaires' luminous openings drawn into a fisheye (a render shows point luminaires
    not at all): each `GlareSource` as a disk of its solid angle about its direction, at the
    luminance that keeps its L omega (= I / r^2) over the pixels the disk covers (the nearest
    pixel where the disk is smaller than one). image (h, w, 3) cd/m2; returns a new image."""
    img = np.array(image, dtype=np.float64, copy=True)
    if not sources:
        return img
    dirs = camera.pixel_directions()
    omega = camera.pixel_solid_angles()
    inside = camera.inside()
    for s in sources:
        d = np.asarray(s.direction, dtype=np.float64)
        cos_a = 1.0 - s.solid_angle / (2.0 * math.pi)  # a cone of the source's solid angle
        cos = dirs @ d
        mask = inside & (cos >= cos_a)
        if not mask.any():
            mask = np.zeros_like(inside)
            mask[np.unravel_index(np.argmax(np.where(inside, cos, -2.0)), cos.shape)] = True
        img[mask] = s.luminance * s.solid_angle / float(omega[mask].sum())
    return img


def fisheye_image(scene, sol, view, *, resolution: int = FISHEYE_RESOLUTION,
                  samples: int = FISHEYE_SAMPLES, seed: int = 0, luminaires: bool = True, rays=None):
    """Render a view's 180-degree fisheye from the solution: ((n, n, 3) cd/m2, black outside
    the circle; the camera). luminaires : draw the luminous openings of the luminaires seen
    from the eye (`draw_luminaires`; those without one are not drawn). rays : the solution's
    `radiosity.transport.points.SceneRays` where the caller has them."""
    from radiosity.results.render import scene_arrays
    from radiosity.transport.points import SceneRays
    from radiosity.transport.luminaires import make_sources
    from raytrace.integrator import RenderSettings, render

    cam = fisheye_camera(view, resolution)
    img = render(scene_arrays(scene, sol), cam, RenderSettings(samples=samples, seed=seed)).image
    img[~cam.inside()] = 0.0
    if luminaires and scene.luminaires:
        sources = make_sources(scene)
        shapes = [luminaire_shape(s, lum) for s, lum in zip(sources, scene.luminaires)]
        seen = ugr(sources, shapes, cam.eye, cam.forward, cam.true_up, 1.0, method="levin",
                   visible=visible_from(rays if rays is not None else SceneRays(sol), cam.eye))
        img = draw_luminaires(img, cam, seen.sources)
    return img, cam


def write_fisheye_hdr(path, image, camera) -> None:
    """Write ``image`` (h, w, 3) cd/m2 as a Radiance RGBE picture (flat scanlines) whose header
    carries the camera's view (``VIEW= -vta ...`` for an angular fisheye), in Radiance's units:
    RGB / 179, so a grey pixel reads back as the same luminance (Radiance weighs R, G, B by
    0.265, 0.670, 0.065 rather than Rec. 709's 0.2126, 0.7152, 0.0722)."""
    from pathlib import Path

    from raytrace.atomic import atomic_write

    img = np.maximum(np.asarray(image, dtype=np.float64), 0.0) / RADIANCE_EFFICACY
    h, w, _ = img.shape
    v = img.max(axis=2)
    mant, expo = np.frexp(v)
    scale = np.where(v > 1e-32, mant * 256.0 / np.where(v > 1e-32, v, 1.0), 0.0)
    rgbe = np.zeros((h, w, 4), dtype=np.uint8)
    rgbe[..., :3] = np.clip(img * scale[..., None], 0, 255).astype(np.uint8)
    rgbe[..., 3] = np.where(v > 1e-32, expo + 128, 0).astype(np.uint8)
    vt = "-vta" if camera.projection == "angular" else "-vtv"
    hv = float(camera.fov)
    vv = hv * h / w if camera.projection == "angular" else math.degrees(2 * math.atan(camera.tan_half_fov[1]))
    fmt = lambda a: " ".join(f"{x:.9g}" for x in a)  # noqa: E731
    head = (f"#?RADIANCE\nSOFTWARE= radiosity\nVIEW= {vt} -vp {fmt(camera.eye)} -vd {fmt(camera.forward)} "
            f"-vu {fmt(camera.true_up)} -vh {hv:.9g} -vv {vv:.9g}\nFORMAT=32-bit_rle_rgbe\n\n-Y {h} +X {w}\n")
    atomic_write(path, lambda tmp: Path(tmp).write_bytes(head.encode("ascii") + rgbe.tobytes()))
