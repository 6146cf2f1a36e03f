"""The hierarchy as the pipeline's stages: the elements' own rays (in place of the form-factor
rows) and the solve.

`leaf_rays` stands where the matrix path computes its rows: it finds the hidden elements and each
element's closure, and returns a `LeafRays` that the first-shot stages read like the rows'
`FormFactors` (``hidden``, ``backend``, ``renderer``, ``stats``). `solve` turns the first shot
into radiosity with `radiosity.transport.hierarchy.transport.solve_hierarchy`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from radiosity.scene import tolerances


@dataclass
class LeafRays:
    """What the elements' own rays found (see `radiosity.transport.hierarchy.closure`).

    hidden : (ne,) bool; closure : (ne,) what each element's form factors sum to;
    back_fraction : (ne,) share of its rays meeting a back face; engine, tri_patch : the Embree
    scene of the mesh's patches and its triangles' patches (for the links' visibility)
    """

    hidden: np.ndarray
    closure: np.ndarray
    back_fraction: np.ndarray
    engine: object
    tri_patch: np.ndarray
    backend: str = "raycast"
    renderer: str = ""
    stats: dict = field(default_factory=dict)
    matrix: object = None  # no rows: the links carry the light


def leaf_stage(mesh, settings, spec=None) -> tuple[LeafRays, dict]:
    """The pipeline's "form_factors" stage for the hierarchy: (`leaf_rays`, its record for
    summary.json ``form_factors``, as `radiosity.formfactors.stage.form_factors` gives the rows')."""
    leaf = leaf_rays(mesh, settings, spec)
    return leaf, {"backend": leaf.backend, "renderer": leaf.renderer, "cached": False, "cache_key": None,
                  **leaf.stats}


def leaf_rays(mesh, settings, spec=None, *, threads: int | None = None) -> LeafRays:
    """The hidden elements and closures of ``mesh`` (`closure.hidden_and_closure`, settings.rays
    sizing the second rays); spec : SpecularPatches or None (mirrors and panes as ray trees)."""
    from radiosity.transport.hierarchy.closure import FIRST_RAYS, hidden_and_closure
    from raytrace.intersect import Intersector

    start = time.perf_counter()
    triangles, tri_patch = mesh.patch_triangles()
    engine = Intersector(triangles, threads=threads)
    spec = spec if spec is not None and spec.any else None
    hidden, closure, back, rays = hidden_and_closure(mesh, engine, tri_patch, settings.rays, spec=spec,
                                                     depth=settings.specular_depth,
                                                     min_weight=settings.specular_threshold)
    stats = {"method": "hierarchical links", "closure_rays_first": FIRST_RAYS, "rays": int(rays),
             "seconds": time.perf_counter() - start, "workers": engine.threads}
    return LeafRays(hidden=hidden, closure=closure, back_fraction=back, engine=engine, tri_patch=tri_patch,
                    renderer=f"Embree (embreex), {engine.threads} threads", stats=stats)


def solve(mesh, leaf: LeafRays, direct, rho_m, emit_m, spec, settings, emit_direct=None, *,
          max_links=None, log=None):
    """The hierarchical solve of the pipeline: returns (HierarchyResult, H (ne, 3), B (ne, 3)).

    direct : (ne, 3) the first shot (lux); rho_m, emit_m : (nmat, 3) per material; spec :
    SpecularPatches or None; emit_direct : (ne, 3) the emitters' light by shadow rays, or None
    (then the emitting surfaces send their light through the links).
    """
    from radiosity.transport.hierarchy.memory import max_links_for
    from radiosity.transport.hierarchy.transport import solve_hierarchy
    from radiosity.scene.materials import MIRROR, PANE

    rho = np.array(rho_m[mesh.elem_material], dtype=np.float64)
    emit = np.array(emit_m[mesh.elem_material], dtype=np.float64)
    first = np.asarray(direct, dtype=np.float64)
    if emit_direct is not None:
        first = first + emit_direct
    offset = tolerances.SURFACE_OFFSET * mesh.diagonal
    panes = None
    opaque = None
    specular = None
    if spec is not None and spec.any:
        kind = spec.kind[mesh.elem_patch]
        pane = kind == PANE
        rho[pane] = 0.0  # a pane has no diffuse part: what it does not pass or reflect, it absorbs
        opaque = ~pane
        if (spec.kind == PANE).any():
            panes = (leaf.tri_patch, mesh.patch_normal, spec)
        if ((spec.kind == MIRROR) | (spec.kind == PANE)).any():
            from radiosity.transport.hierarchy.specular import SpecularLinks

            specular = SpecularLinks.plan(mesh, spec, leaf.engine, leaf.tri_patch, offset)
    res = solve_hierarchy(mesh, leaf.engine, hidden=leaf.hidden, closure=leaf.closure, rho=rho, emit=emit,
                          direct=first, link_tolerance=settings.link_tolerance,
                          receiver_share=settings.receiver_share, tolerance=settings.tolerance,
                          max_sweeps=settings.max_sweeps, send_emission=emit_direct is None, opaque=opaque,
                          offset=offset, panes=panes, specular=specular,
                          max_links=max_links_for(mesh.n_elements) if max_links is None else max_links, log=log)
    return res, res.H, res.B
