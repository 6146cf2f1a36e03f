"""The first shot: the light that reaches the elements from its sources before any diffuse
reflection, which the solve (`radiosity.transport.system.solve`) then reflects.

Two steps, so that the caustic beams (traced before meshing, their polygons imprinted on the
mesh) and everything cast on the elements share one plan:

1. `plan_light` (before meshing): the luminaires' sources, the illumination maps' objects
   (glass solids, faceted mirrors: the beams take them as occluders), the caustic beams
   (`radiosity.transport.caustic_stage`) and the daylight, handed in as data by the caller
   (`radiosity.transport.sky.Daylight`; the sun as a beam source).
2. `cast` (on the mesh): in this order, each a stage of summary.json's timings,
   - "direct_light": each luminaire's straight light (`luminaire_direct`, cached per luminaire);
   - "caustic_beams": the caustic polygons' exact element averages;
   - "illumination_maps": the maps' light (`radiosity.transport.illumination_maps`);
   - "emitter_light": the emitting surfaces by shadow rays, by way of planar mirrors and panes
     too (`emitter_plan`, `emitter_direct`; cached);
   - "daylight": the sky and the sun through open gaps and panes (`radiosity.transport.sky`).
   It returns a `FirstShot`. `RoundPasses` casts the same light on a refinement round's new
   elements (`radiosity.transport.refinement`).

Arrays: (ne, 3) float64 lux per element, RGB.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from radiosity.formfactors import cache as ff_cache
from raytrace.optics.colour import LUMINOUS


@dataclass
class LightPlan:
    """What the first shot casts, decided before meshing.

    sources : the luminaires' `radiosity.transport.luminaires.Source`s (dimmed), or []
    map_objects : the illumination maps' objects (`illumination_maps.MapObject`), or []
    trace : the caustic beams (`radiosity.transport.beams.BeamTrace`) or None
    beam_sources : the beams' sources (the luminaires', then the sun's where it is above the
        horizon); beams : the summary's "caustic_beams" record
    daylight : `radiosity.transport.sky.Daylight` or None
    sun_panes : False where the beams cast the sun through panes (the daylight then does not)
    """

    sources: list
    map_objects: list
    trace: object
    beam_sources: list
    beams: dict
    daylight: object = None
    sun_panes: bool = True


def plan_light(scene, settings, *, dim=None, daylight=None, sun=None, timer) -> LightPlan:
    """The `LightPlan` of a scene (module doc); ``sun``: the daylight's sun as a beam source
    (`radiosity.transport.beams.DirectionalSource`) or None."""
    from radiosity.scene.materials import has_specular
    from radiosity.transport import illumination_maps as imaps
    from radiosity.transport.caustic_stage import trace_caustic_beams

    # glass solids and faceted mirrors: the illumination maps carry the luminaires' light by way
    # of them, so the beams take them as plain occluders
    objects = imaps.map_objects(scene) if scene.luminaires and has_specular(scene.materials) else []
    trace, beams, beam_sources = trace_caustic_beams(scene, settings, dim, timer, {o.surface for o in objects},
                                                     sun=sun)
    return LightPlan(sources=[], map_objects=objects, trace=trace, beam_sources=beam_sources, beams=beams,
                     daylight=daylight, sun_panes=not (trace is not None and beams.get("sun")))


@dataclass
class FirstShot:
    """The first shot on the elements of a mesh.

    direct : (ne, 3) lux, everything the solve reflects (the luminaires straight, the caustic
        polygons, the maps, the daylight; not the emitting surfaces' shadow rays)
    caustic : (ne, 3) lux, the part of ``direct`` by way of specular surfaces only (the beams,
        the maps, the daylight through panes)
    emit_direct : (ne, 3) lux, the emitting surfaces' light by shadow rays (by way of mirrors
        and panes included), or None where the form factors carry it; emit_caustic the part by
        way of mirrors and panes
    daylight : (ne, 3) lux, the daylight's part of ``direct`` (the sky and the sun through gaps
        and panes, the sun's beams), or None without a [sky] or [sun]
    parts : the parts the spectral solve weighs by their own spectra ("straight": per
        luminaire (ne,) lux before its scale, "beams": per beam source, "maps" (ne, 3),
        "daylight" (ne,))
    emitters : the `EmitterSet` cast by shadow rays, or []; maps : the maps' `MapsResult` or
        None; openings : the `radiosity.transport.sky.Openings` the daylight was cast through
    records : the summary's parts: "luminaires_cached" (per luminaire), "emitters", "daylight",
        "specular" (mirrors or panes cast), "other_light" (luminaires or emitting surfaces)
    """

    direct: np.ndarray
    caustic: np.ndarray
    emit_direct: np.ndarray | None = None
    emit_caustic: np.ndarray | None = None
    daylight: np.ndarray | None = None
    parts: dict = field(default_factory=dict)
    emitters: object = ()
    maps: object = None
    openings: object = None
    records: dict = field(default_factory=dict)

    def daylight_only(self):
        """The daylight's own right-hand side (a `radiosity.transport.system.Shot`) where the
        scene has daylight and other light too (luminaires, emitting surfaces), else None: the
        daylight factors' reflected part is solved from it (the solve is linear)."""
        from radiosity.transport.system import Shot

        if self.daylight is None or not self.records.get("other_light"):
            return None
        return Shot(direct=self.daylight)


