"""Scene to solution: mesh, form factors (cached), solve, gather. What `radiosity solve` runs."""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from radiosity import __version__
from radiosity.formfactors import cache as ff_cache
from radiosity.formfactors import compute_form_factors
from radiosity.mesh.budget import check_budget
from radiosity.mesh.build import build_mesh
from radiosity.scene.settings import Settings, resolve_settings
from radiosity.results.solution import Solution
from radiosity.transport.caustic_stage import (caustic_flux_lm, caustics_writer, element_caustic_light,
                                              trace_caustic_beams)
from radiosity.transport.solve import energy_balance, gather_elements, patch_matrix, solve_patches
from raytrace.optics.colour import LUMINOUS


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
    from radiosity.scene.geometry import polygon_normal_area

    return polygon_normal_area(poly)[1]


def solve_scene(scene, settings: Settings | None = None, *, workers=None, progress=False,
                use_cache: bool = True, cache_folder=None, gl=None, log=None,
                dim: dict | None = None, client=None) -> Solution:
    """Solve ``scene``; returns a Solution whose summary holds counts, timings and convergence.

    dim : extra dimming per luminaire name (what-if runs reuse the cached form factors and the
    cached direct light of each luminaire, which scale linearly).
    client : a dask.distributed Client to split the form-factor rows (the first ones and the
    adaptive rounds' alike) over a cluster's workers.
    """
    settings = settings or scene_settings(scene)
    timer = Timer()
    say = log or (lambda msg: None)
    from radiosity.transport.hierarchy.memory import check_hierarchy_budget, choose_transport

    transport = choose_transport(scene, settings)
    hierarchical = transport == "hierarchical"
    # refuse a mesh out of memory's reach before any work, by what the chosen method stores
    if hierarchical:
        check_hierarchy_budget(scene, settings)
    else:
        check_budget(scene, settings)
    from radiosity.transport import illumination_maps as imaps
    from radiosity.transport.specular import has_specular

    # glass solids and faceted mirrors: the illumination maps carry the luminaires' light by way
    # of them, so the beams take them as plain occluders
    map_objects = imaps.map_objects(scene) if scene.luminaires and has_specular(scene.materials) else []
    trace, beam_info, beam_sources = trace_caustic_beams(scene, settings, dim, timer,
                                                    {o.surface for o in map_objects})
    sun_panes = not (trace is not None and beam_info.get("sun"))  # else the beams cast the sun through panes
    if trace is not None:
        say(f"caustic beams: {len(trace.beams)} beams, {len(trace.caustics)} caustic polygons")
    with timer.stage("meshing"):
        from radiosity.mesh.caustic_imprints import caustic_imprints

        mesh = build_mesh(scene, settings.max_patch_area, settings.max_element_area,
                          imprints=caustic_imprints(trace))
    say(f"meshed: {mesh.n_patches} patches, {mesh.n_elements} elements")

    ff = None
    with timer.stage("form_factors"):
        from radiosity.transport.specular import has_specular, specular_patches

        spec = specular_patches(scene.materials, mesh.patch_material) if has_specular(scene.materials) else None
        if hierarchical:  # no rows: the elements' own rays find the hidden ones and the closures
            from radiosity.transport.hierarchy.stage import leaf_rays

            backend, key, cached = "raycast", None, False
            ff = leaf_rays(mesh, settings, spec)
        else:
            backend = settings.backend
            if backend == "auto":
                from radiosity.formfactors import choose_backend, probe_renderer

                backend = choose_backend(probe_renderer()[0] if gl is None else gl)
            key = ff_cache.cache_key(mesh, backend, settings, spec)
            if use_cache:
                ff = ff_cache.load(key, cache_folder)
            cached = ff is not None
            if ff is None:
                ff = compute_form_factors(mesh, settings, backend=backend, workers=workers,
                                          progress=progress, gl=gl, client=client, specular=spec)
                if use_cache:
                    ff_cache.store(key, ff, cache_folder)
    say(f"form factors: {ff.backend} ({'cached' if cached else ff.renderer})"
        + (" for the hierarchy's hidden elements and closures" if hierarchical else ""))

    mats = scene.materials
    from raytrace.optics.bsdf import effective_reflectance  # glossy parts folded: the material rule

    rho_m = np.array([effective_reflectance(m.reflectance, m.specular, m.roughness, m.transmittance) for m in mats])
    emit_m = np.array([m.emittance for m in mats])
    direct = np.zeros((mesh.n_elements, 3))
    sources = []
    direct_cached = []
    maps = None
    if scene.luminaires:
        from radiosity.transport.luminaires import make_sources

        with timer.stage("direct_light"):
            sources = make_sources(scene, dim=dim)
            per_source, direct_cached = _direct_per_source(mesh, sources, ff.hidden, use_cache,
                                                           cache_folder, spec)
            for src, h in zip(sources, per_source):
                direct += h[:, None] * src.scale[None, :]
        say(f"direct light: {len(sources)} luminaires")
    # the light by way of mirrors and panes: the caustic polygons' exact element averages
    caustic = element_caustic_light(mesh, trace, beam_sources, ff.hidden, timer)
    direct = direct + caustic  # the first shot: straight and by way of specular surfaces
    if map_objects:
        with timer.stage("illumination_maps"):
            maps = imaps.first_shot(scene, mesh, sources, settings, map_objects)
            on_map = np.where(ff.hidden[:, None], 0.0, maps.irradiance)  # none under furniture
            direct += on_map  # first-shot light the solve reflects
            caustic = caustic + on_map
        say(f"illumination maps: {maps.record['rays']} rays, {maps.record['caustic_lm']:.1f} lm")
    emitters, emitter_info = _emitter_plan(scene, mesh, spec, settings)
    if hierarchical and emitter_info.get("method") == "form_factors":
        emitter_info["method"] = "links"  # the hierarchy's links carry the emitters' light
    emit_direct = emit_caustic = None
    if emitters:
        with timer.stage("emitter_light"):
            emit_direct, emit_caustic, emitter_info["cached"] = _emitter_direct_cached(
                mesh, emitters, ff.hidden, use_cache, cache_folder)
        say(f"emitter light: {len(emitters)} emitting polygons by shadow rays")
    daylight_info = None
    if scene.sky is not None or scene.sun is not None:
        from radiosity.daylight.stage import first_shot

        with timer.stage("daylight"):  # sky and sun (white): open gaps -> direct, panes -> caustic
            dl_open, dl_caustic, daylight_info = first_shot(scene, mesh, spec, ff.hidden, sun_panes=sun_panes)
            caustic = caustic + dl_caustic[:, None]
            direct = direct + (dl_open + dl_caustic)[:, None]
        say(f"daylight: {', '.join(daylight_info['ran']) or 'nothing above the horizon'}")
    with timer.stage("solve"):
        if hierarchical:
            from radiosity.transport.hierarchy import memory as hier_memory
            from radiosity.transport.hierarchy.stage import solve as solve_hierarchical

            result, H, B = solve_hierarchical(mesh, ff, direct, rho_m, emit_m, spec, settings, emit_direct,
                                              max_links=hier_memory.max_links(scene, settings), log=say)
        else:
            result, H, B = _solve_system(mesh, ff, direct, rho_m, emit_m, spec, settings, emit_direct)
    refinement = None
    hanging = np.zeros((0, 3), dtype=np.int64)
    if settings.subdivision_threshold > 0 and not hierarchical:
        from radiosity.transport.refinement import Refinement

        with timer.stage("adaptive"):
            state = Refinement(mesh=mesh, ff=ff, direct=direct, emit_direct=emit_direct,
                               result=result, H=H, B=B)
            refinement = state.run(settings, _RefinementPasses(
                scene, settings, spec, sources, emitters, backend, workers, gl, rho_m, emit_m, client,
                trace, maps=maps, beam_sources=beam_sources, sun_panes=sun_panes), say)
            mesh, ff, direct, result, H, B = state.mesh, state.ff, state.direct, state.result, state.H, state.B
            hanging = state.hanging
            caustic = element_caustic_light(mesh, trace, beam_sources, ff.hidden, timer)
            if maps is not None:  # the refined elements' means of the same maps
                caustic = caustic + np.where(ff.hidden[:, None], 0.0, maps.maps.element_irradiance(mesh))
            if daylight_info is not None:  # the daylight's pane part on the refined mesh
                from radiosity.daylight.stage import first_shot

                caustic = caustic + first_shot(scene, mesh, spec, ff.hidden, sun_panes=sun_panes)[1][:, None]
            if emit_caustic is not None and refinement["elements_after"] != refinement["elements_before"]:
                # the emitters' light by way of mirrors and panes on the refined elements
                emit_caustic = _emitter_direct_cached(mesh, emitters, ff.hidden, use_cache, cache_folder)[1]
    visible = ~ff.hidden
    rho_e = rho_m[mesh.elem_material]
    emit_e = emit_m[mesh.elem_material]
    # what each element's form factors sum to: its row, or the closure its links were scaled to
    rowsum = ff.closure if hierarchical else np.asarray(ff.matrix.sum(axis=1)).ravel()
    rho_kept = rho_e
    if spec is not None:
        from radiosity.transport.specular import MIRROR, PANE
        from raytrace.optics.fresnel import slab

        # light a mirror or pane passes on is not absorbed there
        k = spec.kind[mesh.elem_patch]
        R0, T0 = slab(1.0, spec.ior[mesh.elem_patch], spec.transmittance[mesh.elem_patch])
        passed = np.where(k == MIRROR, spec.specular[mesh.elem_patch], np.where(k == PANE, R0 + T0, 0.0))
        rho_kept = np.minimum(rho_e + passed[:, None], 1.0)
    balance = energy_balance(mesh.elem_area, emit_e, rho_kept, H, B, rowsum, visible, direct=direct)
    direct = np.clip(direct - caustic, 0.0, None)  # Solution.direct: straight from the luminaires
    if emit_caustic is not None:  # the emitters by way of mirrors and panes (in emit_direct, not direct)
        caustic = caustic + emit_caustic
        emitter_info["caustic_lm"] = float((emit_caustic @ LUMINOUS * mesh.elem_area * ~ff.hidden).sum())
    if trace is not None:
        beam_info["flux_lm"] = caustic_flux_lm(trace, beam_sources)
    if sources:
        balance["luminaires_lm"] = float(sum(s.flux() @ LUMINOUS for s in sources))  # emitters' lm
    say(f"solved: {result.iterations} sweeps, error bound {result.error_bound:.2e}")

    summary = {
        "tool": f"radiosity {__version__}",
        "scene": str(scene.path.resolve()),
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
        "transport": (result.record if hierarchical else
                      _matrix_record(ff, mesh, result, refinement)),
        "energy": balance,
        "adaptive": refinement,
        "emitters": emitter_info,
        "luminaires": [{"name": s.name, "lumens": s.lumens, "scale": s.scale.tolist(),
                        "direct_cached": c} for s, c in zip(sources, direct_cached)],
        "caustic_beams": beam_info,
        "stages": {"ran": ["meshing", "form_factors"] + (["specular_transfer"] if spec is not None else [])
                   + (["wallace_passes"] if "mirror_passes" in ff.stats else [])
                   + (["direct_light"] if sources else [])
                   + (["caustic_beams"] if trace is not None else [])
                   + (["illumination_maps"] if maps is not None else [])
                   + (["emitter_light"] if emitters else [])
                   + (daylight_info["ran"] if daylight_info else []) + ["solve"]
                   + (["adaptive"] if refinement is not None else []),
                   "skipped": {**_skipped(scene, emitter_info, beam_info),
                               **({"adaptive": "the hierarchy refines its links, not the mesh"}
                                  if hierarchical and settings.subdivision_threshold > 0 else {}),
                               **(daylight_info["skipped"] if daylight_info else
                                  {"sky_light": "no [sky] in the scene", "sun_light": "no [sun] in the scene"}),
                               **({} if maps is not None else {"illumination_maps": imaps.skip_reason(scene)})}},
        "timings": timer.stages,
    }
    if maps is not None:
        summary["illumination_maps"] = maps.record
    if daylight_info is not None:
        summary["daylight"] = {k: v for k, v in daylight_info.items() if k not in ("ran", "skipped")}
    sol = Solution(vertices=mesh.vertices, elem_corners=mesh.elem_corners, radiosity=B,
                   irradiance=H, direct=direct, reflectance=rho_e, emittance=emit_e, area=mesh.elem_area,
                   normal=mesh.elem_normal, centroid=mesh.elem_centroid,
                   surface_id=mesh.elem_surface, material_id=mesh.elem_material,
                   patch_id=mesh.elem_patch, hidden=ff.hidden, hanging=hanging, summary=summary,
                   caustic=caustic @ LUMINOUS, maps=maps.maps if maps is not None else None)
    if trace is not None:
        sol.outputs["caustics.vtp"] = caustics_writer(trace, beam_sources)
    return sol


