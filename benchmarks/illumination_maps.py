"""Illumination maps (Arvo 1986) against the methods that were there before them and against
independent references: time, rays, error on rings and points under a faceted reflector and a
glass ball.

Issue 19's cases, at the balanced preset (map_texel 2 cm):

* Faceted reflector: a paraboloid (f = 15 cm, r <= 20 cm, opening downward) of 3008 and 10112
  flat mirror facets (specular 0.9) over a 100 cd lamp at its focus, 2 cm off the axis and 3 cm
  below the focus; a 1 cm sensor grid on the work plane 50 cm below the lamp. Reference: the
  facets' image sources, each footprint clipped exactly to each grid kernel (I s x the solid
  angle of the clipped part from the image; tests/test_illumination_maps.py). "Before": what
  grid_caustic did (the solve's rays over the bounding sphere's cone, a bilinear map at the
  texel sampled at the points) and, for the 3008 facets at the focus, the beam tracer with
  every facet a planar mirror (what carried faceted mirrors before the maps).
* Glass ball: 20 cm across (1280 and 5120 facets), n = 1.5, a 100 cd point light 1 m above it,
  the floor 30 cm below its centre, a 5 mm grid lying on the floor. Reference: the tests'
  independent light tracer (Cyrus-Beck clipping against the facets, Snell, unpolarised
  Fresnel, TIR, both branches followed; 1M rays) binned into the grid's cells. "Before": the
  bilinear map at the texel, the grid 1 mm above the floor (lying on it, it read nothing).
  The floor's element means (the solution's caustic) against the same tracer, before (each
  element the mean of the 2 cm map) and after (the flux landing on it).
* glass_lobby's work plane (10 cm grid): rays, time and E_avg of the caustic, before and after.

Rows: time (s, wall, this machine), rays traced, the worst 5 cm (reflector) or 1.5 cm (ball)
ring against the reference and how many rings are within 3 % (10 %), the 95th-percentile point
error over the points with at least 20 % of the peak, the flux on the grid against the
reference.

Then the floor maps of the earlier cases (a display's texel): the test's reflector (2560 facets,
f = 4 cm, 1 m above a 1 x 1 m floor) on 2 cm rings against the image sources and the beam
tracer, and the 320-facet ball (r 5 cm) against the tracer and its faces as panes.

    python benchmarks/illumination_maps.py         # a few minutes
"""

from __future__ import annotations

import math
import sys
import tempfile
import time
import tracemalloc
from functools import partial
from pathlib import Path

import numpy as np

import _common as C

sys.path.insert(0, str(C.ROOT / "tests"))
import test_illumination_maps as T  # noqa: E402  (the scenes and the independent references)

from radiosity.pipeline import scene_settings  # noqa: E402
from radiosity.scene.load import load_scene  # noqa: E402
from radiosity.transport import illumination_maps as im  # noqa: E402
from radiosity.transport import sensor_maps as sm  # noqa: E402
from radiosity.transport.luminaires import make_sources  # noqa: E402

EDGES = np.arange(0.0, 0.16 + 1e-9, T.RING_WIDTH)


def measured(fn):
    """(result, seconds, peak MB) of fn()."""
    tracemalloc.start()
    t0 = time.perf_counter()
    out = fn()
    dt = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1] / 1e6
    tracemalloc.stop()
    return out, dt, peak


def ring_errors(got, ref):
    e = got / ref - 1
    return f"{100 * np.abs(e).max():.2f} %", f"{100 * np.sqrt((e * e).mean()):.2f} %"


def floor_map(scene, texel):
    """The maps' floor (a rectangle: exact node areas) for ``texel`` m."""
    objects = im.map_objects(scene)
    st = scene_settings(scene)
    from dataclasses import replace

    st = replace(st, map_texel=texel)
    tris, mat, surf = im.scene_triangles(scene)
    paths, _ = im.trace_scene(scene, tris, mat, surf, objects, make_sources(scene), st)
    m = im.grid_map([-0.5, -0.5, 0.0], [1.0, 0, 0], [0, 1.0, 0], texel)
    on = surf[paths.triangle] == 0
    m.splat(paths.points[on], paths.flux[on])
    return m, paths.rays


