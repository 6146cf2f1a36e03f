"""Scene to solution, and solution to report: the order of the stages (what `radiosity solve` and
`radiosity analyze` run). Each stage is a function of its own package, whose docstring gives its
inputs and outputs (arrays with shapes and units).

`solve_scene`: the daylight as data, a night sky refused before any work
(`daylight.stage.scene_light`); the transport and its memory guard
(`transport.hierarchy.memory.choose_and_check`); the caustic beams (`transport.first_shot
.plan_light`); "meshing" (`mesh.build.build_mesh`); "form_factors" (`formfactors.stage
.form_factors`, cached; the hierarchy's `leaf_stage`); the first shot (`transport.first_shot
.cast`); "solve" (`transport.system.solve`); "adaptive" (`transport.refinement.Refinement`);
"spectral" (`transport.spectral.spectral_solve`); "daylight_solve" (`transport.system.solve` on
the daylight's own first shot, for the daylight factors, where the scene has other light too);
the energy balance (`transport.system.energy_balance`); the Solution, its summary (`results.solve_record`).

Zoned (``[solve] zones``, ``[[zones]]``): from the form factors on, `radiosity.zoning.solve_zoned`.

`analyze_scene`: the solve (or OUT's solution of the same scene and settings), the envelope once
(`mesh.envelope.scene_envelope`), one light at points for the grids, the views' glare and the
standards (`results.standards.StandardsRun`), the files.
"""

from __future__ import annotations

import time
from contextlib import contextmanager

from radiosity.daylight.stage import scene_light
from radiosity.formfactors.stage import form_factors, resolve_backend
from radiosity.mesh.build import build_mesh
from radiosity.results import solve_record
from radiosity.results.solution import Solution
from radiosity.scene.materials import MIRROR, PANE, has_kind, has_specular, specular_patches
from radiosity.scene.settings import Settings, settings_for
from radiosity.transport import first_shot, system
from radiosity.transport.hierarchy.memory import check_zoned_mesh, choose_and_check
from radiosity.transport.hierarchy.stage import leaf_stage
from radiosity.zoning import solve_zoned
from radiosity.transport.caustic_stage import caustics_writer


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
    """The scene's `Settings` (`radiosity.scene.settings.settings_for`): its [solve] table over
    its preset, then ``overrides`` (the command line's options)."""
    return settings_for(scene, **overrides)


def solve_scene(scene, settings: Settings | None = None, *, workers=None, progress=False,
                use_cache: bool = True, cache_folder=None, gl=None, log=None,
                dim: dict | None = None, client=None) -> Solution:
    """Solve ``scene``; returns a Solution whose summary holds counts, timings and convergence.

    dim : extra dimming per luminaire name (what-if runs reuse the cached form factors and the
    cached direct light of each luminaire, which scale linearly).
    client : a dask.distributed Client to split the form-factor rows (the first ones and the
    adaptive rounds' alike) over a cluster's workers.
    """
    return _solve(scene, settings or scene_settings(scene), workers=workers, progress=progress,
                  use_cache=use_cache, cache_folder=cache_folder, gl=gl, log=log, dim=dim, client=client)


