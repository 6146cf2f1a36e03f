"""Every element's own rays: which elements are hidden, and each leaf's closure.

Stratified cosine-weighted rays from stratified points on each element (the ray-cast rows'
sampling, `radiosity.formfactors.raycast`) give, per element,
- the fraction of its hemisphere that meets the back of an opaque surface, and
- the fraction that lands on a surface's front (through clear panes with their Fresnel weights;
  at a mirror the whole weight lands, and the reflected branch goes on with the specular weight:
  the mirror shines with its own diffuse radiosity on top of the image, Sillion's ray trees in
  `radiosity.transport.specular.trace_tree`).
From these the matrix path's rules (`radiosity.formfactors.hidden_and_row_scale`) mark the hidden
elements (under furniture, inside solids) and renormalise cracks, and what is left is the
element's *closure*: what its form factors must sum to, 1 in a closed room.

The links of a leaf's cut (all its ancestors' links) approximate its form factors, and their sum
misses the closure by the links' error. The leaf's gathered irradiance is scaled by
closure / (that sum) (`closure_scale`), so the links' error redistributes light instead of making
or destroying it: a closed room conserves power, and the furnace is exact.
"""

from __future__ import annotations

import numpy as np

from radiosity import tolerances

#: closure rays per element: at most settings.rays, at least CLOSURE_MIN_RAYS, else as many as
#: CLOSURE_RAY_BUDGET rays over all elements allow
CLOSURE_MIN_RAYS = 64
CLOSURE_RAY_BUDGET = 1 << 24
#: rays traced per batch
BATCH_RAYS = 1 << 20
#: a leaf's closure scale is clamped to [1 / CLOSURE_CLAMP, CLOSURE_CLAMP]
CLOSURE_CLAMP = 3.0


def closure_rays(n_elements: int, max_rays: int) -> int:
    """Closure rays per element for a mesh of ``n_elements`` (see CLOSURE_RAY_BUDGET)."""
    n = max(CLOSURE_MIN_RAYS, CLOSURE_RAY_BUDGET // max(n_elements, 1))
    return int(min(max(n, 1), max(int(max_rays), CLOSURE_MIN_RAYS)))


def element_rays(mesh, engine, tri_patch, n_rays: int, *, spec=None, depth: int = 4,
                 min_weight: float = 1e-3, seed: int = 0):
    """(front (ne,), back (ne,)) fractions of each element's rays (see the module docstring).

    engine : raytrace Intersector over ``mesh.patch_triangles()``, tri_patch its (nt,) patch ids;
    spec : SpecularPatches or None (mirrors and panes followed as ray trees to ``depth``).
    """
    from radiosity.formfactors.raycast import SEED_BLOCK, _element_samples

    ne = mesh.n_elements
    offset = tolerances.SURFACE_OFFSET * mesh.diagonal
    front = np.zeros(ne)
    back = np.zeros(ne)
    per = max(SEED_BLOCK, BATCH_RAYS // n_rays // SEED_BLOCK * SEED_BLOCK)
    for start in range(0, ne, per):
        elems = np.arange(start, min(start + per, ne), dtype=np.int64)
        parts = [_element_samples(mesh, e, n_rays, np.random.default_rng([seed, int(e[0] // SEED_BLOCK)]))
                 for e in np.split(elems, np.arange(SEED_BLOCK, len(elems), SEED_BLOCK))]
        origins = np.concatenate([p[0] for p in parts])
        dirs = np.concatenate([p[1] for p in parts])
        origins += offset * np.repeat(mesh.elem_normal[elems], n_rays, axis=0)
        k = len(elems)
        if spec is not None:
            from radiosity.transport.specular import trace_tree

            owner = np.repeat(np.arange(k), n_rays)
            rec, _, w, b = trace_tree(engine, tri_patch, mesh.patch_normal, spec, origins, dirs, owner,
                                      1.0 / n_rays, offset, depth, min_weight, deposit="radiance")
            front[elems] = np.bincount(rec, weights=w, minlength=k)
            back[elems] = np.bincount(b, minlength=k) / n_rays
            continue
        hits = engine.intersect(origins, dirs)
        on_back = (hits.hit & hits.backface).reshape(k, n_rays)
        on_front = (hits.hit & ~hits.backface).reshape(k, n_rays)
        front[elems] = on_front.mean(axis=1)
        back[elems] = on_back.mean(axis=1)
    return front, back


def hidden_and_closure(mesh, engine, tri_patch, n_rays: int, *, spec=None, depth: int = 4,
                       min_weight: float = 1e-3):
    """(hidden (ne,) bool, closure (ne,) float64, back (ne,) float64) of every element."""
    from radiosity.formfactors import hidden_and_row_scale

    front, back = element_rays(mesh, engine, tri_patch, n_rays, spec=spec, depth=depth,
                               min_weight=min_weight)
    hidden, scale = hidden_and_row_scale(front, back, mesh)
    return hidden, front * scale, back


def closure_scale(closure: np.ndarray, cut_sum: np.ndarray, visible: np.ndarray) -> np.ndarray:
    """(ne,) the factor each visible leaf's gathered irradiance is scaled by: closure / cut_sum,
    clamped to [1/CLOSURE_CLAMP, CLOSURE_CLAMP] (1 where the links sum to nothing)."""
    s = np.divide(closure, cut_sum, out=np.ones_like(closure), where=cut_sum > 0)
    s = np.clip(s, 1.0 / CLOSURE_CLAMP, CLOSURE_CLAMP)
    return np.where(visible, s, 0.0)
