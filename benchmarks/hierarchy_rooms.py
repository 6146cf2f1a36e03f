"""The sample rooms and the furnace: hierarchical radiosity against the matrix path per surface.

For the office, the Cornell box and the corridor (a mirror and a glazed door), at the balanced
preset: the mean irradiance (lux) of every [[surfaces]] entry with ``transport = "matrix"`` and
``"hierarchical"`` at the same meshing. Two meshings: one element per patch (the matrix's
sources are then the hierarchy's leaves: like against like) and the preset's own (4 elements per
patch: the matrix reads its sources at the patches, a coarser source than the hierarchy's
elements; where the two differ there, the matrix at one element per patch says which is right).
Then the furnace (a closed room with a cabinet, every surface reflecting rho and emitting E:
B = E / (1 - rho), the flux identity; exact by construction for the hierarchy, whose rows the
balance scales to closures of 1: the links' raw sums against 1 are the independent figure) and
the open box (the escaped flux against Lambert's closed form at rho = 0 and the matrix path). Times are the solve's (meshing, rows or leaf rays,
direct light, solve), in one process each, the form-factor cache off.

With ``--reference`` each room is also solved by the matrix at one element per patch with
elements a quarter of the preset's (``--reference-split``) and 4096 rays per element, a reference
finer than both methods at both meshings: each table then shows every column against it, and a
last table the worst surface of each method and meshing against it (whose error a gap is).

    python benchmarks/hierarchy_rooms.py                 # about 3 minutes
    python benchmarks/hierarchy_rooms.py --rooms office --link-tolerance 3e-5
    python benchmarks/hierarchy_rooms.py --reference     # + about 2 minutes
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

import numpy as np

import _common as C

ROOMS = {"office": C.OFFICE, "cornell": C.CORNELL,
         "corridor": C.ROOT / "sample_rooms" / "corridor_mirror" / "scene.toml"}


def surface_means(sol, n):
    from raytrace.optics.colour import LUMINOUS

    out = np.full(n, np.nan)
    for i in range(n):
        sel = (sol.surface_id == i) & ~sol.hidden
        if sel.any():
            out[i] = float((sol.irradiance[sel] @ LUMINOUS * sol.area[sel]).sum() / sol.area[sel].sum())
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rooms", default="office,cornell,corridor")
    p.add_argument("--link-tolerance", type=float, help="override the preset's link_tolerance")
    p.add_argument("--reference", action="store_true",
                   help="also a finer matrix (one element per patch, smaller elements, 4096 rays)")
    p.add_argument("--reference-split", type=float, default=4.0,
                   help="the reference's element area: the preset's divided by this (default 4)")
    p.add_argument("--reference-rays", type=int, default=4096)
    args = p.parse_args(argv)
    from radiosity.pipeline import scene_settings, solve_scene
    from radiosity.scene.load import load_scene

    print(C.machine_line())
    summary, against = [], []
    for name in args.rooms.split(","):
        scene = load_scene(ROOMS[name])
        n = len(scene.surfaces)
        ref = None
        if args.reference:
            st = scene_settings(scene, transport="matrix", backend="raycast")
            a = st.max_element_area / args.reference_split
            st = dataclasses.replace(st, max_patch_area=a, max_element_area=a, rays=args.reference_rays)
            t0 = time.perf_counter()
            sol = solve_scene(scene, st, workers=2, use_cache=False)
            ref = surface_means(sol, n)
            print(f"{name}: reference, the matrix at {sol.summary['counts']['elements']} elements "
                  f"(one per patch), {args.reference_rays} rays per element: {time.perf_counter() - t0:.1f} s")
        for meshing in ("one element per patch", "preset"):
            sols, times = {}, {}
            for transport in ("matrix", "hierarchical"):
                st = scene_settings(scene, transport=transport, backend="raycast")
                if args.link_tolerance:
                    st = dataclasses.replace(st, link_tolerance=args.link_tolerance)
                if meshing != "preset":
                    st = dataclasses.replace(st, max_patch_area=st.max_element_area)
                t0 = time.perf_counter()
                sols[transport] = solve_scene(scene, st, workers=2, use_cache=False)
                times[transport] = time.perf_counter() - t0
            m, h = (surface_means(sols[k], n) for k in ("matrix", "hierarchical"))
            rel = h / m - 1
            rows = [[s.label, m[i], h[i], C.pct(rel[i])] for i, s in enumerate(scene.surfaces)]
            head = ["surface", "matrix lx", "hierarchical lx", "difference"]
            if ref is not None:
                head += ["reference lx", "matrix vs ref.", "hier. vs ref."]
                for i, row in enumerate(rows):
                    row += [ref[i], C.pct(m[i] / ref[i] - 1), C.pct(h[i] / ref[i] - 1)]
                for label, x in (("matrix", m), ("hierarchical", h)):
                    d = np.abs(x / ref - 1)
                    k = int(np.nanargmax(d))
                    against.append([name, meshing, label, C.pct(d[k]), scene.surfaces[k].label,
                                    C.pct(np.nanmedian(d))])
            tr = sols["hierarchical"].summary["transport"]
            C.table(head, rows,
                    title=f"{name}, {meshing} ({sols['matrix'].summary['counts']['elements']} elements): "
                          f"matrix {times['matrix']:.1f} s, hierarchical {times['hierarchical']:.1f} s, "
                          f"{tr['links_per_element']:.1f} links per element, link_tolerance {tr['link_tolerance']:g}")
            e = {k: sols[k].summary["energy"]["relative_residual"] for k in sols}
            summary.append([name, meshing, sols["matrix"].summary["counts"]["elements"], C.pct(np.nanmax(np.abs(rel))),
                            C.pct(np.nanmedian(np.abs(rel))), tr["links_per_element"], C.pct(e["matrix"]),
                            C.pct(e["hierarchical"]), times["matrix"], times["hierarchical"]])
    C.table(["room", "meshing", "elements", "worst surface", "median surface", "links/el",
             "flux residual matrix", "flux residual hier.", "matrix s", "hierarchical s"], summary,
            title="hierarchical against matrix, per surface")
    if against:
        C.table(["room", "meshing", "method", "worst vs reference", "surface", "median vs reference"], against,
                title="each method against the finer matrix reference, per surface")
    furnace(args)
    return 0


def furnace(args):
    """The closed furnace (B = E / (1 - rho); exact by construction once the balance scales the
    rows to closures of 1, so the independent figure is the links' raw sums against 1) and the
    open box (a unit cube without its lid: the escaped flux at rho = 0 is 1 lm of 5 in closed
    form; at rho > 0 the flux identity and the matrix path's escape)."""
    from radiosity.pipeline import scene_settings, solve_scene

    rows = []
    for rho in (0.5, 0.9, 0.99, 0.999):
        scene = C.scene_from_text(C.room_text(rho, emittance=2.0, furniture=True), f"furnace{rho}")
        for transport in ("matrix", "hierarchical"):
            st = scene_settings(scene, preset="balanced", transport=transport, backend="raycast")
            t0 = time.perf_counter()
            sol = solve_scene(scene, st, workers=2, use_cache=False)
            dt = time.perf_counter() - t0
            B = sol.radiosity[~sol.hidden, 0]
            e = sol.summary["energy"]
            dev = sol.summary["transport"].get("closure_deviation", {})
            rows.append([rho, transport, f"{np.abs(B / (2.0 / (1.0 - rho)) - 1).max():.2e}",
                         f"{abs(e['absorbed_lm'] / e['emitted_lm'] - 1):.2e}",
                         C.pct(dev["mean"]) if dev else "-", C.pct(dev["p95"]) if dev else "-",
                         sol.summary["solver"]["iterations"], dt])
    C.table(["rho", "transport", "max |B / (E / (1 - rho)) - 1|", "|absorbed / emitted - 1|",
             "raw link sums vs 1, mean", "p95", "sweeps", "s"], rows,
            title="furnace: a closed room with a cabinet, every surface emitting E = 2 and reflecting rho "
                  "(the first two columns hold by construction for the hierarchy; the raw sums do not)")
    rows = []
    for rho in (0.0, 0.5, 0.9):
        scene = C.scene_from_text(open_box_text(rho), f"open_box{rho}")
        esc = {}
        for transport in ("matrix", "hierarchical"):
            st = scene_settings(scene, preset="balanced", transport=transport, backend="raycast")
            e = solve_scene(scene, st, workers=2, use_cache=False).summary["energy"]
            esc[transport] = e["escaped_lm"]
            rows.append([rho, transport, e["emitted_lm"], e["escaped_lm"],
                         C.pct(e["escaped_lm"] - 1.0) if rho == 0.0 else "-",
                         C.pct(e["escaped_lm"] / esc["matrix"] - 1) if transport != "matrix" else "-",
                         f"{abs(e['relative_residual']):.1e}"])
    C.table(["rho", "transport", "emitted lm", "escaped lm", "vs closed form (1 lm)", "vs matrix",
             "|flux residual|"], rows, title="open box: a unit cube without its lid, every face emitting 1 lm/m2")


def open_box_text(rho):
    """A unit cube without its lid, 10 x 10 elements a face, reflecting rho and emitting 1 lm/m2."""
    polys = [[[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 0, 0], [0, 0, 1], [1, 0, 1], [1, 0, 0]],
             [[0, 1, 0], [1, 1, 0], [1, 1, 1], [0, 1, 1]], [[0, 0, 0], [0, 1, 0], [0, 1, 1], [0, 0, 1]],
             [[1, 0, 0], [1, 0, 1], [1, 1, 1], [1, 1, 0]]]
    text = f"[materials.w]\nreflectance = {rho}\nemittance = 1.0\n"
    for poly in polys:
        text += f'[[surfaces]]\nmaterial = "w"\npolygon = {poly}\n'
    return text + "[solve]\nmax_patch_area = 0.01\nmax_element_area = 0.01\n"


if __name__ == "__main__":
    sys.exit(main())
