"""Scene to solution: mesh, form factors (cached), solve, gather. What `radiosity solve` runs."""

from __future__ import annotations

import time
from contextlib import contextmanager

import numpy as np

from . import __version__
from .formfactors import cache as ff_cache
from .formfactors import compute_form_factors
from .mesh import build_mesh
from .presets import Settings, resolve_settings
from .solution import Solution
from .solve import LUMINOUS, energy_balance, gather_elements, patch_matrix, solve_patches


class Timer:
    """Stage timings in seconds, in the order the stages ran."""

    def __init__(self):
        self.stages = {}

    @contextmanager
    def stage(self, name):
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.stages[name] = self.stages.get(name, 0.0) + time.perf_counter() - t0


def scene_settings(scene, **overrides) -> Settings:
    total = sum(sum(_area(p) for p in s.polygons) for s in scene.surfaces)
    return resolve_settings(scene.solve, total, scene.unit_scale, **overrides)


def _area(poly):
    from .scene import polygon_normal_area

    return polygon_normal_area(poly)[1]


def solve_scene(scene, settings: Settings | None = None, *, workers=None, progress=False,
                use_cache: bool = True, cache_folder=None, gl=None, log=None,
                dim: dict | None = None, client=None) -> Solution:
    """Solve ``scene``; returns a Solution whose summary holds counts, timings and convergence.

    dim : extra dimming per luminaire name (what-if runs reuse the cached form factors and the
    cached direct light of each luminaire, which scale linearly).
    client : a dask.distributed Client to split the hemicube rows over a cluster's workers.
    """
    settings = settings or scene_settings(scene)
    timer = Timer()
    say = log or (lambda msg: None)
    with timer.stage("meshing"):
        mesh = build_mesh(scene, settings.max_patch_area, settings.max_element_area)
    say(f"meshed: {mesh.n_patches} patches, {mesh.n_elements} elements")

    ff = None
    with timer.stage("form_factors"):
        backend = settings.backend
        if backend == "auto":
            from .formfactors import choose_backend, probe_renderer

            backend = choose_backend(probe_renderer()[0] if gl is None else gl)
        spec = None
        if any(m.is_specular for m in scene.materials):
            from .specular import specular_patches

            spec = specular_patches(scene.materials, mesh.patch_material)
        key = ff_cache.cache_key(mesh, backend, settings, spec)
        if use_cache:
            ff = ff_cache.load(key, cache_folder)
        cached = ff is not None
        if ff is None:
            ff = compute_form_factors(mesh, settings, backend=backend, workers=workers,
                                      progress=progress, gl=gl, client=client, specular=spec)
            if use_cache:
                ff_cache.store(key, ff, cache_folder)
    say(f"form factors: {ff.backend} ({'cached' if cached else ff.renderer})")

    mats = scene.materials
    rho_m = np.array([m.reflectance for m in mats])
    emit_m = np.array([m.emittance for m in mats])
    visible = ~ff.hidden
    rho_e = rho_m[mesh.elem_material]
    emit_e = emit_m[mesh.elem_material]
    direct = np.zeros((mesh.n_elements, 3))
    sources = []
    direct_cached = []
    if scene.luminaires:
        from .lights import make_sources, scene_mirrors

        with timer.stage("direct_light"):
            sources = make_sources(scene, dim=dim)
            per_source, direct_cached = _direct_per_source(mesh, sources, ff.hidden, use_cache,
                                                           cache_folder, scene_mirrors(scene))
            for src, h in zip(sources, per_source):
                direct += h[:, None] * src.scale[None, :]
        say(f"direct light: {len(sources)} luminaires")
    with timer.stage("solve"):
        K = patch_matrix(ff.matrix, mesh.elem_patch, mesh.elem_area, visible, mesh.n_patches)
        w = mesh.elem_area * visible
        wsum = np.bincount(mesh.elem_patch, weights=w, minlength=mesh.n_patches)
        patch_visible = wsum > 0
        rho_p = rho_m[mesh.patch_material]
        emit_p = emit_m[mesh.patch_material]
        if spec is not None:
            from .specular import primed_system

            # mirrors' unknowns are B_d / (1 - s): see radiosity.specular
            rho_p, emit_p = primed_system(rho_p, emit_p, spec)
        # first shot: the luminaires' direct light, reflected, is each patch's source term
        first = np.stack([np.bincount(mesh.elem_patch, weights=w * direct[:, c], minlength=mesh.n_patches)
                          for c in range(3)], axis=1) / np.maximum(wsum, 1e-300)[:, None]
        emit_p = emit_p + rho_p * first
        result = solve_patches(K, rho_p, emit_p, mesh.patch_area * patch_visible,
                               tolerance=settings.tolerance, method=settings.method,
                               max_sweeps=settings.max_sweeps)
        H, B = gather_elements(ff.matrix, result.B, rho_e, emit_e, visible, direct=direct)
        rowsum = np.asarray(ff.matrix.sum(axis=1)).ravel()
        rho_kept = rho_e
        if spec is not None:
            from .specular import MIRROR, PANE, pane_fresnel

            # light a mirror or pane passes on is not absorbed there
            k = spec.kind[mesh.elem_patch]
            R0, T0 = pane_fresnel(1.0, spec.ior[mesh.elem_patch], spec.transmittance[mesh.elem_patch])
            passed = np.where(k == MIRROR, spec.specular[mesh.elem_patch], np.where(k == PANE, R0 + T0, 0.0))
            rho_kept = np.minimum(rho_e + passed[:, None], 1.0)
        balance = energy_balance(mesh.elem_area, emit_e, rho_kept, H, B, rowsum, visible, direct=direct)
        if sources:
            balance["luminaires_lm"] = float(sum(s.lumens * (s.scale @ LUMINOUS) for s in sources))
    say(f"solved: {result.iterations} sweeps, error bound {result.error_bound:.2e}")

    summary = {
        "tool": f"radiosity {__version__}",
        "scene": str(scene.path),
        "name": scene.name,
        "counts": {"surfaces": len(scene.surfaces), "patches": mesh.n_patches,
                   "elements": mesh.n_elements, "hidden_elements": int(ff.hidden.sum()),
                   "materials": len(mats)},
        "materials": [m.name for m in mats],
        "surfaces": [s.label for s in scene.surfaces],
        "settings": _plain(settings),
        "form_factors": {"backend": ff.backend, "renderer": ff.renderer, "cached": cached,
                         "cache_key": key, **{k: v for k, v in ff.stats.items() if k != "cached"}},
        "solver": {"method": result.method, "iterations": result.iterations,
                   "final_residual": result.residual, "error_estimate": result.error_bound,
                   "converged": result.converged, "tolerance": settings.tolerance},
        "energy": balance,
        "luminaires": [{"name": s.name, "lumens": s.lumens, "scale": s.scale.tolist(),
                        "direct_cached": c} for s, c in zip(sources, direct_cached)],
        "stages": {"ran": ["meshing", "form_factors"] + (["specular_transfer"] if spec is not None else [])
                   + (["direct_light"] if sources else []) + ["solve"],
                   "skipped": _skipped(scene)},
        "timings": timer.stages,
    }
    return Solution(vertices=mesh.vertices, elem_corners=mesh.elem_corners, radiosity=B,
                    irradiance=H, direct=direct, reflectance=rho_e, emittance=emit_e, area=mesh.elem_area,
                    normal=mesh.elem_normal, centroid=mesh.elem_centroid,
                    surface_id=mesh.elem_surface, material_id=mesh.elem_material,
                    patch_id=mesh.elem_patch, hidden=ff.hidden, summary=summary)