def _solve(scene, settings: Settings, *, workers=None, progress=False, use_cache=True, cache_folder=None,
           gl=None, log=None, dim=None, client=None, envelope=None) -> Solution:
    """`solve_scene`'s stages (module doc); ``envelope``: the scene's, where analyze has it."""
    timer, say = Timer(), log or (lambda msg: None)
    daylight, sun = scene_light(scene)
    backend = resolve_backend(settings.backend, gl)
    # the transport chosen (auto: the hierarchy where the matrix won't fit), by its guard; summary: `asked`
    # a zoned scene is sized per zone, by the method each zone's worker uses (radiosity.zoning)
    if settings.zones != "none":
        check_zoned_mesh(scene, settings)
    settings, asked = settings if settings.zones != "none" else choose_and_check(
        scene, settings, backend=backend, mirrors=has_kind(scene.materials, MIRROR),
        panes=has_kind(scene.materials, PANE)), settings
    hierarchical = settings.transport == "hierarchical"
    plan = first_shot.plan_light(scene, settings, dim=dim, daylight=daylight, sun=sun, timer=timer)
    if plan.trace is not None:
        say(f"caustic beams: {len(plan.trace.beams)} beams, {len(plan.trace.caustics)} caustic polygons")
    with timer.stage("meshing"):
        from radiosity.mesh.caustic_imprints import caustic_imprints

        mesh = build_mesh(scene, settings.max_patch_area, settings.max_element_area,
                          imprints=caustic_imprints(plan.trace))
    say(f"meshed: {mesh.n_patches} patches, {mesh.n_elements} elements")
    spec = specular_patches(scene.materials, mesh.patch_material) if has_specular(scene.materials) else None
    if settings.zones != "none":  # zone by zone on a Dask cluster
        return solve_zoned(scene, settings, _plain(asked), mesh, spec, plan, backend, timer, say, workers=workers,
                           gl=gl, use_cache=use_cache, cache_folder=cache_folder, dim=dim, client=client, envelope=envelope)
    with timer.stage("form_factors"):
        ff, ff_record = leaf_stage(mesh, settings, spec) if hierarchical else form_factors(  # the rows or rays
            mesh, settings, backend=backend, specular=spec, use_cache=use_cache, cache_folder=cache_folder,
            workers=workers, progress=progress, gl=gl, client=client)
    say(f"form factors: {ff.backend} ({'cached' if ff_record['cached'] else ff.renderer})")
    shot = first_shot.cast(scene, mesh, ff.hidden, spec, settings, plan, dim=dim, use_cache=use_cache,
                           cache_folder=cache_folder, timer=timer, say=say, envelope=envelope)
    materials = system.scene_materials(scene.materials, spec)
    with timer.stage("solve"):
        H, B, solver = system.solve(mesh, ff, shot, materials, settings)
    refinement, hanging, refined = None, None, False
    if settings.subdivision_threshold > 0 and not hierarchical:  # the hierarchy refines links, not the mesh
        from radiosity.transport.refinement import Refinement

        with timer.stage("adaptive"):
            state = Refinement(mesh=mesh, ff=ff, direct=shot.direct, emit_direct=shot.emit_direct,
                               daylight=shot.daylight, record=solver, H=H, B=B)
            refinement = state.run(settings, first_shot.RoundPasses(
                scene, settings, spec, plan, shot, materials, backend, workers, gl, client), say)
            mesh, ff, H, B, solver, hanging, refined = (state.mesh, state.ff, state.H, state.B, state.record,
                                                        state.hanging, state.changed)
            shot = first_shot.on_final_mesh(shot, state, scene, spec, plan, use_cache=use_cache,
                                            cache_folder=cache_folder, timer=timer)
    spectral = None
    if scene.spectral is not None:  # the bands' solve on the same form factors
        from radiosity.transport.spectral import spectral_solve

        with timer.stage("spectral"):
            spectral = spectral_solve(scene, mesh, ff, spec, settings, plan, shot, refined=refined,
                                      emit_direct=shot.emit_direct, use_cache=use_cache, cache_folder=cache_folder)
        say(f"spectral solve: {spectral.bands} bands, {sum(spectral.record['sweeps'])} sweeps")
    daylight_radiosity = None
    if shot.daylight_only() is not None:  # the daylight factors' reflected part: daylight alone
        with timer.stage("daylight_solve"):
            daylight_radiosity = system.solve(mesh, ff, shot.daylight_only(), materials.dark(), settings)[1]
    balance = system.energy_balance(mesh, ff, shot.direct, materials, H, B)
    direct, caustic, flux = first_shot.solution_parts(shot, mesh, ff.hidden, plan)
    say(f"solved: {solver['iterations']} sweeps, error bound {solver['error_estimate']:.2e}")
    summary = solve_record.summary(scene, _plain(asked), mesh, ff, ff_record, solver, balance, plan, shot,
                                   refinement, flux, timer.stages, spectral=spectral,
                                   daylight_solve=daylight_radiosity is not None)
    sol = solve_record.solved(mesh, ff, materials, H, B, direct, caustic, hanging=hanging, summary=summary,
                              maps=shot.maps, spectral=spectral, daylight_radiosity=daylight_radiosity)
    if plan.trace is not None:
        sol.outputs["caustics.vtp"] = caustics_writer(plan.trace, plan.beam_sources)
    return sol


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
                  use_cache: bool = True, stills: bool = True, figures=None) -> dict:
    """What `radiosity analyze` does: solve (or reuse OUT's solution of the same scene and
    settings), evaluate the sensor grids, write the solution, grids and report. Returns the report.
    use_cache False (``--no-cache``): solve afresh, neither reading nor writing the caches.
    stills False (``--no-stills``): no OUT/views/NAME.png for the report (radiosity.results.report.stills).
    figures : a started `radiosity.results.figure_process.FigureProcess` (the command line's) that
    draws the grids' heat maps on another core while the stills render; its caller closes it
    (analyze `finish`es it once the heat maps are written). None: drawn here."""
    from pathlib import Path

    from radiosity.mesh.envelope import scene_envelope
    from radiosity.results.grids import write_heatmaps, write_report
    from radiosity.results.standards import StandardsRun

    t0 = time.perf_counter()
    out = Path(out_dir)
    settings = settings or scene_settings(scene)
    digest = scene_digest(scene)
    sol = Solution.reusable(out, digest, _plain(settings), daylight=first_shot.needs_daylight_solve(scene)) \
        if reuse and use_cache and not dim else None
    reused = sol is not None
    envelope = scene_envelope(scene) if _needs_envelope(scene, solve=not reused) else None
    if sol is None:
        sol = _solve(scene, settings, workers=workers, progress=progress, log=log, dim=dim, client=client,
                     use_cache=use_cache, envelope=envelope)
        sol.summary["scene_sha256"] = digest
        if dim:
            sol.summary["dimmed"] = dim
    t1 = time.perf_counter()
    run = StandardsRun(scene, sol, settings=settings, dim=dim, n_rays=settings.rays, envelope=envelope)
    grids = run.grids()  # every kind of grid (radiosity.results.standards)
    # the heat maps started in the helper process, drawn there while the stills render
    heatmaps = write_heatmaps(out, grids, figures) if figures is not None else None
    sol.summary["timings"]["grids"] = time.perf_counter() - t1
    views = {}
    if scene.views:  # report.json views.NAME: UGR, E_v, DGP with a sky (radiosity.results.glare)
        from radiosity.results.report.stills import add_stills
        from radiosity.results.view_glare import views_report

        t1 = time.perf_counter()
        views = views_report(scene, sol, settings, dim=dim, light=run.light)
        sol.summary["timings"]["views"] = time.perf_counter() - t1
        sol.summary["timings"]["stills"] = add_stills(scene, sol, out, views, render=stills, log=log)
    # maintenance, EN 12464-1 compliance, EN 1838 emergency, melanopic (radiosity.results.standards)
    t1 = time.perf_counter()
    standards = run.report(grids, out, views)
    sol.summary["timings"]["standards"] = time.perf_counter() - t1
    t1 = time.perf_counter()  # the grids' files and report.json, then the solution's (summary.json last)
    report = write_report(out, scene, sol, grids, extra={
        **standards, "solution_reused": reused, "dimmed": dim or {}, "views": views,
        "timings": {**sol.summary["timings"], "analyze_total": time.perf_counter() - t0}}, heatmaps=heatmaps)
    sol.summary["timings"]["report_files"] = time.perf_counter() - t1
    if figures is not None:
        figures.finish()  # the helper exits while the solution is written
    if not reused:
        write_solution(sol, out, t_start=t0)
    return report


def _needs_envelope(scene, *, solve: bool) -> bool:
    """Whether analyze reads the envelope: grids, views' eyes, task areas, a solve's daylight openings."""
    daylight = scene.sky is not None or scene.sun is not None
    return bool(scene.grids or scene.views or scene.task_areas or (solve and daylight))


def _plain(settings: Settings) -> dict:
    return {k: getattr(settings, k) for k in settings.__dataclass_fields__}
