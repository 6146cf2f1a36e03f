"""Form-factor accuracy against Howell's closed forms, and what it costs.

Measured: the surface-to-surface form factor F(surface 0 -> surface 1) of the three cases of
tests/test_formfactors.py (two opposed unit squares at distance 1; two unit squares at right angles
sharing an edge; a 1 cm square under the corner of a 1 x 1 rectangle at distance 1), each built
through the real pipeline: the scene TOML, `load_scene`, `scene_settings(scene, hemicube=R)` or
`scene_settings(scene, rays=N)` (the balanced preset's mesh), `build_mesh`,
`compute_form_factors(mesh, settings, backend=..., workers=1)`, and the element rows aggregated
to surfaces as tests/conftest.py `surface_form_factors` does (F_ij = sum_e A_e F_eq / A_i).

Reported per setting: the signed relative error (computed / exact - 1) of each case, and the time
per row: form-factor wall seconds (`ff.stats["seconds"]`, which includes the GL context for the
hemicube) summed over the three cases divided by the elements summed over the three cases.

A last row, "centroid rule", is the limit the hemicube converges to as R grows: the exact
(occlusion-free, Lambert contour) point-to-polygon form factor at each receiving element's
(lifted) centroid, area-averaged. The ray caster samples points over each element, so its limit
is the exact area average; the hemicube's is this.

The ray caster uses the pipeline's fixed seed: one sample of a random error, not its RMS
(benchmarks/backends.py averages over seeds).

    python benchmarks/formfactor_accuracy.py            # about 1.5 minutes
    python benchmarks/formfactor_accuracy.py --quick    # R <= 256, N <= 4096
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

import _common as C

HEMICUBE = (32, 64, 128, 256, 512)
RAYS = (64, 256, 1024, 4096, 16384)


def centroid_rule(mesh, scene):
    """Area-weighted mean over surface 0's elements of the exact point-to-polygon form factor to
    surface 1 at the element centroid lifted by the surface offset (the hemicube's eye)."""
    from radiosity.scene import tolerances
    from radiosity.formfactors.analytic import point_to_polygon

    sel = mesh.elem_surface == 0
    eye = mesh.elem_centroid[sel] + tolerances.SURFACE_OFFSET * mesh.diagonal * mesh.elem_normal[sel]
    target = np.asarray(scene.surfaces[1].polygons[0], dtype=np.float64)
    f = point_to_polygon(eye, mesh.elem_normal[sel], target)
    a = mesh.elem_area[sel]
    return float((a * f).sum() / a.sum())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip R = 512 and N = 16384")
    args = ap.parse_args(argv)

    from radiosity.formfactors import compute_form_factors
    from radiosity.mesh.build import build_mesh
    from radiosity.pipeline import scene_settings

    hemi = HEMICUBE[:-1] if args.quick else HEMICUBE
    rays = RAYS[:-1] if args.quick else RAYS
    print(C.machine_line())
    exact = C.howell_exact()
    cases = {}
    for name, text in C.HOWELL_SCENES.items():
        scene = C.scene_from_text(text, name)
        s = scene_settings(scene)
        mesh = build_mesh(scene, s.max_patch_area, s.max_element_area)
        cases[name] = (scene, mesh)
    print("meshes (balanced preset): " + ", ".join(
        f"{n}: {m.n_patches} patches, {m.n_elements} elements" for n, (_, m) in cases.items()))
    print("exact: " + ", ".join(f"{n} {exact[n]:.5f}" for n in cases))
    print()

    rows = []
    settings_list = [("hemicube", r) for r in hemi] + [("raycast", n) for n in rays]
    for backend, value in settings_list:
        errs, seconds, elements = [], 0.0, 0
        for name, (scene, mesh) in cases.items():
            kw = {"hemicube": value} if backend == "hemicube" else {"rays": value}
            settings = scene_settings(scene, **kw)
            t0 = time.perf_counter()
            ff = compute_form_factors(mesh, settings, backend=backend, workers=1)
            wall = time.perf_counter() - t0
            got = C.surface_form_factors(mesh, ff)[0, 1]
            errs.append(got / exact[name] - 1.0)
            seconds += ff.stats.get("seconds", wall)
            elements += mesh.n_elements
        label = f"R = {value}" if backend == "hemicube" else f"N = {value}"
        rows.append([backend, label] + [f"{100 * e:+.3f} %" for e in errs]
                    + [f"{max(abs(e) for e in errs) * 100:.3f} %", f"{seconds:.2f}",
                       f"{1e3 * seconds / elements:.3f}"])
        print(f"  {backend} {label}: {seconds:.2f} s", file=sys.stderr, flush=True)
    limit = [centroid_rule(m, sc) / exact[n] - 1.0 for n, (sc, m) in cases.items()]
    rows.append(["hemicube limit", "centroid rule"] + [f"{100 * e:+.3f} %" for e in limit]
                + [f"{max(abs(e) for e in limit) * 100:.3f} %", "-", "-"])
    C.table(["backend", "setting", "parallel", "perpendicular", "differential", "worst |err|",
             "FF s (3 cases)", "ms / row"], rows,
            title="Form factors against Howell's closed forms (relative error, balanced-preset "
                  "meshes, workers=1)")


if __name__ == "__main__":
    main()