def needs_daylight_solve(scene) -> bool:
    """Whether a scene's daylight factors need the daylight's own solve: it has a [sky] or a
    [sun] and other light too (luminaires or emitting surfaces)."""
    daylight = scene.sky is not None or scene.sun is not None
    return daylight and (bool(scene.luminaires) or any(np.any(np.asarray(m.emittance) > 0) for m in scene.materials))


def cast(scene, mesh, hidden, spec, settings, plan: LightPlan, *, dim=None, use_cache: bool = True,
         cache_folder=None, timer, say=lambda msg: None, envelope=None) -> FirstShot:
    """The `FirstShot` on ``mesh``'s elements (module doc). hidden : (ne,) bool; spec : the
    specular table per patch, or None; envelope : the scene's `radiosity.mesh.envelope.Envelope`
    (the daylight's openings) where the caller has it."""
    from radiosity.transport import illumination_maps as imaps
    from radiosity.transport.caustic_stage import element_caustic_light

    direct = np.zeros((mesh.n_elements, 3))
    parts, records = {}, {}
    sources, cached = [], []
    if scene.luminaires:
        from radiosity.transport.luminaires import make_sources

        with timer.stage("direct_light"):
            sources = make_sources(scene, dim=dim)
            per_source, cached = luminaire_direct(mesh, sources, hidden, spec=spec, use_cache=use_cache,
                                                  cache_folder=cache_folder)
            parts["straight"] = per_source  # each luminaire's, for the spectral solve
            for src, h in zip(sources, per_source):
                direct += h[:, None] * src.scale[None, :]
        say(f"direct light: {len(sources)} luminaires")
    plan.sources = sources
    records["luminaires_cached"] = cached
    # the light by way of mirrors and panes: the caustic polygons' exact element averages
    caustic = element_caustic_light(mesh, plan.trace, plan.beam_sources, hidden, timer, parts)
    direct = direct + caustic  # the first shot: straight and by way of specular surfaces
    maps = None
    if plan.map_objects:
        with timer.stage("illumination_maps"):
            maps = imaps.first_shot(scene, mesh, sources, settings, plan.map_objects)
            on_map = np.where(hidden[:, None], 0.0, maps.irradiance)  # none under furniture
            direct += on_map  # first-shot light the solve reflects
            parts["maps"] = on_map
            caustic = caustic + on_map
        say(f"illumination maps: {maps.record['rays']} rays, {maps.record['caustic_lm']:.1f} lm")
    emitters, records["emitters"] = emitter_plan(scene, mesh, spec, settings)
    emit_direct = emit_caustic = None
    if emitters:
        with timer.stage("emitter_light"):
            emit_direct, emit_caustic, records["emitters"]["cached"] = emitter_direct(
                mesh, emitters, hidden, use_cache=use_cache, cache_folder=cache_folder)
        say(f"emitter light: {len(emitters)} emitting polygons by shadow rays")
    daylight = openings = None
    if plan.daylight is not None:
        from radiosity.transport.sky import element_first_shot, mesh_openings

        with timer.stage("daylight"):  # sky and sun (white): open gaps -> direct, panes -> caustic
            dl_open, dl_caustic, openings, info = element_first_shot(
                scene, mesh, plan.daylight, spec, hidden, openings=mesh_openings(mesh, spec, scene, envelope),
                sun_panes=plan.sun_panes)
            caustic = caustic + dl_caustic[:, None]
            direct = direct + (dl_open + dl_caustic)[:, None]
            parts["daylight"] = dl_open + dl_caustic
            daylight = _sun_beams(plan, parts.get("beams"), mesh.n_elements) + (dl_open + dl_caustic)[:, None]
        records["daylight"] = info
        say(f"daylight: {', '.join(info['ran']) or 'nothing above the horizon'}")
    records["specular"] = spec is not None
    records["other_light"] = needs_daylight_solve(scene)
    return FirstShot(direct=direct, caustic=caustic, emit_direct=emit_direct, emit_caustic=emit_caustic,
                     daylight=daylight, parts=parts, emitters=emitters, maps=maps, openings=openings,
                     records=records)