def _matrix_record(ff, mesh, result, refinement) -> dict:
    """summary.json "transport" of the matrix path: its stored form factors as the links."""
    F = ff.matrix
    nnz = int(F.nnz)
    return {"method": "matrix", "links": nnz, "links_per_element": nnz / max(mesh.n_elements, 1),
            "bytes": int(F.data.nbytes + F.indices.nbytes + F.indptr.nbytes),
            "rounds": 1 + (len(refinement.get("rounds", [])) if refinement else 0),
            "error_estimate": float(result.error_bound)}


def _direct_per_source(mesh, sources, hidden, use_cache, cache_folder, spec=None):
    """Each luminaire's direct irradiance on the elements, (ne,) lux before dimming and colour,
    from the cache where the mesh and the luminaire's placement and photometry are unchanged.
    Straight light only (a pane shadows like any surface): what reaches a surface by way of
    mirrors and panes is the beam tracer's (radiosity.transport.beams)."""
    import hashlib

    from radiosity.transport.luminaires import element_direct
    from radiosity.transport.specular import PANE

    digest = ff_cache.mesh_digest(mesh) + ":straight"
    out, cached, missing = [None] * len(sources), [False] * len(sources), []
    for i, src in enumerate(sources):
        key = hashlib.sha256(f"direct-v{ff_cache.CACHE_VERSION}:{digest}:{src.identity}".encode()).hexdigest()
        arr = ff_cache.load_array(key, cache_folder) if use_cache else None
        if arr is not None and arr.shape == (mesh.n_elements,):
            out[i], cached[i] = arr, True
        else:
            missing.append((i, key))
    if missing:
        from raytrace.intersect import Intersector

        triangles, tri_patch = mesh.patch_triangles()
        engine = Intersector(triangles)
        skip = spec.kind[mesh.elem_patch] == PANE if spec is not None else None
        computed = element_direct(mesh, [sources[i] for i, _ in missing], engine, hidden, skip=skip)
        for (i, key), h in zip(missing, computed):
            out[i] = h
            if use_cache:
                ff_cache.store_array(key, h, cache_folder)
    return out, cached


