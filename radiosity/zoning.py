"""A scene solved zone by zone on a Dask cluster (`radiosity.pipeline.solve_scene`'s zoned branch,
``[solve] zones = "auto"`` or ``[[zones]]``): the zones (`radiosity.mesh.zones.plan_zones`), each
zone's form-factor rows built and kept on a worker, the first shot on the whole mesh, block
Gauss-Seidel rounds exchanging the light through the openings (`radiosity.transport.zones
.ZonedSolve`, Funkhouser 1996), the solution and its summary (`radiosity.results.solve_record`,
summary.json ``zones``).

Within a zone the light goes by the matrix method (its rows are what the workers keep and the
rounds exchange): a scene whose ``[solve] transport`` is, or ``auto`` makes, "hierarchical" is
zoned with the matrix in each zone, and summary.json ``zones.transport`` says so.
"""

from __future__ import annotations

from dataclasses import replace

from radiosity.formfactors.parallel import zone_client
from radiosity.results import solve_record
from radiosity.transport import first_shot, system
from radiosity.transport.caustic_stage import caustics_writer


def solve_zoned(scene, settings, plain_settings: dict, mesh, spec, plan, backend, timer, say, *, workers, gl,
                use_cache, cache_folder, dim, client, envelope):
    """`solve_scene`'s stages 5 to 11 zone by zone (`radiosity.transport.zones`): the zones
    (`radiosity.mesh.zones.plan_zones`, "zones"), each zone's rows on a worker
    ("form_factors"), the first shot on the whole mesh, the exchange rounds ("solve", and
    "daylight_solve" for the daylight factors' own right-hand side). ``client``: an existing
    cluster's (``--scheduler``), else a LocalCluster of ``workers`` processes (default: one per
    zone, at most the cores). Adaptive refinement and the spectral solve are the whole scene's:
    a zoned scene refuses a spectrum, and meshes uniformly (the summary says so)."""
    import os

    from radiosity.mesh.zones import plan_zones
    from radiosity.scene.errors import InputError
    from radiosity.transport.zones import ZonedSolve

    if scene.spectral is not None:
        raise InputError(scene.path, "solve.zones", "a scene with spectra is solved whole: set "
                         "zones = \"none\" (the spectral bands are not exchanged between zones)")
    asked_transport = settings.transport
    settings = replace(settings, transport="matrix")  # a zone's rows live on its worker (module doc)
    with timer.stage("zones"):
        zplan = plan_zones(scene, mesh, settings.zones)
    say(f"zones: {zplan.count} ({zplan.method}): {', '.join(zplan.names)}")
    with zone_client(client, workers or max(1, min(zplan.count, os.cpu_count() or 1))) as dask_client:
        with timer.stage("form_factors"):
            zoned = ZonedSolve(dask_client, mesh, zplan, settings, backend, spec, gl=gl, use_cache=use_cache,
                               cache_folder=cache_folder, say=say)
        shot = first_shot.cast(scene, mesh, zoned.hidden, spec, settings, plan, dim=dim, use_cache=use_cache,
                               cache_folder=cache_folder, timer=timer, say=say, envelope=envelope)
        materials = system.scene_materials(scene.materials, spec)
        with timer.stage("solve"):
            H, B, solver, zones = zoned.solve(shot, materials, settings)
        daylight_radiosity = None
        if shot.daylight_only() is not None:
            with timer.stage("daylight_solve"):
                daylight_radiosity = zoned.solve(shot.daylight_only(), materials.dark(), settings)[1]
        zoned.release()
    balance = system.energy_balance(mesh, zoned, shot.direct, materials, H, B)
    direct, caustic, flux = first_shot.solution_parts(shot, mesh, zoned.hidden, plan)
    say(f"solved in {zones['rounds']} exchange rounds, change {zones['change']:.2e}")
    summary = solve_record.summary(scene, plain_settings, mesh, zoned, zoned.record, solver, balance, plan, shot,
                                   None, flux, timer.stages, daylight_solve=daylight_radiosity is not None)
    summary["zones"] = {**zones, "transport": "matrix" if asked_transport == "matrix" else
                        f"matrix (zones hold rows; the scene's transport was {asked_transport})"}
    summary["stages"]["ran"].insert(1, "zones")
    if settings.subdivision_threshold > 0:
        summary["stages"]["skipped"]["adaptive"] = "a zoned solve meshes uniformly (zones = \"none\" refines)"
    sol = solve_record.solved(mesh, zoned, materials, H, B, direct, caustic, summary=summary, maps=shot.maps,
                              daylight_radiosity=daylight_radiosity)
    if plan.trace is not None:
        sol.outputs["caustics.vtp"] = caustics_writer(plan.trace, plan.beam_sources)
    return sol
