"""The beam tracer's stage of the solve (`radiosity.pipeline.solve_scene`): trace the caustic
beams from the luminaires and the sun before meshing, then give the elements their exact
caustic light, its flux and OUT/caustics.vtp (`radiosity.transport.beams`,
`radiosity.transport.caustic_output`)."""

from __future__ import annotations

import time

import numpy as np

from raytrace.optics.colour import LUMINOUS


def trace_caustic_beams(scene, settings, dim, timer, absorbing=frozenset(), sun=None):
    """Beam tracing of caustic polygons (radiosity.transport.beams) from the luminaires and the
    sun: (BeamTrace or None, the summary's "caustic_beams" record, the beams' sources: the
    luminaires' `Source`s, then the sun's `DirectionalSource` where it is above the horizon).
    ``absorbing``: surface indices the beams take as occluders only (the maps' objects).
    sun : the daylight's sun as a `radiosity.transport.beams.DirectionalSource`, or None (handed
    in by the caller: the pipeline, from `radiosity.daylight.stage.scene_light`)."""
    from radiosity.transport.beams import plan_beams
    from radiosity.transport.luminaires import make_sources

    sources = make_sources(scene, dim=dim) if scene.luminaires else []
    sources = sources + ([sun] if sun is not None else [])
    t0 = time.perf_counter()
    trace, reason = plan_beams(scene, sources, settings.specular_depth, settings.specular_threshold,
                               absorbing=absorbing)
    if trace is None:
        return None, {"method": "none", "reason": reason}, sources
    timer.stages["caustic_beams"] = time.perf_counter() - t0
    return trace, {"method": "beams", "beams": len(trace.beams), "polygons": len(trace.caustics),
                   "depth": settings.specular_depth, "threshold": settings.specular_threshold,
                   "sun": sun is not None}, sources


def element_caustic_light(mesh, trace, sources, hidden, timer, parts: dict | None = None) -> np.ndarray:
    """(ne, 3) lux, the caustic polygons' exact element averages times each source's scale;
    ``parts`` (a dict) gets "beams", the (n_sources, ne) white averages (the spectral solve
    weighs each source by its spectrum)."""
    out = np.zeros((mesh.n_elements, 3))
    if trace is None:
        return out
    from radiosity.transport.caustic_output import element_caustic

    with timer.stage("caustic_beams"):
        per_source = element_caustic(mesh, trace, hidden)
        for src, h in zip(sources, per_source):
            out += h[:, None] * src.scale[None, :]
    if parts is not None:
        parts["beams"] = per_source
    return out


def caustic_flux_lm(trace, sources) -> float:
    """The luminous flux (lm) the caustic polygons receive, each source's scale included."""
    from radiosity.transport.caustic_output import caustic_flux

    flux = caustic_flux(trace)
    scale = np.array([float(s.scale @ LUMINOUS) for s in sources])
    return float(sum(f * scale[c.beam.light] for f, c in zip(flux, trace.caustics)))


def caustics_writer(trace, sources):
    """writer(tmp, run_id) of OUT/caustics.vtp (radiosity.transport.caustic_output)."""
    from radiosity.transport.caustic_output import write_caustics_vtp

    scale = [float(s.scale @ LUMINOUS) for s in sources]
    return lambda tmp, run_id: write_caustics_vtp(tmp, trace, scale, run_id)
