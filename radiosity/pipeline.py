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
from .solve import energy_balance, gather_elements, patch_matrix, solve_patches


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
                use_cache: bool = True, cache_folder=None, gl=None, log=None) -> Solution:
    """Solve ``scene``; returns a Solution whose summary holds counts, timings and convergence."""
    settings = settings or scene_settings(scene)
    if scene.luminaires:
        from .errors import InputError

        raise InputError(scene.path, "luminaires", "photometric and point luminaires need the "
                         "direct-light stage, which this version does not have yet; use an "
                         "emitting surface (a material with emittance)")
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
        key = ff_cache.cache_key(mesh, backend, settings)
        if use_cache:
            ff = ff_cache.load(key, cache_folder)
        cached = ff is not None
        if ff is None:
            ff = compute_form_factors(mesh, settings, backend=backend, workers=workers,
                                      progress=progress, gl=gl)
            if use_cache:
                ff_cache.store(key, ff, cache_folder)
    say(f"form factors: {ff.backend} ({'cached' if cached else ff.renderer})")

    mats = scene.materials
    rho_m = np.array([m.reflectance for m in mats])
    emit_m = np.array([m.emittance for m in mats])
    visible = ~ff.hidden
    with timer.stage("solve"):
        K = patch_matrix(ff.matrix, mesh.elem_patch, mesh.elem_area, visible, mesh.n_patches)
        patch_visible = np.bincount(mesh.elem_patch, weights=visible, minlength=mesh.n_patches) > 0
        rho_p = rho_m[mesh.patch_material]
        emit_p = emit_m[mesh.patch_material]
        result = solve_patches(K, rho_p, emit_p, mesh.patch_area * patch_visible,
                               tolerance=settings.tolerance, method=settings.method,
                               max_sweeps=settings.max_sweeps)
        rho_e = rho_m[mesh.elem_material]
        emit_e = emit_m[mesh.elem_material]
        H, B = gather_elements(ff.matrix, result.B, rho_e, emit_e, visible)
        rowsum = np.asarray(ff.matrix.sum(axis=1)).ravel()
        balance = energy_balance(mesh.elem_area, emit_e, rho_e, H, B, rowsum, visible)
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
        "settings": {k: getattr(settings, k) for k in settings.__dataclass_fields__},
        "form_factors": {"backend": ff.backend, "renderer": ff.renderer, "cached": cached,
                         "cache_key": key, **{k: v for k, v in ff.stats.items() if k != "cached"}},
        "solver": {"method": result.method, "iterations": result.iterations,
                   "final_residual": result.residual, "error_estimate": result.error_bound,
                   "converged": result.converged, "tolerance": settings.tolerance},
        "energy": balance,
        "stages": {"ran": ["meshing", "form_factors", "solve"],
                   "skipped": _skipped(scene)},
        "timings": timer.stages,
    }
    return Solution(vertices=mesh.vertices, elem_corners=mesh.elem_corners, radiosity=B,
                    irradiance=H, reflectance=rho_e, emittance=emit_e, area=mesh.elem_area,
                    normal=mesh.elem_normal, centroid=mesh.elem_centroid,
                    surface_id=mesh.elem_surface, material_id=mesh.elem_material,
                    patch_id=mesh.elem_patch, hidden=ff.hidden, summary=summary)


def _skipped(scene) -> dict:
    skipped = {}
    if not any(m.is_specular for m in scene.materials):
        skipped["specular_transfer"] = "no specular or transmitting material in the scene"
    else:
        skipped["specular_transfer"] = ("not in this version: specular and transmitted light is "
                                        "treated as absorbed; only the diffuse part is solved")
    return skipped
