"""The solution and its summary.json from what the solve's stages returned
(`radiosity.pipeline.solve_scene`): `solved` assembles the `Solution` (radiosity.npz's arrays)
and `summary` the record: counts, settings, the form factors', the solver's and the first
shot's records, the energy balance, the stages that ran and those skipped (with the reason),
timings.
"""

from __future__ import annotations

from radiosity.scene.version import __version__
from radiosity.results.solution import Solution


def summary(scene, settings: dict, mesh, ff, ff_record: dict, solver: dict, balance: dict, plan, shot,
            refinement, flux: dict, timings: dict, *, spectral=None, daylight_solve: bool = False) -> dict:
    """summary.json of a solve. settings : the Settings as a plain dict; ff_record : the
    form-factor stage's record (`radiosity.formfactors.stage.form_factors`); solver : the solve's
    record (`radiosity.transport.system.solve`); balance : its energy balance; plan, shot : the
    first shot's `LightPlan` and `FirstShot` (`radiosity.transport.first_shot`); refinement :
    the adaptive rounds' record or None; flux : `first_shot.solution_parts`' flux figures;
    daylight_solve : whether the daylight's own right-hand side was solved."""
    from radiosity.scene.maintenance import maintenance_record
    from radiosity.transport import illumination_maps as imaps

    mats = scene.materials
    rec = shot.records
    emitters = dict(rec["emitters"])
    transport = dict(solver.get("transport") or {})
    hierarchical = transport.get("method") == "hierarchical"
    if hierarchical and emitters.get("method") == "form_factors":
        emitters["method"] = "links"  # the hierarchy's links carry the emitters' light
    if transport.get("method") == "matrix" and refinement:
        transport["rounds"] = 1 + len(refinement.get("rounds", []))
    if "emitter_caustic_lm" in flux:
        emitters["caustic_lm"] = flux["emitter_caustic_lm"]
    beams = dict(plan.beams)
    if "beams_flux_lm" in flux:
        beams["flux_lm"] = flux["beams_flux_lm"]
    energy = dict(balance)
    if "luminaires_lm" in flux:
        energy["luminaires_lm"] = flux["luminaires_lm"]
    daylight = rec.get("daylight")
    maps = shot.maps
    mf = maintenance_record(scene)  # {luminaire: CIE 97 MF}: the electric light is maintained
    out = {
        "tool": f"radiosity {__version__}",
        "scene": str(scene.path.resolve()),
        "name": scene.name,
        "counts": {"surfaces": len(scene.surfaces), "patches": mesh.n_patches,
                   "elements": mesh.n_elements, "hidden_elements": int(ff.hidden.sum()),
                   "materials": len(mats)},
        "materials": [m.name for m in mats],
        "surfaces": [s.label for s in scene.surfaces],
        "warnings": list(getattr(scene, "warnings", ())),  # from loading: an IFC room open to the sky
        "settings": settings,
        "form_factors": ff_record,
        "solver": {k: solver[k] for k in ("method", "iterations", "final_residual", "error_estimate",
                                          "converged", "tolerance")},
        "transport": transport,
        "energy": energy,
        "adaptive": refinement,
        "emitters": emitters,
        "luminaires": [{"name": s.name, "lumens": s.lumens, "scale": s.scale.tolist(),
                        "direct_cached": c, "maintenance_factor": mf[s.name]}
                       for s, c in zip(plan.sources, rec["luminaires_cached"])],
        "maintenance_factor": mf,
        "caustic_beams": beams,
        "stages": {"ran": ["meshing", "form_factors"] + (["specular_transfer"] if shot.records.get("specular") else [])
                   + (["wallace_passes"] if "mirror_passes" in ff.stats else [])
                   + (["direct_light"] if plan.sources else [])
                   + (["caustic_beams"] if plan.trace is not None else [])
                   + (["illumination_maps"] if maps is not None else [])
                   + (["emitter_light"] if shot.emitters else [])
                   + (daylight["ran"] if daylight else []) + ["solve"]
                   + (["adaptive"] if refinement is not None else [])
                   + (["daylight_solve"] if daylight_solve else []),
                   "skipped": {**skipped(scene, emitters, beams),
                               **({"adaptive": "the hierarchy refines its links, not the mesh"}
                                  if hierarchical and settings.get("subdivision_threshold", 0) > 0 else {}),
                               **(daylight["skipped"] if daylight else
                                  {"sky_light": "no [sky] in the scene", "sun_light": "no [sun] in the scene"}),
                               **({} if maps is not None else {"illumination_maps": imaps.skip_reason(scene)})}},
        "timings": timings,
    }
    if maps is not None:
        out["illumination_maps"] = maps.record
    if spectral is not None:
        out["spectral"] = spectral.record
    if daylight is not None:
        out["daylight"] = {k: v for k, v in daylight.items() if k not in ("ran", "skipped")}
    return out


def skipped(scene, emitter_info=None, beam_info=None) -> dict:
    """The summary's "skipped" stages that do not depend on the daylight or the maps, with the
    reason each did not run."""
    from radiosity.scene.materials import has_specular

    out = {}
    if beam_info is not None and beam_info.get("method") == "none":
        out["caustic_beams"] = beam_info["reason"]
    if emitter_info is not None and emitter_info.get("method") != "shadow_rays":
        out["emitter_light"] = emitter_info.get("reason", "")
    if not scene.luminaires:
        out["direct_light"] = "no luminaires in the scene"
    if getattr(scene, "medium", None) is not None:
        sun = ", the sun's shafts included" if getattr(scene, "sun", None) is not None else ""
        out["medium"] = ("the radiosity solve does not model the participating medium: the render "
                         f"models it (transmittance, single and multiple scattering{sun})")
    if not has_specular(scene.materials):
        out["specular_transfer"] = ("no mirror or pane in the scene (a glossy part rougher than "
                                    "the material rule's threshold is folded into the diffuse)")
    return out


def solved(mesh, ff, materials, H, B, direct, caustic, *, hanging=None, summary: dict, maps=None, spectral=None,
           daylight_radiosity=None) -> Solution:
    """The `Solution` of a solve: the final mesh's elements, H (ne, 3) lux, B (ne, 3) lm/m2,
    ``direct`` (ne, 3) lux straight from the sources, ``caustic`` (ne,) lux, the RGB
    `radiosity.transport.system.Materials`; ``daylight_radiosity`` (ne, 3) lm/m2 the
    daylight-only solve's radiosity where the scene has daylight and other light; hanging (h, 3)
    the adaptive rounds' T-vertices, or None (no rounds)."""
    extra = {} if hanging is None else {"hanging": hanging}
    return Solution(**extra, vertices=mesh.vertices, elem_corners=mesh.elem_corners, radiosity=B,
                    irradiance=H, direct=direct, reflectance=materials.rho[mesh.elem_material],
                    emittance=materials.emittance[mesh.elem_material], area=mesh.elem_area,
                    normal=mesh.elem_normal, centroid=mesh.elem_centroid,
                    surface_id=mesh.elem_surface, material_id=mesh.elem_material,
                    patch_id=mesh.elem_patch, hidden=ff.hidden, summary=summary,
                    caustic=caustic, maps=maps.maps if maps is not None else None,
                    spectral=spectral, daylight_radiosity=daylight_radiosity)
