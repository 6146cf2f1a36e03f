"""A scene solved zone by zone on a Dask cluster (`radiosity.pipeline.solve_scene`'s zoned branch,
``[solve] zones = "auto"`` or ``[[zones]]``): the zones (`radiosity.mesh.zones.plan_zones`), each
zone's transport built and kept on a worker, the first shot on the whole mesh, block
Gauss-Seidel rounds exchanging the light through the openings (`radiosity.transport.zones
.ZonedSolve`, Funkhouser 1996), the solution and its summary (`radiosity.results.solve_record`,
summary.json ``zones``).

Within a zone the light goes by the scene's ``[solve] transport``, chosen and sized per zone
(`radiosity.transport.hierarchy.memory.choose_and_check_zones`: "auto" takes the hierarchy where
the largest zone is large or its rows would not fit a worker):
- "hierarchical": each zone's worker builds and keeps its own hierarchy
  (`radiosity.transport.zone_hierarchy`): its elements' rays in the whole scene give its
  closure and its coupling to the other zones, its tree and links are the zone's own, their
  visibility traced in the whole scene, kept between the rounds;
- "matrix": each zone's worker keeps its form-factor rows (`radiosity.transport.zones.build_zone`).
A scene with mirrors or panes is zoned with the matrix whatever its transport (the zones'
hierarchies do not carry links by way of mirrors and panes), and summary.json
``zones.transport_note`` says so. summary.json ``zones.transport`` is the method that ran in
the zones; ``zones.per_zone[i]`` adds, by the hierarchy, its links and links per element.
The memory guard sizes each zone by that method (a refused zone is named with its bytes); the
whole scene's guard is not applied to a zoned scene (no worker holds the whole scene's transport).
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
    from radiosity.scene.materials import MIRROR, PANE, has_kind
    from radiosity.transport.hierarchy.memory import choose_and_check_zones

    asked_transport = settings.transport
    with timer.stage("zones"):
        zplan = plan_zones(scene, mesh, settings.zones)
    say(f"zones: {zplan.count} ({zplan.method}): {', '.join(zplan.names)}")
    n_workers = workers or max(1, min(zplan.count, os.cpu_count() or 1))
    mirrors, panes = has_kind(scene.materials, MIRROR), has_kind(scene.materials, PANE)
    sizes = [(zplan.names[z], len(zplan.elements(mesh, z)), len(zplan.patches(z))) for z in range(zplan.count)]
    zbudget = choose_and_check_zones(scene, settings, sizes, mesh.n_patches, backend=backend, workers=n_workers,
                                     mirrors=mirrors, panes=panes)
    settings = replace(settings, transport=zbudget.transport)
    say(f"zones: {zbudget.transport} transport in each zone")
    with zone_client(client, n_workers) as dask_client:
        with timer.stage("form_factors"):
            zoned = ZonedSolve(dask_client, mesh, zplan, settings, backend, spec, gl=gl, use_cache=use_cache,
                               cache_folder=cache_folder, say=say, transport=zbudget.transport)
        shot = first_shot.cast(scene, mesh, zoned.hidden, spec, settings, plan, dim=dim, use_cache=use_cache,
                               cache_folder=cache_folder, timer=timer, say=say, envelope=envelope)
        materials = system.scene_materials(scene.materials, spec)
        with timer.stage("solve"):
            H, B, solver, zones = zoned.solve(shot, materials, settings)
        daylight_radiosity = None
        if shot.daylight_only() is not None:
            with timer.stage("daylight_solve"):
                daylight_radiosity = zoned.solve(shot.daylight_only(), materials.dark(), settings, key="daylight")[1]
        zoned.release()
    balance = system.energy_balance(mesh, zoned, shot.direct, materials, H, B)
    direct, caustic, flux = first_shot.solution_parts(shot, mesh, zoned.hidden, plan)
    say(f"solved in {zones['rounds']} exchange rounds, change {zones['change']:.2e}")
    summary = solve_record.summary(scene, plain_settings, mesh, zoned, zoned.record, solver, balance, plan, shot,
                                   None, flux, timer.stages, daylight_solve=daylight_radiosity is not None)
    summary["zones"] = {**zones, "transport": zbudget.transport, "asked_transport": asked_transport,
                        "memory": {"zone_bytes_estimate": [int(b) for b in zbudget.zone_bytes],
                                   "budget_bytes_per_worker": int(zbudget.budget_bytes)}}
    if zbudget.transport == "matrix" and asked_transport != "matrix" and (mirrors or panes):
        summary["zones"]["transport_note"] = ("the scene has mirrors or panes: the zones hold form-factor rows "
                                              "(the zones' hierarchies do not carry specular links)")
    summary["stages"]["ran"].insert(1, "zones")
    if settings.subdivision_threshold > 0:
        summary["stages"]["skipped"]["adaptive"] = "a zoned solve meshes uniformly (zones = \"none\" refines)"
    sol = solve_record.solved(mesh, zoned, materials, H, B, direct, caustic, summary=summary, maps=shot.maps,
                              daylight_radiosity=daylight_radiosity)
    if plan.trace is not None:
        sol.outputs["caustics.vtp"] = caustics_writer(plan.trace, plan.beam_sources)
    return sol
