"""Adaptive substructuring against uniform meshing on a shadow scene.

A 4 x 4 x 3 m room, a table (1 x 1 x 0.75 m) under a small bright emitter: the floor's
illuminance, sampled on a 1 cm lattice (each point takes the value of the element it lies in),
against a uniform reference mesh; elements, RMS error (relative to the mean) and time for
uniform meshes and adaptive refinement from a coarse one. Hemicube 128, two workers.

    python benchmarks/adaptive.py            # about 5 minutes on two cores

The Cornell box follows (sample_rooms/cornell_box), over all its visible surfaces: each element of
a uniform reference mesh takes the value of the nearest element centroid of the same surface in
the mesh under test; area-weighted RMS relative to the mean.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from radiosity.pipeline import scene_settings, solve_scene
from radiosity.scene import load_scene

SCENE = """
[materials.wall]
reflectance = 0.5
[materials.table]
reflectance = 0.5
[materials.lamp]
reflectance = 0.0
emittance = 20000
[[surfaces]]
box = { min = [0, 0, 0], max = [4, 4, 3] }
material = "wall"
[[surfaces]]
box = { min = [1.5, 1.5, 0.0], max = [2.5, 2.5, 0.75] }
facing = "outward"
material = "table"
[[surfaces]]
polygon = [[1.9, 1.9, 2.5], [1.9, 2.1, 2.5], [2.1, 2.1, 2.5], [2.1, 1.9, 2.5]]
material = "lamp"
"""

LATTICE = np.arange(0.005, 4, 0.01)


def sample_floor(sol) -> np.ndarray:
    """Floor illuminance on the lattice (NaN under the table), element-constant."""
    X, Y = np.meshgrid(LATTICE, LATTICE)
    pts = np.stack([X.ravel(), Y.ravel()], 1)
    fl = (sol.surface_id == 0) & (sol.normal[:, 2] > 0.5) & (sol.centroid[:, 2] < 1e-9) & ~sol.hidden
    c, v = sol.elem_corners[fl], sol.vertices
    lo = np.minimum.reduce([v[c[:, k], :2] for k in range(4)])
    hi = np.maximum.reduce([v[c[:, k], :2] for k in range(4)])
    E = sol.illuminance[fl]
    out = np.full(len(pts), np.nan)
    for k in np.argsort(-(hi - lo).prod(1)):  # larger first, smaller overwrite
        m = (pts[:, 0] >= lo[k, 0]) & (pts[:, 0] < hi[k, 0]) & (pts[:, 1] >= lo[k, 1]) & (pts[:, 1] < hi[k, 1])
        out[m] = E[k]
    return out


def run(scene, area, threshold, resolution=128):
    st = scene_settings(scene, backend="hemicube", hemicube=resolution, max_patch_area=area * 4,
                        max_element_area=area, subdivision_threshold=threshold,
                        min_element_area=area / 64 if threshold else 0.0,
                        max_elements=10**6 if threshold else 0)
    t = time.perf_counter()
    sol = solve_scene(scene, st, workers=2, use_cache=False)
    return sol, time.perf_counter() - t


def cornell_error(sol, ref) -> float:
    from scipy.spatial import cKDTree

    vis = ~ref.hidden
    err2, area = 0.0, 0.0
    for sid in np.unique(ref.surface_id[vis]):
        r = vis & (ref.surface_id == sid)
        t = (~sol.hidden) & (sol.surface_id == sid)
        if not t.any():
            continue
        _, k = cKDTree(sol.centroid[t]).query(ref.centroid[r])
        e = sol.illuminance[t][k] - ref.illuminance[r]
        err2 += float((ref.area[r] * e * e).sum())
        area += float(ref.area[r].sum())
    mean = float((ref.area[vis] * ref.illuminance[vis]).sum() / ref.area[vis].sum())
    return float(np.sqrt(err2 / area) / mean)


def cornell(root: Path):
    scene = load_scene(root / "sample_rooms" / "cornell_box" / "scene.toml")
    # areas in m2: the box is 0.55 m across
    ref, t_ref = run(scene, 0.0001, 0.0)
    rows = [("uniform 1e-4 m2 (reference)", ref.summary["counts"]["elements"], 0.0, t_ref)]
    for area, th in [(0.0016, 0.0), (0.0008, 0.0), (0.0004, 0.0), (0.0032, 0.15), (0.0016, 0.15)]:
        sol, t = run(scene, area, th)
        label = f"uniform {area} m2" if not th else f"adaptive from {area} m2, threshold {th}"
        rows.append((label, sol.summary["counts"]["elements"], cornell_error(sol, ref), t))
    print("\nCornell box")
    print("| mesh | elements | RMS error | time (s) |")
    print("|---|---|---|---|")
    for label, n, err, t in rows:
        print(f"| {label} | {n} | {100 * err:.1f} % | {t:.1f} |")


def main():
    folder = Path(tempfile.mkdtemp())
    (folder / "scene.toml").write_text(SCENE)
    scene = load_scene(folder / "scene.toml")
    ref, t_ref = run(scene, 0.005, 0.0)
    E_ref = sample_floor(ref)
    ok = ~np.isnan(E_ref) & (E_ref > 0)
    rows = [("uniform 0.005 m2 (reference)", ref.summary["counts"]["elements"], 0.0, t_ref)]
    for area, th in [(0.04, 0.0), (0.02, 0.0), (0.01, 0.0), (0.16, 0.15), (0.16, 0.1), (0.08, 0.15), (0.04, 0.1)]:
        sol, t = run(scene, area, th)
        E = sample_floor(sol)
        m = ok & ~np.isnan(E)
        err = float(np.sqrt(np.mean(((E[m] - E_ref[m]) / E_ref[m].mean()) ** 2)))
        label = f"uniform {area} m2" if not th else f"adaptive from {area} m2, threshold {th}"
        rows.append((label, sol.summary["counts"]["elements"], err, t))
    print("| mesh | elements | RMS error | time (s) |")
    print("|---|---|---|---|")
    for label, n, err, t in rows:
        print(f"| {label} | {n} | {100 * err:.1f} % | {t:.1f} |")
    cornell(Path(__file__).resolve().parent.parent)


if __name__ == "__main__":
    main()