def _emitter_plan(scene, mesh, spec, settings):
    """Whether the emitters' light is cast by shadow rays (radiosity.transport.emitting_surfaces),
    by way of planar mirrors and panes too (image emitters, to ``specular_depth``): returns
    (an `EmitterSet` or [], the summary's "emitters" record)."""
    from radiosity.formfactors.mirrors import MAX_PLANAR_MIRRORS
    from radiosity.transport import emitting_surfaces as em
    from radiosity.transport.specular import MIRROR, PANE

    if not any(np.any(np.asarray(m.emittance) > 0) for m in scene.materials):
        return [], {"method": "none", "reason": "no emitting surfaces"}
    if spec is not None:
        planes = {k: len(np.unique(mesh.patch_polygon[spec.kind == k])) for k in (MIRROR, PANE)}
        if planes[MIRROR] + planes[PANE] > MAX_PLANAR_MIRRORS:
            return [], {"method": "form_factors",
                        "reason": f"{planes[MIRROR]} mirror and {planes[PANE]} pane polygons is over "
                                  f"{MAX_PLANAR_MIRRORS} (a curved mirror's facets): the extended form "
                                  f"factors carry the emitters' light by way of them"}
    polygons = em.emitting_polygons(scene)
    if not em.all_small(polygons, float(mesh.elem_area.sum())):
        return [], {"method": "form_factors", "polygons": len(polygons),
                          "reason": f"an emitting polygon covers more than "
                                    f"{100 * em.SMALL_EMITTER_FRACTION:g} % of the scene's area: "
                                    f"the hemicube resolves it"}
    emitters = em.emitter_set(scene, polygons, settings.specular_depth, settings.specular_threshold, spec)
    if emitters is None:
        from radiosity.transport.image_emitters import MAX_IMAGE_CHAINS

        return [], {"method": "form_factors", "polygons": len(polygons),
                    "reason": f"more than {MAX_IMAGE_CHAINS} image chains through the mirrors and panes "
                              f"to specular_depth {settings.specular_depth}: the extended form factors "
                              f"carry the emitters' light by way of them"}
    rays = em.ray_count(mesh, emitters)
    if rays > em.RAY_BUDGET:
        return [], {"method": "form_factors", "polygons": len(polygons),
                          "reason": f"{rays} shadow rays is over the budget of {em.RAY_BUDGET}"}
    return emitters, {"method": "shadow_rays", "polygons": len(polygons), "rays": rays,
                      "points_per_element": em.POINTS_PER_SIDE ** 2,
                      "samples_per_polygon": em.VISIBILITY_SAMPLES,
                      "reflectors": len(emitters.reflectors), "image_chains": len(emitters.chains),
                      "through_panes": emitters.panes}


