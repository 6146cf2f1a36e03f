"""Caustic imprints: the edges of the beam tracer's caustic polygons
(`radiosity.transport.beams`) as extra patch boundaries on the polygons that receive them, so
the patch of light a mirror or a pane throws has sharp edges in the mesh (as furniture
footprints do, `radiosity.mesh.imprints`). `radiosity.mesh.build.build_mesh` takes them as its
``imprints``."""

from __future__ import annotations

import numpy as np
import shapely

#: a receiving polygon with more caustic edges than this is not imprinted (a fine shadow
#: pattern would shatter its mesh); its elements' averages stay exact all the same
MAX_IMPRINT_EDGES = 400


def caustic_imprints(trace) -> dict:
    """{polygon number: (m, 2, 3) float64 segments, metres}: every ring edge of the caustic
    polygons on each receiving polygon (`radiosity.transport.beams.BeamTrace`, or None)."""
    out = {}
    if trace is None:
        return out
    for c in trace.caustics:
        o, u, v = c.receiver.frame
        rings = []
        for part in shapely.get_parts(c.region):
            rings += [np.asarray(part.exterior.coords)] + [np.asarray(r.coords) for r in part.interiors]
        for ring in rings:
            xyz = o + ring[:, :1] * u + ring[:, 1:2] * v
            out.setdefault(c.receiver.index, []).append(np.stack([xyz[:-1], xyz[1:]], axis=1))
    out = {k: np.concatenate(v) for k, v in out.items()}
    return {k: v for k, v in out.items() if len(v) <= MAX_IMPRINT_EDGES}
