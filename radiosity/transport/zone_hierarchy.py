"""A zone of a building solved by its own hierarchy on its Dask worker (the zoned solve's
``hierarchical`` transport, `radiosity.transport.zones.ZonedSolve`).

Build (`build_zone_hierarchy`, once per zone, on its home worker): the zone's elements cast
their own rays (`radiosity.transport.hierarchy.closure.hidden_and_closure`) in the *whole*
scene's Embree engine, so the other zones are the occluders and what an opening shows. What the
rays land on is split: the share on the zone's own patches is the closure its links must sum
to; the share on each other zone's patch is the coupling F_zw (k, np) float32 CSR, the same
element-to-patch light the matrix zones keep in `ZoneRows.outside`, estimated from the same rays.

Rounds (`solve_zone_hierarchy`): the first shot plus F_zw ``values`` (the light through the
openings) solved by `radiosity.transport.hierarchy.transport.solve_hierarchy` on the zone's
sub-mesh: its tree over the zone's elements only, links among its own nodes only, their
visibility rays traced in the whole scene's engine (the driver has every zone refine under its own
first shot side by side before the exchange rounds, `ZonedSolve._refine_at_once`). The tree and
links are kept on the worker
(`ZoneHierarchy.kept`) and later rounds solve again on them (`resolve_hierarchy`: no
refinement, no rays, warm-started from the last radiosity), unless the light the zone sends
has grown by more than `REFINE_GROWTH` times what its links were refined for: then the links
are refined afresh under the new light (the oracle's threshold is a share of the zone's power,
so links refined under a dim first round would be too fine for nothing, or too coarse where a
zone's light arrives late). A zone with no light yet is not refined at all until light arrives
(a threshold of a share of nothing would split every link).

A worker lost: the driver keeps, per zone, the exchanged values its links were refined under
(``refined_with``); the rebuilt zone refines under those, then solves with the round's light,
so it gets the links it had (the rays are seeded by element and ray: deterministic).

Mirrors and panes: the zoned hierarchy does not carry them (their links by way of images are
planned on the whole tree, `radiosity.transport.hierarchy.specular`): a scene with mirrors or
panes is zoned with the matrix (`radiosity.zoning`, the summary says so).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from radiosity.scene import tolerances
from radiosity.transport.zone_parts import exchanged_flux, patch_means, rss, sub_mesh, worker_name
from raytrace.optics.colour import LUMINOUS

#: the links are refined afresh when the zone's sent light exceeds this many times what they
#: were refined for
REFINE_GROWTH = 2.0
#: the hierarchy's kernels take this many channels (RGB)
CHANNELS = 3


@dataclass
class Kept:
    """One right-hand side's hierarchy on a worker: the last `HierarchyResult` (tree, links, B)
    and the luminous power (lm) the links were refined for."""

    result: object
    power: float


@dataclass
class ZoneHierarchy:
    """One zone's part of the building as a worker keeps it with the hierarchical transport.

    zone, elems (k,), patches (m,), mesh (the zone's sub-scene), outside F_zw (k, np) float32
    CSR, rowsum (k,), coupled, stats: as `radiosity.transport.zones.ZoneRows`; hidden (k,) bool
    and closure (k,) the share of each element's rays landing on the zone's own patches;
    scene_mesh : the whole mesh (its engine, rebuilt lazily where the state was moved);
    kept : {(key, triple): Kept}, the hierarchy of each right-hand side (the light, the
    daylight alone) and channel triple.
    """

    zone: int
    elems: np.ndarray
    patches: np.ndarray
    mesh: object
    hidden: np.ndarray
    closure: np.ndarray
    outside: object
    rowsum: np.ndarray
    coupled: tuple
    scene_mesh: object
    stats: dict = field(default_factory=dict)
    kept: dict = field(default_factory=dict)
    _engine: object = None

    def summary(self) -> dict:
        """What the driver needs back from the worker (small): hidden, rowsum, coupled, stats."""
        return {"hidden": self.hidden, "rowsum": self.rowsum, "coupled": self.coupled, **self.stats}

    @property
    def engine(self):
        """The whole scene's Embree engine (the zone's rays and its links' visibility)."""
        if self._engine is None:
            from raytrace.intersect import Intersector

            self._engine = Intersector(self.scene_mesh.patch_triangles()[0], threads=1)
        return self._engine

    def __getstate__(self):
        # moved to another worker (pickled): the engine is not picklable and the kept links go
        # with it; the driver's ``refined_with`` lets the new worker refine the same links again
        state = dict(self.__dict__)
        state["_engine"] = None
        state["kept"] = {}
        return state


def build_zone_hierarchy(mesh, patch_zone: np.ndarray, zone: int, settings) -> ZoneHierarchy:
    """Zone ``zone``'s rays (module doc), cast in the whole scene's engine; runs on a worker.
    ``patch_zone`` (np,) int64 is the `ZonePlan`'s; settings.rays sizes the second rays."""
    from scipy.sparse import csr_matrix

    from radiosity.transport.hierarchy.closure import FIRST_RAYS, hidden_and_closure

    t0, rss0 = time.perf_counter(), rss()
    elems = np.flatnonzero(patch_zone[mesh.elem_patch] == zone)
    patches = np.flatnonzero(patch_zone == zone)
    state = ZoneHierarchy(zone=zone, elems=elems, patches=patches, mesh=sub_mesh(mesh, elems, patches),
                          hidden=None, closure=None, outside=None, rowsum=None, coupled=(), scene_mesh=mesh)
    own = patch_zone == zone
    tri_patch = mesh.patch_triangles()[1]
    hidden, closure, back, rays, foreign = hidden_and_closure(mesh, state.engine, tri_patch, settings.rays,
                                                              elems=elems, own=own)
    outside = csr_matrix(foreign, dtype=np.float32)
    state.hidden, state.closure, state.outside = hidden, closure, outside
    state.rowsum = closure + np.asarray(outside.sum(axis=1)).ravel()
    state.coupled = tuple(int(z) for z in np.unique(patch_zone[outside.indices]))
    seconds = time.perf_counter() - t0
    record = {"backend": "raycast", "renderer": f"Embree (embreex), {state.engine.threads} threads",
              "cached": False, "method": "hierarchical links", "closure_rays_first": FIRST_RAYS,
              "rays": int(rays), "seconds": seconds}
    state.stats = {"form_factor_seconds": seconds, "bytes": _csr_bytes(outside), "worker": worker_name(),
                   "rss_bytes": rss(), "rss_growth_bytes": rss() - rss0, "record": record}
    return state


def solve_zone_hierarchy(state: ZoneHierarchy, values: np.ndarray, direct: np.ndarray, emit_direct, materials,
                         settings, *, light: str = "light", refined_with=None) -> dict:
    """One round of one zone by its hierarchy (module doc): values (np, C) every patch's
    exchanged value, direct (k, C) lux its first shot, emit_direct (k, C) or None; refined_with
    (np, C) or None: the values its links were refined under, where the worker lost them;
    light : the right-hand side's name (its links are kept under it: not ``key``, which is
    Dask's own argument of submit).
    Returns what `radiosity.transport.zones.solve_zone` does (H, B (k, C), values (m, C), flux
    lm, record, seconds, worker) and links, links_per_element, bytes (its links, tree and F_zw),
    rss_bytes (the worker's resident memory after it) and ``refined`` (its links were refined
    in this round under these values)."""
    from radiosity.transport.hierarchy.memory import max_links_for
    from radiosity.transport.hierarchy.transport import resolve_hierarchy, solve_hierarchy

    t0 = time.perf_counter()
    sub = state.mesh
    incoming = np.asarray(state.outside @ values)
    ref_incoming = np.asarray(state.outside @ refined_with) if refined_with is not None else None
    visible = ~state.hidden
    area_v = sub.elem_area * visible
    offset = tolerances.SURFACE_OFFSET * state.scene_mesh.diagonal
    C = direct.shape[1]
    H, B = np.zeros((sub.n_elements, C)), np.zeros((sub.n_elements, C))
    results, refined = [], False
    for triple, s in enumerate(range(0, C, CHANNELS)):
        sl = slice(s, min(s + CHANNELS, C))
        rho = _padded(materials.rho[sub.elem_material][:, sl])
        emit = _padded(materials.emittance[sub.elem_material][:, sl])
        send = emit_direct is None

        def first_of(light, rho=rho, sl=sl):
            f = _padded(direct[:, sl] + light[:, sl])
            return f + _padded(emit_direct[:, sl]) if emit_direct is not None else f

        def sent_power(f, rho=rho, emit=emit, send=send):  # lm the zone's surfaces send under first shot f
            return float((area_v * (((emit if send else 0.0) + rho * f) @ LUMINOUS)).sum())

        first = first_of(incoming)
        power = sent_power(first)
        kept = state.kept.get((light, triple))
        common = dict(rho=rho, emit=emit, tolerance=settings.tolerance, max_sweeps=settings.max_sweeps,
                      send_emission=send)

        def refine_and_solve(d, common=common):
            return solve_hierarchy(sub, state.engine, hidden=state.hidden, closure=state.closure, direct=d,
                                   link_tolerance=settings.link_tolerance, receiver_share=settings.receiver_share,
                                   offset=offset, max_links=max_links_for(sub.n_elements), **common)

        if kept is None and ref_incoming is not None:  # the links it had, refined again (a lost worker)
            ref = first_of(ref_incoming)
            kept = Kept(refine_and_solve(ref), sent_power(ref))
        if kept is not None and power <= REFINE_GROWTH * kept.power:
            res = resolve_hierarchy(kept.result, closure=state.closure, direct=first, B0=kept.result.B, **common)
            state.kept[(light, triple)] = Kept(res, kept.power)
        elif power > 0:
            res = refine_and_solve(first)
            state.kept[(light, triple)] = Kept(res, power)
            refined = True
        else:  # no light reaches the zone yet: nothing to refine for
            res = None
        n = sl.stop - sl.start
        if res is None:
            H[:, sl] = first[:, :n]
            B[:, sl] = emit[:, :n] + rho[:, :n] * first[:, :n]
        else:
            H[:, sl], B[:, sl] = res.H[:, :n], res.B[:, :n]
            results.append(res)
    leaving = B - materials.emittance[sub.elem_material] if emit_direct is not None else B
    out = patch_means(sub, leaving, visible)
    flux = exchanged_flux(area_v, incoming)
    record = {"method": results[0].method if results else "hierarchical",
              "iterations": int(sum(r.iterations for r in results)),
              "final_residual": max((float(r.residual) for r in results), default=0.0),
              "error_estimate": max((float(r.record["error_estimate"]) for r in results), default=0.0),
              "converged": all(bool(r.converged) for r in results)}
    links = int(results[0].record["links"]) if results else 0
    kept_bytes = sum(int(k.result.record["bytes"]) for k in state.kept.values())
    return {"H": H, "B": B, "values": out, "flux": flux, "record": record, "seconds": time.perf_counter() - t0,
            "worker": worker_name(), "refined": refined, "links": links,
            "links_per_element": links / max(int(visible.sum()), 1),
            "bytes": kept_bytes + _csr_bytes(state.outside), "rss_bytes": rss()}


def _padded(a: np.ndarray) -> np.ndarray:
    """(k, 3) float64: ``a`` (k, c <= 3) with zero channels after its own."""
    a = np.asarray(a, dtype=np.float64)
    if a.shape[1] == CHANNELS:
        return np.ascontiguousarray(a)
    return np.concatenate([a, np.zeros((len(a), CHANNELS - a.shape[1]))], axis=1)


def _csr_bytes(M) -> int:
    return int(M.data.nbytes + M.indices.nbytes + M.indptr.nbytes)