def _emitter_direct_cached(mesh, emitters, hidden, use_cache, cache_folder):
    """(total (ne, 3) lux, caustic (ne, 3) lux, cached) from
    `radiosity.transport.emitting_surfaces.emitter_light`, cached by mesh, emitters and optics."""
    import hashlib

    from radiosity import tolerances
    from radiosity.transport import emitting_surfaces as em

    h = hashlib.sha256(f"emitters-v{ff_cache.CACHE_VERSION}:{ff_cache.mesh_digest(mesh)}:{em.POINTS_PER_SIDE}:"
                       f"{em.VISIBILITY_SAMPLES}".encode())
    h.update(np.ascontiguousarray(hidden).tobytes())
    for e in emitters:
        for a in (e.outline, e.emittance, e.points):
            h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    spec = getattr(emitters, "spec", None)
    if spec is not None:
        h.update(repr([(c.emitter, c.path) for c in emitters.chains]).encode())
        h.update(repr([(r.outline.tolist(), r.normal.tolist(), r.specular, r.ior, r.transmittance)
                       for r in emitters.reflectors]).encode())
        h.update(np.concatenate([spec.kind, spec.ior, spec.transmittance, spec.specular]).tobytes())
    key = h.hexdigest()
    if use_cache:
        arr = ff_cache.load_array(key, cache_folder)
        if arr is not None and arr.shape == (mesh.n_elements, 6):
            return arr[:, :3], arr[:, 3:], True
    from raytrace.intersect import Intersector

    triangles, tri_patch = mesh.patch_triangles()
    engine = Intersector(triangles)
    visibility, skip = None, None
    if getattr(emitters, "panes", False):
        from functools import partial

        from radiosity.transport.specular import PANE, transmission

        visibility = partial(transmission, engine, tri_patch, mesh.patch_normal, spec,
                             offset=tolerances.SURFACE_OFFSET * mesh.diagonal)
        skip = spec.kind[mesh.elem_patch] == PANE
    total, caustic = em.emitter_light(mesh, emitters, engine, hidden, visibility=visibility, skip=skip)
    if use_cache:
        ff_cache.store_array(key, np.concatenate([total, caustic], axis=1), cache_folder)
    return total, caustic, False