def _direct_per_source(mesh, sources, hidden, use_cache, cache_folder, mirrors=()):
    """Each luminaire's direct irradiance on the elements, (ne,) lux before dimming and colour,
    from the cache where the mesh and the luminaire's placement and photometry are unchanged."""
    import hashlib

    from .lights import element_direct

    digest = ff_cache.mesh_digest(mesh)
    if mirrors:
        digest += ":mirrors:" + hashlib.sha256(repr([(p.tolist(), s) for p, _, s in mirrors]).encode()).hexdigest()
    out, cached, missing = [None] * len(sources), [False] * len(sources), []
    for i, src in enumerate(sources):
        key = hashlib.sha256(f"direct-v1:{digest}:{src.identity}".encode()).hexdigest()
        arr = ff_cache.load_array(key, cache_folder) if use_cache else None
        if arr is not None and arr.shape == (mesh.n_elements,):
            out[i], cached[i] = arr, True
        else:
            missing.append((i, key))
    if missing:
        from raytrace.intersect import Intersector

        engine = Intersector(mesh.patch_triangles()[0])
        computed = element_direct(mesh, [sources[i] for i, _ in missing], engine, hidden,
                                  mirrors=mirrors)
        for (i, key), h in zip(missing, computed):
            out[i] = h
            if use_cache:
                ff_cache.store_array(key, h, cache_folder)
    return out, cached


