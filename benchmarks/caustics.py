"""Light by way of mirrors and panes: the beam tracer's caustic polygons against point-sampled
image sources, on the corridor sample, and what the caustic imprints cost in elements.

Scenes: sample_rooms/corridor_mirror (its lobby downlight shines through the glazed door into
the corridor, onto the mirror wall and back), and the same corridor with a 100 cd bulb at
(5, 0.8, 1.8) beside the mirror ("corridor + bulb").

Reference: an image tree evaluated at 12 x 12 points per floor element (the classic
point-by-point virtual-source method, independent of the beam tracer's polygon clipping):
every sequence of up to ``specular_depth`` specular events (a mirror's reflection, a pane passed,
a pane's reflection; the same polygon never twice in a row) gives an image source; a point gets
its light where the path built back from the point through the images meets each polygon inside
its outline, on the right sides, with every leg clear (Embree), weighted by the specular
reflectances and Fresnel slab coefficients; plus the straight light, likewise at 12 x 12 points.

Methods (rows):
- ``beams``: what `radiosity solve` now does: straight light at 2 x 2 points per element plus
  the caustic polygons' exact element averages on the imprinted mesh (seconds: tracing and
  element integration over every element, the straight light's shadow rays included; not the
  imprinted meshing, whose cost is in the element table);
- ``image sources 2x2``: the image tree at the 2 x 2 points per element the luminaires' image
  sources were sampled at before (radiosity.transport.luminaires of the previous round, with
  shadow rays through panes), on the mesh without imprints.
The emitting panels' light by way of the mirror is the extended form factors' and is not in
either row (the illumination-map and image-emitter rows of the same table come with their
branches). ``error``: the 95th percentile over floor elements (lit above 1 % of the largest)
of |E / E_ref - 1|, E = straight + caustic, lux.

    python benchmarks/caustics.py          # about a minute
"""

from __future__ import annotations

import itertools
import sys
import time
from pathlib import Path
import numpy as np

import _common as C

CORRIDOR = C.ROOT / "sample_rooms" / "corridor_mirror" / "scene.toml"
REFERENCE_SIDE = 12


def image_tree(points, normals, polygons, source, engine, offset, depth):
    """(m,) lux (white): the light of ``source`` at points by way of every chain of at most
    ``depth`` specular events (see the module docstring), independent of the beam tracer."""
    from radiosity.scene.materials import DIFFUSE, MIRROR, PANE
    from raytrace.optics.fresnel import slab
    import shapely
    from radiosity.scene.geometry import to_plane

    spec = [p for p in polygons if p.kind != DIFFUSE]
    events = [(p, "m") for p in spec if p.kind == MIRROR] + \
             [(p, e) for p in spec if p.kind == PANE for e in ("t", "r")]
    out = np.zeros(len(points))
    x0 = points + offset * normals
    for n in range(1, depth + 1):
        for seq in itertools.product(events, repeat=n):
            if any(a[0].index == b[0].index for a, b in zip(seq, seq[1:])):
                continue
            images = [source]
            for p, e in seq:
                images.append(images[-1].mirrored(p.points[0], p.normal) if e != "t" else images[-1])
            sr = images[-1].illuminate_white(points, normals, offset)
            ok = sr.valid.copy()
            w = np.ones(len(points))
            after = x0.copy()                                   # the path's next point
            for k in range(n - 1, -1, -1):
                p, e = seq[k]
                img = np.asarray(images[k + 1].position)
                d = img - after
                t = ((p.points[0] - after) @ p.normal) / (d @ p.normal)
                y = after + t[:, None] * d
                ok &= (t > 0) & (t < 1)
                uv = to_plane(y, p.frame)
                ok &= shapely.contains_xy(p.outline, uv[:, 0], uv[:, 1])
                before = np.asarray(images[k].position)          # the previous image's side
                s_after = (after - p.points[0]) @ p.normal
                s_before = (before - p.points[0]) @ p.normal
                ok &= (s_after > 0) & (s_before > 0) if e == "m" else \
                    (s_after * s_before > 0 if e == "r" else s_after * s_before < 0)
                leg = after - y
                dist = np.linalg.norm(leg, axis=1)
                u = leg / np.maximum(dist, 1e-300)[:, None]
                cos = np.abs(u @ p.normal)
                if e == "m":
                    w *= p.specular
                else:
                    R, T = slab(cos, p.ior, p.transmittance)
                    w *= T if e == "t" else R
                idx = np.nonzero(ok)[0]
                if len(idx):
                    start = y[idx] + offset * u[idx]
                    ok[idx] &= ~engine.occluded(start, leg[idx], np.maximum(dist[idx] - 2 * offset, 0))
                after = y
            src = np.asarray(source.position)
            leg = src - after
            dist = np.linalg.norm(leg, axis=1)
            idx = np.nonzero(ok)[0]
            if len(idx):
                u = leg[idx] / dist[idx, None]
                ok[idx] &= ~engine.occluded(after[idx] + offset * u, leg[idx], dist[idx] - 2 * offset)
            out += np.where(ok, sr.irradiance[:, 0] * w, 0.0)
    return out