def reflector(folder: Path):
    import trimesh

    tri = T._reflector()
    trimesh.Trimesh(vertices=tri.reshape(-1, 3), faces=np.arange(len(tri) * 3).reshape(-1, 3),
                    process=False).export(folder / "reflector.obj")
    (folder / "scene.toml").write_text(T.REFLECTOR_SCENE)
    scene = load_scene(folder / "scene.toml")
    floor_map(scene, 0.01)  # warm-up: the compiled kernels load once
    rings = T._polar_rings(EDGES)
    ref = np.array([T._image_sources(tri, p).mean() for p in rings])
    rows = []

    def baseline():
        from radiosity.scene import tolerances
        from radiosity.transport.beams import caustic_at_points, plan_beams
        from raytrace.intersect import Intersector

        tris, _, _ = im.scene_triangles(scene)
        engine = Intersector(tris)
        sources = make_sources(scene)
        trace, _ = plan_beams(scene, sources, 1, 1e-3)  # every facet a planar mirror
        pts = np.concatenate(rings)
        nrm = np.tile([0.0, 0.0, 1.0], (len(pts), 1))
        off = tolerances.SURFACE_OFFSET * float(np.linalg.norm(np.ptp(tris.reshape(-1, 3), axis=0)))
        e = caustic_at_points(trace, pts, nrm, engine, off)[0]
        return e.reshape(len(rings), -1).mean(axis=1)

    got, dt, mb = measured(baseline)
    rows.append(["reflector", "beams, a planar mirror per facet", len(tri), "-", C.fmt(dt), C.fmt(mb),
                 *ring_errors(got, ref), "-"])
    for texel in (0.01, 0.005, 0.0025):
        (m, rays), dt, mb = measured(partial(floor_map, scene, texel))
        got = np.array([m.sample(p)[:, 1].mean() for p in rings])
        rows.append(["reflector", f"maps, texel {texel * 1000:g} mm", len(tri), rays, C.fmt(dt),
                     C.fmt(mb), *ring_errors(got, ref), "-"])
    return rows