def _sun_beams(plan: LightPlan, beams, n_elements: int) -> np.ndarray:
    """(ne, 3) lux of the sun's caustic polygons (through panes, by way of mirrors), zeros where
    the beams have no sun; ``beams`` the per-source white averages."""
    if beams is None or len(plan.beam_sources) <= len(plan.sources):
        return np.zeros((n_elements, 3))
    sun = plan.beam_sources[len(plan.sources)]
    return np.asarray(beams[len(plan.sources)])[:, None] * sun.scale[None, :]


def on_final_mesh(shot: FirstShot, state, scene, spec, plan: LightPlan, *, use_cache: bool = True,
                  cache_folder=None, timer) -> FirstShot:
    """The first shot after the adaptive rounds (``state``: the
    `radiosity.transport.refinement.Refinement` that carried ``direct``, ``emit_direct`` and
    ``daylight`` to its final mesh), its caustic part computed on the final elements: the
    caustic polygons', the maps' and the daylight's pane part (the daylight's with seed 0, as
    `cast`), the emitters' through mirrors and panes again where the elements changed."""
    from radiosity.transport.caustic_stage import element_caustic_light

    mesh, hidden, refined = state.mesh, state.ff.hidden, state.changed
    caustic = element_caustic_light(mesh, plan.trace, plan.beam_sources, hidden, timer)
    if shot.maps is not None:  # the refined elements' means of the same maps
        caustic = caustic + np.where(hidden[:, None], 0.0, shot.maps.maps.element_irradiance(mesh))
    if plan.daylight is not None:  # the daylight's pane part on the refined mesh
        from radiosity.transport.sky import element_first_shot

        caustic = caustic + element_first_shot(scene, mesh, plan.daylight, spec, hidden, openings=shot.openings,
                                               sun_panes=plan.sun_panes)[1][:, None]
    emit_caustic = shot.emit_caustic
    if emit_caustic is not None and refined:
        # the emitters' light by way of mirrors and panes on the refined elements
        emit_caustic = emitter_direct(mesh, shot.emitters, hidden, use_cache=use_cache, cache_folder=cache_folder)[1]
    return FirstShot(direct=state.direct, caustic=caustic, emit_direct=state.emit_direct, emit_caustic=emit_caustic,
                     daylight=state.daylight, parts=shot.parts if not refined else {}, emitters=shot.emitters,
                     maps=shot.maps,
                     openings=shot.openings, records=shot.records)


def solution_parts(shot: FirstShot, mesh, hidden, plan: LightPlan) -> tuple[np.ndarray, np.ndarray, dict]:
    """What solution.npz keeps of the first shot: (direct (ne, 3) lux straight from the
    luminaires and the daylight through gaps, caustic (ne,) lux: Y of every part by way of
    specular surfaces, the emitters' included), and the summary's flux figures: "emitter_caustic_lm",
    "beams_flux_lm", "luminaires_lm" (those that apply)."""
    from radiosity.transport.caustic_stage import caustic_flux_lm

    direct = np.clip(shot.direct - shot.caustic, 0.0, None)  # Solution.direct: straight from the sources
    caustic = shot.caustic
    flux = {}
    if shot.emit_caustic is not None:  # the emitters by way of mirrors and panes (in emit_direct, not direct)
        caustic = caustic + shot.emit_caustic
        flux["emitter_caustic_lm"] = float((shot.emit_caustic @ LUMINOUS * mesh.elem_area * ~hidden).sum())
    if plan.trace is not None:
        flux["beams_flux_lm"] = caustic_flux_lm(plan.trace, plan.beam_sources)
    if plan.sources:
        flux["luminaires_lm"] = float(sum(s.flux() @ LUMINOUS for s in plan.sources))  # emitters' lm
    return direct, caustic @ LUMINOUS, flux


# ---------------------------------------------------------------------------------------------
# the parts


def luminaire_direct(mesh, sources, hidden, *, spec=None, use_cache: bool = True, cache_folder=None):
    """Each luminaire's direct irradiance on the elements, (ne,) lux before dimming and colour,
    from the cache where the mesh and the luminaire's placement and photometry are unchanged
    (`radiosity.formfactors.cache.direct_key`). Straight light only (a pane shadows like any
    surface): what reaches a surface by way of mirrors and panes is the beam tracer's
    (radiosity.transport.beams). Returns (list of (ne,) arrays, list of bool: from the cache)."""
    from radiosity.scene.materials import PANE
    from radiosity.transport.luminaires import element_direct

    out, cached, missing = [None] * len(sources), [False] * len(sources), []
    for i, src in enumerate(sources):
        key = ff_cache.direct_key(mesh, src.identity)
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