def _skipped(scene) -> dict:
    skipped = {}
    if not scene.luminaires:
        skipped["direct_light"] = "no luminaires in the scene"
    if not any(m.is_specular for m in scene.materials):
        skipped["specular_transfer"] = "no specular or transmitting material in the scene"
    return skipped


def scene_digest(scene) -> str:
    """sha256 of the scene file and every file it references (meshes, photometry)."""
    import hashlib

    h = hashlib.sha256(scene.path.read_bytes())
    for lum in scene.luminaires:
        if lum.photometry is not None:
            h.update(lum.photometry.read_bytes())
    for f in scene.referenced_files:
        h.update(f.read_bytes())
    return h.hexdigest()


def write_solution(sol: Solution, out_dir, *, t_start: float | None = None) -> None:
    """OUT/solution.vtp, OUT/solution.npz, OUT/summary.json (the export timed in the summary)."""
    from pathlib import Path

    from .export import export

    out = Path(out_dir)
    t1 = time.perf_counter()
    export(sol, out / "solution.vtp")
    sol.summary["timings"]["export"] = time.perf_counter() - t1
    if t_start is not None:
        sol.summary["timings"]["total"] = time.perf_counter() - t_start
    sol.save(out)


def analyze_scene(scene, out_dir, settings: Settings | None = None, *, dim: dict | None = None,
                  workers=None, progress=False, log=None, reuse: bool = True, client=None) -> dict:
    """What `radiosity analyze` does: solve (or reuse OUT's solution of the same scene and
    settings), evaluate the sensor grids, write the solution, grids and report. Returns the report."""
    from pathlib import Path

    from .analysis import evaluate_grids, write_report

    t0 = time.perf_counter()
    out = Path(out_dir)
    settings = settings or scene_settings(scene)
    digest = scene_digest(scene)
    sol = None
    if reuse and not dim and (out / "solution.npz").is_file():
        try:
            old = Solution.load(out)
            same = (old.summary.get("scene_sha256") == digest
                    and old.summary.get("settings") == _plain(settings))
            sol = old if same else None
        except Exception:  # a stale or foreign folder: solve afresh
            sol = None
    reused = sol is not None
    if sol is None:
        sol = solve_scene(scene, settings, workers=workers, progress=progress, log=log, dim=dim,
                          client=client)
        sol.summary["scene_sha256"] = digest
        if dim:
            sol.summary["dimmed"] = dim
    t1 = time.perf_counter()
    grids = evaluate_grids(scene, sol, n_rays=settings.rays, dim=dim)
    sol.summary["timings"]["grids"] = time.perf_counter() - t1
    if not reused:
        write_solution(sol, out, t_start=t0)
    report = write_report(out, scene, sol, grids, extra={
        "solution_reused": reused, "dimmed": dim or {},
        "timings": {**sol.summary["timings"], "analyze_total": time.perf_counter() - t0}})
    return report


def _plain(settings: Settings) -> dict:
    return {k: getattr(settings, k) for k in settings.__dataclass_fields__}