def floor_elements(mesh):
    return np.nonzero(mesh.elem_normal[:, 2] > 0.99)[0]


def run(scene, label, rows, counts):
    from radiosity.scene import tolerances
    from radiosity.mesh.build import build_mesh
    from radiosity.mesh.caustic_imprints import caustic_imprints
    from radiosity.pipeline import scene_settings
    from radiosity.transport import beams, caustic_output
    from radiosity.transport.luminaires import element_direct, element_points, make_sources, point_irradiance
    from raytrace.intersect import Intersector

    st = scene_settings(scene)
    sources = make_sources(scene)
    t0 = time.perf_counter()
    trace, _ = beams.plan_beams(scene, sources, st.specular_depth, st.specular_threshold)
    t_trace = time.perf_counter() - t0
    t0 = time.perf_counter()
    mesh = build_mesh(scene, st.max_patch_area, st.max_element_area, imprints=caustic_imprints(trace))
    t_mesh = time.perf_counter() - t0
    t0 = time.perf_counter()
    plain = build_mesh(scene, st.max_patch_area, st.max_element_area)
    t_plain = time.perf_counter() - t0
    counts.append((label, plain.n_elements, mesh.n_elements, t_plain, t_mesh, len(trace.caustics)))
    from raytrace.optics.colour import LUMINOUS

    scale = np.array([float(s.scale @ LUMINOUS) for s in sources])

    def reference(m):
        fl = floor_elements(m)
        pts, k = element_points(m, REFERENCE_SIDE)
        pts = pts.reshape(m.n_elements, k, 3)[fl].reshape(-1, 3)
        nrm = np.repeat(m.elem_normal[fl], k, axis=0)
        eng = Intersector(m.patch_triangles()[0])
        off = tolerances.SURFACE_OFFSET * m.diagonal
        e = np.zeros(len(pts))
        for s, src in zip(scale, sources):
            e += s * (point_irradiance(src, pts, nrm, eng, off)
                      + image_tree(pts, nrm, trace.polygons, src, eng, off, st.specular_depth))
        return fl, e.reshape(len(fl), k).mean(axis=1)

    t0 = time.perf_counter()
    fl, ref = reference(mesh)
    t_ref = time.perf_counter() - t0

    engine = Intersector(mesh.patch_triangles()[0])
    hidden = np.zeros(mesh.n_elements, bool)
    t0 = time.perf_counter()
    straight = element_direct(mesh, sources, engine, hidden)
    caustic = caustic_output.element_caustic(mesh, trace, hidden)
    t_beams = t_trace + time.perf_counter() - t0
    got = (scale[:, None] * (straight + caustic)).sum(axis=0)[fl]
    rows.append(("beams", label, t_beams, _error(got, ref)))

    # the previous round's method: image sources at 2 x 2 points per element (every element,
    # as the solve's first shot needs), no imprints
    pfl, pref = reference(plain)
    t0 = time.perf_counter()
    pts, k = element_points(plain, 2)
    nrm = np.repeat(plain.elem_normal, k, axis=0)
    eng = Intersector(plain.patch_triangles()[0])
    off = tolerances.SURFACE_OFFSET * plain.diagonal
    old = np.zeros(len(pts))
    for s, src in zip(scale, sources):
        old += s * (point_irradiance(src, pts, nrm, eng, off)
                    + image_tree(pts, nrm, trace.polygons, src, eng, off, st.specular_depth))
    t_old = time.perf_counter() - t0
    rows.append(("image sources 2x2", label, t_old, _error(old.reshape(-1, k).mean(axis=1)[pfl], pref)))
    rows.append((f"reference ({REFERENCE_SIDE}x{REFERENCE_SIDE} image tree)", label, t_ref, 0.0))


def _error(got, ref) -> float:
    lit = ref > 0.01 * ref.max()
    return float(np.quantile(np.abs(got[lit] / ref[lit] - 1), 0.95))


def main(argv=None):
    from radiosity.scene.load import load_scene

    rows, counts = [], []
    scene = load_scene(CORRIDOR)
    run(scene, "corridor_mirror", rows, counts)
    text = CORRIDOR.read_text() + '\n[[luminaires]]\nname = "bulb"\nposition = [5, 0.8, 1.8]\nintensity = 100\n'
    import shutil
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scene.toml"
        path.write_text(text)
        shutil.copy(CORRIDOR.parent / "downlight.ies", tmp)
        run(load_scene(path), "corridor + bulb", rows, counts)
    print(f"{'method':<32} {'scene':<18} {'seconds':>8} {'error':>8}")
    for m, s, t, e in rows:
        print(f"{m:<32} {s:<18} {t:8.2f} {100 * e:7.2f}%")
    print()
    print(f"{'scene':<18} {'elements':>9} {'imprinted':>10} {'mesh s':>7} {'imprinted s':>12} {'caustic polygons':>17}")
    for s, a, b, ta, tb, c in counts:
        print(f"{s:<18} {a:9d} {b:10d} {ta:7.2f} {tb:12.2f} {c:17d}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