def glass_ball(folder: Path):
    import trimesh

    ball = trimesh.creation.icosphere(subdivisions=2, radius=T.BALL["radius"])
    ball.apply_translation(T.BALL["centre"])
    ball.export(folder / "ball.obj")
    T._scene(folder, "ball.obj", "glass", "specular_depth = 15")
    scene = load_scene(folder / "scene.toml")
    tri = np.asarray(ball.triangles)
    (p, w), dt_ref, _ = measured(lambda: T._reference_ball(tri, 100_000, 30, np.random.default_rng(7)))
    r = np.hypot(p[:, 0], p[:, 1])
    ref = np.array([w[(r >= a) & (r < b)].sum() / (math.pi * (b * b - a * a))
                    for a, b in zip(EDGES[:-1], EDGES[1:])])
    ref_flux = w.sum()
    rings = T._polar_rings(EDGES)
    rows = [["glass ball", "independent tracer (reference, 100k rays)", len(tri), 100_000, C.fmt(dt_ref),
             "-", "0", "0", "100 %"]]

    def panes():
        from radiosity.scene import tolerances
        from radiosity.transport.luminaires import point_irradiance
        from radiosity.scene.materials import PANE, SpecularPatches
        from radiosity.transport.specular import transmission
        from raytrace.intersect import Intersector

        tris, mat, surf = im.scene_triangles(scene)
        engine = Intersector(tris)
        kind = np.where(surf == 1, PANE, 0)
        spec = SpecularPatches(kind=kind, specular=np.zeros(len(tris)), ior=np.full(len(tris), 1.5),
                               transmittance=np.ones(len(tris)))
        nrm_t = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        nrm_t /= np.linalg.norm(nrm_t, axis=1)[:, None]
        off = tolerances.SURFACE_OFFSET * 1.5
        vis = partial(transmission, engine, np.arange(len(tris)), nrm_t, spec, offset=off)
        src = make_sources(scene)[0]
        pts = np.concatenate(rings)
        # the light that came through the ball: with panes minus without the ball's shadow
        straight = src.illuminate_white(pts, np.tile([0, 0, 1.0], (len(pts), 1)), off).irradiance[:, 0]
        through = point_irradiance(src, pts, np.tile([0, 0, 1.0], (len(pts), 1)), engine, off,
                                   visibility=vis)
        blocked = point_irradiance(src, pts, np.tile([0, 0, 1.0], (len(pts), 1)), engine, off)
        return ((through - blocked) * (straight > 0)).reshape(len(rings), -1).mean(axis=1)

    got, dt, mb = measured(panes)
    flux = float(sum(g * math.pi * (b * b - a * a) for g, a, b in zip(got, EDGES[:-1], EDGES[1:])))
    rows.append(["glass ball", "faces as panes (before)", len(tri), "-", C.fmt(dt), C.fmt(mb),
                 *ring_errors(got, ref), f"{100 * flux / ref_flux:.1f} % (rings)"])
    for texel in (0.005, 0.0025):
        (m, rays), dt, mb = measured(partial(floor_map, scene, texel))
        got = T._map_rings(m, EDGES)  # a 1 mm lattice over the rings: the caustic is spiky
        rows.append(["glass ball", f"maps, texel {texel * 1000:g} mm", len(tri), rays, C.fmt(dt),
                     C.fmt(mb), *ring_errors(got, ref),
                     f"{100 * float(m.flux[..., 1].sum()) / ref_flux:.1f} %"])
    return rows


# --- issue 19: the balanced preset, sensor grids ---------------------------------------------


def grid_before(scene, grids, texel, depth):
    """What grid_caustic did before issue 19 (kept here to measure against): the solve's rays
    (RAYS_PER_TEXEL at ``texel``, over each object's bounding-sphere cone), each grid a bilinear
    map of nodes ``texel`` apart (`im.grid_map`) taking the segments crossing it strictly before
    their end, sampled at the points. Returns ([(k, 3) lux per grid], rays)."""
    from dataclasses import replace

    objects = [replace(o, triangles=None) for o in im.map_objects(scene)]
    tris, mat, surf = im.scene_triangles(scene)
    engine, optics, offset = im.tracer(scene, tris, mat, surf, objects)
    paths = im.trace_sources(engine, optics, objects, make_sources(scene), texel,
                             max_events=2 * depth, offset=offset)
    out = []
    for pts, (origin, u, v), _ in grids:
        m = im.grid_map(origin, u, v, texel)
        o, d, L = paths.seg_origin, paths.seg_dir, paths.seg_length
        dn = d @ m.normal
        front = dn < 0
        t = np.where(front, ((m.origin - o) @ m.normal) / np.where(front, dn, -1.0), -1.0)
        hit = front & (t > 0) & (t < L)
        x = o[hit] + t[hit, None] * d[hit]
        a, b = (x - m.origin) @ m.u, (x - m.origin) @ m.v
        inside = (a >= 0) & (a <= np.linalg.norm(u)) & (b >= 0) & (b <= np.linalg.norm(v))
        m.splat(x[inside], paths.seg_flux[hit][inside])
        out.append(m.sample(pts))
    return out, paths.rays


def grid_after(scene, grids, texel, depth):
    """grid_caustic as it is, and the rays it traces (per luminaire and object, a square number
    stratified over the object's cone)."""
    t = sm.grid_texel(grids, texel)
    rays = sum(math.isqrt(im.ray_count(o, t, sm.GRID_RAYS_PER_TEXEL)) ** 2 for o in im.map_objects(scene))
    return sm.grid_caustic(scene, grids, texel, depth), rays * len(scene.luminaires)