def _solve_system(mesh, ff, direct, rho_m, emit_m, spec, settings, emit_direct=None):
    """Patch system from the element rows, solved; returns (SolveResult, H (ne, 3), B (ne, 3)).

    With ``emit_direct`` (ne, 3) lux, the emitters' direct light computed by shadow rays, the
    system is solved for the reflected radiosity B - E (the form factors carry no emitted
    light) and B = E + rho H with H = F (B - E) + direct + emit_direct.
    """
    if emit_direct is not None:
        zero = np.zeros_like(emit_m)
        result, H, _ = _solve_system(mesh, ff, direct + emit_direct, rho_m, zero, spec, settings)
        return result, H, emit_m[mesh.elem_material] + rho_m[mesh.elem_material] * H
    visible = ~ff.hidden
    K = patch_matrix(ff.matrix, mesh.elem_patch, mesh.elem_area, visible, mesh.n_patches)
    w = mesh.elem_area * visible
    wsum = np.bincount(mesh.elem_patch, weights=w, minlength=mesh.n_patches)
    rho_p = rho_m[mesh.patch_material]
    emit_p = emit_m[mesh.patch_material]
    if spec is not None:
        from radiosity.transport.specular import primed_system

        # mirrors' unknowns are B_d / (1 - s): see radiosity.transport.specular
        rho_p, emit_p = primed_system(rho_p, emit_p, spec)
    # first shot: the luminaires' direct light, reflected, is each patch's source term
    first = np.stack([np.bincount(mesh.elem_patch, weights=w * direct[:, c], minlength=mesh.n_patches)
                      for c in range(3)], axis=1) / np.maximum(wsum, 1e-300)[:, None]
    emit_p = emit_p + rho_p * first
    result = solve_patches(K, rho_p, emit_p, mesh.patch_area * (wsum > 0),
                           tolerance=settings.tolerance, method=settings.method,
                           max_sweeps=settings.max_sweeps)
    H, B = gather_elements(ff.matrix, result.B, rho_m[mesh.elem_material],
                           emit_m[mesh.elem_material], visible, direct=direct)
    return result, H, B