def emitter_plan(scene, mesh, spec, settings):
    """Whether the emitters' light is cast by shadow rays (radiosity.transport.emitting_surfaces),
    by way of planar mirrors and panes too (image emitters, to ``specular_depth``): returns
    (an `EmitterSet` or [], the summary's "emitters" record)."""
    from radiosity.formfactors.mirrors import MAX_PLANAR_MIRRORS
    from radiosity.scene.materials import MIRROR, PANE
    from radiosity.transport import emitting_surfaces as em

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


def emitter_direct(mesh, emitters, hidden, *, use_cache: bool = True, cache_folder=None):
    """(total (ne, 3) lux, caustic (ne, 3) lux, cached) from
    `radiosity.transport.emitting_surfaces.emitter_light`, cached by mesh, emitters and optics
    (`radiosity.formfactors.cache.emitter_key`)."""
    from radiosity.scene import tolerances
    from radiosity.transport import emitting_surfaces as em

    key = ff_cache.emitter_key(mesh, emitters, hidden, em.POINTS_PER_SIDE, em.VISIBILITY_SAMPLES)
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

        from radiosity.scene.materials import PANE
        from radiosity.transport.specular import transmission

        visibility = partial(transmission, engine, tri_patch, mesh.patch_normal, emitters.spec,
                             offset=tolerances.SURFACE_OFFSET * mesh.diagonal)
        skip = emitters.spec.kind[mesh.elem_patch] == PANE
    total, caustic = em.emitter_light(mesh, emitters, engine, hidden, visibility=visibility, skip=skip)
    if use_cache:
        ff_cache.store_array(key, np.concatenate([total, caustic], axis=1), cache_folder)
    return total, caustic, False


# ---------------------------------------------------------------------------------------------
# refinement rounds


@dataclass
class RoundPasses:
    """The stages as `radiosity.transport.refinement.Refinement` calls them for the new
    elements of a round: rows, the first shot (uncached: the mesh is new), the solve."""

    scene: object
    settings: object
    spec: object
    plan: LightPlan
    shot: FirstShot  # the first shot on the mesh before the rounds (its emitters, maps, openings)
    materials: object  # radiosity.transport.system.Materials
    backend: str
    workers: object = None
    gl: object = None
    client: object = None  # a dask client: the new rows run on its cluster, as the first rows did

    def form_factors(self, sub):
        from radiosity.formfactors import compute_form_factors

        return compute_form_factors(sub, self.settings, backend=self.backend, workers=self.workers,
                                    gl=self.gl, specular=self.spec, client=self.client)

    def direct(self, sub, hidden):
        """Straight and caustic light on the new elements (the solve's first shot) and its
        daylight part: ((n_new, 3), (n_new, 3) or None)."""
        from radiosity.transport.caustic_stage import element_caustic_light

        out = np.zeros((sub.n_elements, 3))
        day = None
        if self.plan.daylight is not None:
            from radiosity.transport.sky import refined_first_shot

            day = refined_first_shot(sub, self.scene, self.plan.daylight, self.spec, hidden, self.shot.openings,
                                     sun_panes=self.plan.sun_panes)
            out += day
        if self.plan.sources:
            per, _ = luminaire_direct(sub, self.plan.sources, hidden, spec=self.spec, use_cache=False)
            for src, h in zip(self.plan.sources, per):
                out += h[:, None] * src.scale[None, :]
        if self.shot.maps is not None:
            out += np.where(hidden[:, None], 0.0, self.shot.maps.maps.element_irradiance(sub))
        parts = {} if day is not None else None
        out = out + element_caustic_light(sub, self.plan.trace, self.plan.beam_sources or self.plan.sources,
                                          hidden, _NoTimer(), parts)
        if day is not None:
            day = _sun_beams(self.plan, parts.get("beams"), sub.n_elements) + day
        return out, day

    def emitter_direct(self, sub, hidden):
        return emitter_direct(sub, self.shot.emitters, hidden, use_cache=False)[0]

    def solve(self, mesh, ff, direct, emit_direct):
        from radiosity.transport.system import Shot, solve

        return solve(mesh, ff, Shot(direct=direct, emit_direct=emit_direct), self.materials, self.settings)


class _NoTimer:
    """A stage timer that keeps nothing (a round's caustic polygons are the "adaptive" stage's)."""

    from contextlib import nullcontext as _null

    def stage(self, name):
        return self._null()