def point_rows(name, method, facets, got, ref, rings, tol, rays, dt, flux_ref):
    """A table row: worst ring, rings within ``tol``, the 95th-percentile point error where the
    reference has 20 % of its peak, the grid's flux against the reference."""
    g = np.array([got[s].mean() for s in rings])
    r = np.array([ref[s].mean() for s in rings])
    lit = r > 0.05 * r.max()
    e = np.abs(g[lit] / r[lit] - 1)
    bright = ref > 0.2 * ref.max()
    p95 = np.percentile(np.abs(got[bright] / ref[bright] - 1), 95)
    return [name, method, facets, rays, C.fmt(dt), f"{100 * e.max():.2f} % (centre {g[0] / r[0]:.3f})",
            f"{int((e < tol).sum())} / {int(lit.sum())}", f"{100 * p95:.1f} %",
            f"{100 * float(got.sum()) / flux_ref:.2f} %"]


def reflector_balanced(folder: Path):
    rows = []
    focus = np.array([0.0, 0.0, T.WORK_PLANE + T.LAMP_HEIGHT])
    pts, axes, shape = T._grid(0.35, 0.01, T.WORK_PLANE)
    rings = T._ring_sets(pts, np.arange(0.0, 0.30 + 1e-9, 0.05))
    for n_phi, n_r in ((64, 24), (128, 40)):
        tri = T._paraboloid(n_phi, n_r, 0.2, focus, T.REFLECTOR_F)
        for label, off in (("at the focus", (0, 0, 0)), ("2 cm off axis", (0.02, 0, 0)),
                           ("3 cm below focus", (0, 0, -0.03))):
            lamp = focus + np.array(off, float)
            sub = folder / f"{len(tri)}-{label.replace(' ', '_')}"
            sub.mkdir()
            scene = T._balanced_reflector_scene(sub, tri, lamp)
            st = scene_settings(scene)
            (ref_cells, dt_ref, _) = measured(lambda: T._image_source_cells(tri, lamp, T.SPECULAR, pts, 0.01))
            ref = ref_cells / 1e-4
            flux = float(ref.sum())
            name = f"reflector {len(tri)} facets, lamp {label}"
            if n_phi == 64 and label == "at the focus":
                rows.append([name, f"reference (image sources per kernel, {dt_ref:.1f} s)", len(tri), "-",
                             "-", "-", "-", "-", "-"])

                def beams():
                    from radiosity.scene import tolerances
                    from radiosity.transport.beams import caustic_at_points, plan_beams
                    from raytrace.intersect import Intersector

                    tris, _, _ = im.scene_triangles(scene)
                    trace, _ = plan_beams(scene, make_sources(scene), 1, 1e-3)  # a planar mirror per facet
                    off_ = tolerances.SURFACE_OFFSET * float(np.linalg.norm(np.ptp(tris.reshape(-1, 3), axis=0)))
                    # the beams' point values, averaged over each kernel (4 x 4 points)
                    q = (np.arange(4) + 0.5) / 4 * 0.01 - 0.005
                    qx, qy = np.meshgrid(q, q, indexing="ij")
                    sel = np.flatnonzero(np.hypot(pts[:, 0], pts[:, 1]) < 0.3)
                    sub_pts = (pts[sel, None, :] + np.stack([qx.ravel(), qy.ravel(), 0 * qx.ravel()], 1)[None]).reshape(-1, 3)
                    e = caustic_at_points(trace, sub_pts, np.tile([0.0, 0.0, 1.0], (len(sub_pts), 1)),
                                          Intersector(tris), off_)[0]
                    out = np.zeros(len(pts))
                    out[sel] = e.reshape(len(sel), -1).mean(axis=1)
                    return out

                got, dt, _ = measured(beams)
                rows.append(point_rows(name, "before maps: beams, a planar mirror per facet", len(tri), got, ref,
                                       rings, 0.03, "-", dt, flux))
            (got, rays), dt, _ = measured(lambda: grid_before(scene, [(pts, axes, shape)], st.map_texel, st.specular_depth))
            rows.append(point_rows(name, "before: bilinear 2 cm map, sphere cone", len(tri), got[0][:, 1], ref,
                                   rings, 0.03, rays, dt, flux))
            (got, rays), dt, _ = measured(lambda: grid_after(scene, [(pts, axes, shape)], st.map_texel, st.specular_depth))
            rows.append(point_rows(name, "after: 1 cm kernels, facets' cone", len(tri), got[0][:, 1], ref,
                                   rings, 0.03, rays, dt, flux))
    return rows