@dataclass
class _RefinementPasses:
    """The pipeline's stages as `radiosity.transport.refinement.Refinement` calls them for the
    new elements of a round: rows, direct light (uncached: the mesh is new), the solve."""

    scene: object
    settings: Settings
    spec: object
    sources: list
    emitters: list
    backend: str
    workers: object
    gl: object
    rho_m: np.ndarray
    emit_m: np.ndarray
    client: object = None  # a dask client: the new rows run on its cluster, as the first rows did
    trace: object = None   # the caustic beams (radiosity.transport.beams.BeamTrace), or None
    maps: object = None  # the illumination maps' MapsResult (their light on the new elements)
    beam_sources: list = None  # the beams' sources (the luminaires, then the sun)
    sun_panes: bool = True  # False: the beams cast the sun through panes, the daylight does not

    def form_factors(self, sub):
        return compute_form_factors(sub, self.settings, backend=self.backend, workers=self.workers,
                                    gl=self.gl, specular=self.spec, client=self.client)

    def direct(self, sub, hidden):
        """Straight and caustic light on the new elements (the solve's first shot)."""
        out = np.zeros((sub.n_elements, 3))
        if self.scene.sky is not None or self.scene.sun is not None:
            from radiosity.daylight.stage import refined

            out += refined(sub, self.scene, self.spec, hidden, sun_panes=self.sun_panes)
        if self.sources:
            per, _ = _direct_per_source(sub, self.sources, hidden, False, None, self.spec)
            for src, h in zip(self.sources, per):
                out += h[:, None] * src.scale[None, :]
        if self.maps is not None:
            out += np.where(hidden[:, None], 0.0, self.maps.maps.element_irradiance(sub))
        return out + element_caustic_light(sub, self.trace, self.beam_sources or self.sources, hidden, Timer())

    def emitter_direct(self, sub, hidden):
        return _emitter_direct_cached(sub, self.emitters, hidden, False, None)[0]

    def solve(self, mesh, ff, direct, emit_direct):
        return _solve_system(mesh, ff, direct, self.rho_m, self.emit_m, self.spec, self.settings,
                             emit_direct)