def _ball_scene(folder: Path, subdivisions: int):
    import trimesh

    ball = trimesh.creation.icosphere(subdivisions=subdivisions, radius=T.GLASS_BALL["radius"])
    ball.apply_translation(T.GLASS_BALL["centre"])
    ball.export(folder / "ball.obj")
    (folder / "scene.toml").write_text(f"""
[materials.floor]
reflectance = 0.5
[materials.glass]
reflectance = 0.0
transmittance = 1.0
ior = {T.GLASS_BALL['ior']}
[[surfaces]]
polygon = [[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]]
material = "floor"
[[surfaces]]
mesh = "ball.obj"
material = "glass"
[[luminaires]]
name = "bulb"
position = {T.GLASS_LIGHT.tolist()}
intensity = {T.INTENSITY}
[solve]
preset = "balanced"
""")
    return load_scene(folder / "scene.toml"), np.asarray(ball.triangles)


def ball_balanced(folder: Path):
    from radiosity.mesh.build import build_mesh
    import shapely

    rows, elem_rows = [], []
    pts, axes, shape = T._grid(0.2, 0.005, 0.0)
    lift = np.array([0.0, 0.0, 0.001])
    rings = T._ring_sets(pts, np.arange(0.0, 0.15 + 1e-9, 0.015))
    for sub_div in (3, 4):
        sub = folder / f"ball{sub_div}"
        sub.mkdir()
        scene, tri = _ball_scene(sub, sub_div)
        st = scene_settings(scene)
        (p, w), dt_ref, _ = measured(lambda: T._reference_convex(tri, T.GLASS_LIGHT, 1.5, 0.0, 1_000_000,
                                                                 np.random.default_rng(23)))
        cells = T._binned(p, w, axes, shape)
        ref = cells / 0.005**2
        name = f"glass ball {len(tri)} facets, 5 mm grid"
        hits = T._binned(p, np.ones(len(w)), axes, shape)  # landings per cell: the reference's own noise
        bright = ref > 0.2 * ref.max()
        own = np.percentile(1 / np.sqrt(np.maximum(hits[bright], 1)), 95)
        rows.append([name, f"reference (independent tracer, 1M rays, {dt_ref:.1f} s)", len(tri), 1_000_000, "-",
                     "-", "-", f"its own noise {100 * own:.1f} %", "-"])
        (got, rays), dt, _ = measured(lambda: grid_before(scene, [(pts + lift, (axes[0] + lift, *axes[1:]), shape)],
                                                          st.map_texel, st.specular_depth))
        rows.append(point_rows(name, "before: bilinear 2 cm map (grid 1 mm up)", len(tri), got[0][:, 1], ref,
                               rings, 0.10, rays, dt, float(ref.sum())))
        (got, rays), dt, _ = measured(lambda: grid_after(scene, [(pts, axes, shape)], st.map_texel, st.specular_depth))
        rows.append(point_rows(name, "after: 5 mm kernels, on the floor", len(tri), got[0][:, 1], ref,
                               rings, 0.10, rays, dt, float(ref.sum())))
        # the floor's element means (the solution's caustic)
        mesh = build_mesh(scene, st.max_patch_area, st.max_element_area)
        res, dt, _ = measured(lambda: im.first_shot(scene, mesh, make_sources(scene), st))
        fe = np.flatnonzero(mesh.patch_surface[mesh.elem_patch] == 0)
        polys = shapely.polygons(mesh.vertices[mesh.elem_corners[fe]][..., :2])
        inside = shapely.STRtree(polys).query(shapely.points(p), predicate="within")
        e_ref = np.zeros(len(fe))
        np.add.at(e_ref, inside[1], w[inside[0]])
        e_ref /= mesh.elem_area[fe]
        lit = e_ref > 0.05 * e_ref.max()
        c = mesh.elem_centroid[fe]
        peak = np.hypot(c[:, 0], c[:, 1]) < 0.02
        from dataclasses import replace

        map_means = replace(res.maps, landings=None).element_irradiance(mesh)  # what the elements had before
        for label, e in (("before: each element the 2 cm map's mean", map_means[fe, 1]),
                         ("after: the flux landing on each element", res.irradiance[fe, 1])):
            err = e[lit] / e_ref[lit] - 1
            elem_rows.append([f"glass ball {len(tri)} facets, {len(fe)} floor elements", label, res.record["rays"],
                              C.fmt(dt), f"{e[peak].mean() / e_ref[peak].mean():.3f}",
                              f"{100 * np.sqrt((err ** 2).mean()):.1f} %", f"{100 * np.abs(err).max():.1f} %"])
    return rows, elem_rows


def lobby():
    """glass_lobby's work plane: the caustic the grid reads, before and after."""
    scene = load_scene(C.ROOT / "sample_rooms" / "glass_lobby" / "scene.toml")
    st = scene_settings(scene)
    g = scene.grids[0]
    nu, nv = int((5 - 2 * g.margin) / g.spacing + 1e-9), int((4 - 2 * g.margin) / g.spacing + 1e-9)
    origin = np.array([g.margin, g.margin, g.height])
    u, v = np.array([nu * g.spacing, 0, 0]), np.array([0, nv * g.spacing, 0])
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    pts = origin + ((i.ravel() + 0.5) / nu)[:, None] * u + ((j.ravel() + 0.5) / nv)[:, None] * v
    grids = [(pts, (origin, u, v), (nu, nv))]
    rows = []
    for label, fn in (("before", grid_before), ("after", grid_after)):
        (got, rays), dt, _ = measured(lambda: fn(scene, grids, st.map_texel, st.specular_depth))
        e = got[0][:, 1]
        rows.append(["glass_lobby work plane (10 cm grid)", label, rays, C.fmt(dt), f"{e.mean():.1f}",
                     f"{e.max():.0f}"])
    return rows


def main():
    print(C.machine_line())
    with tempfile.TemporaryDirectory() as tmp:
        folders = [Path(tmp) / n for n in ("reflector", "ball", "refl_bal", "ball_bal")]
        for f in folders:
            f.mkdir()
        head = ["case", "method", "facets", "rays", "time s", "worst ring", "rings within", "p95 point",
                "grid flux"]
        C.table(head, reflector_balanced(folders[2]),
                title="Issue 19.2: faceted reflector at balanced, 1 cm grid, 5 cm rings (within 3 %)")
        ball_rows, elem_rows = ball_balanced(folders[3])
        C.table(head, ball_rows, title="Issue 19.3: glass ball at balanced, 5 mm grid, 1.5 cm rings (within 10 %)")
        C.table(["case", "method", "rays", "time s", "peak elements", "RMS lit", "worst lit"], elem_rows,
                title="The floor's element means (the solution's caustic) at balanced, against the tracer")
        C.table(["grid", "method", "rays", "time s", "caustic E_avg lx", "E_max lx"], lobby(),
                title="glass_lobby at balanced: the work plane's caustic")
        rows = reflector(folders[0]) + glass_ball(folders[1])
    C.table(["object", "method", "facets", "rays", "time s", "peak MB", "worst ring", "RMS ring", "floor flux"],
            rows, title="Floor maps (map_texel): rings 2 cm wide on the floor, against the references")


if __name__ == "__main__":
    main()