def _skipped(scene, emitter_info=None, beam_info=None) -> dict:
    skipped = {}
    if beam_info is not None and beam_info.get("method") == "none":
        skipped["caustic_beams"] = beam_info["reason"]
    if emitter_info is not None and emitter_info.get("method") != "shadow_rays":
        skipped["emitter_light"] = emitter_info.get("reason", "")
    if not scene.luminaires:
        skipped["direct_light"] = "no luminaires in the scene"
    from radiosity.transport.specular import has_specular

    if getattr(scene, "medium", None) is not None:
        sun = ", the sun's shafts included" if getattr(scene, "sun", None) is not None else ""
        skipped["medium"] = ("the radiosity solve does not model the participating medium: the render "
                             f"models it (transmittance, single and multiple scattering{sun})")
    if not has_specular(scene.materials):
        skipped["specular_transfer"] = ("no mirror or pane in the scene (a glossy part rougher than "
                                        "the material rule's threshold is folded into the diffuse)")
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
    """OUT/solution.vtp, OUT/solution.npz, OUT/summary.json, replaced as one set stamped with one
    run id (`Solution.save`); the export is timed in the summary (written last)."""
    from pathlib import Path

    from radiosity.results.export import file_writer

    also = {}
    if sol.maps is not None:  # the illumination maps at texel resolution, for display
        from radiosity.results.map_display import vtp_writer
        from radiosity.transport.illumination_maps import maps_writer

        also["illumination_maps.npz"] = maps_writer(sol.maps)
        also["illumination_maps.vtp"] = vtp_writer(sol.maps)  # the fine point array (ParaView)

    def write_vtp(tmp, run_id):
        t1 = time.perf_counter()
        file_writer(sol, ".vtp", run_id)(tmp)
        sol.summary["timings"]["export"] = time.perf_counter() - t1
        if t_start is not None:
            sol.summary["timings"]["total"] = time.perf_counter() - t_start

    sol.save(out_dir, also={**also, "solution.vtp": write_vtp, **sol.outputs})
    stale = Path(out_dir) / "caustics.vtp"
    if "caustics.vtp" not in sol.outputs and stale.is_file():
        stale.unlink()  # an earlier run's caustic polygons are not this solution's


def analyze_scene(scene, out_dir, settings: Settings | None = None, *, dim: dict | None = None,
                  workers=None, progress=False, log=None, reuse: bool = True, client=None,
                  use_cache: bool = True) -> dict:
    """What `radiosity analyze` does: solve (or reuse OUT's solution of the same scene and
    settings), evaluate the sensor grids, write the solution, grids and report. Returns the report.
    use_cache False (``--no-cache``): solve afresh, neither reading nor writing the caches."""
    from pathlib import Path

    from radiosity.results.grids import evaluate_grids, write_report

    t0 = time.perf_counter()
    out = Path(out_dir)
    settings = settings or scene_settings(scene)
    digest = scene_digest(scene)
    sol = None
    if reuse and use_cache and not dim and (out / "solution.npz").is_file():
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
                          client=client, use_cache=use_cache)
        sol.summary["scene_sha256"] = digest
        if dim:
            sol.summary["dimmed"] = dim
    t1 = time.perf_counter()
    grids = evaluate_grids(scene, sol, n_rays=settings.rays, dim=dim, settings=settings)
    sol.summary["timings"]["grids"] = time.perf_counter() - t1
    views = {}
    if scene.views:  # report.json views.NAME: UGR, E_v, DGP with a sky (radiosity.results.glare)
        from radiosity.results.glare import views_report

        t1 = time.perf_counter()
        views = views_report(scene, sol, settings, dim=dim)
        sol.summary["timings"]["views"] = time.perf_counter() - t1
    if not reused:
        write_solution(sol, out, t_start=t0)
    report = write_report(out, scene, sol, grids, extra={
        "solution_reused": reused, "dimmed": dim or {}, "views": views,
        "timings": {**sol.summary["timings"], "analyze_total": time.perf_counter() - t0}})
    return report


def _plain(settings: Settings) -> dict:
    return {k: getattr(settings, k) for k in settings.__dataclass_fields__}
