"""Hierarchical radiosity on one mesh: build the hierarchy, refine links, solve, refine again.

`solve_hierarchy` is what the pipeline calls for ``[solve] transport = "hierarchical"``: it takes
a mesh, its elements' reflectance and emittance, and the first shot (the light every element
receives straight from the luminaires, the emitting surfaces where shadow rays cast them, the
sky, the caustics), and returns each element's radiosity and irradiance. A zone of a larger
building is solved the same way: its own mesh, and the light reaching it from outside added to
the first shot.

Rounds: refine from the root linked to itself under the oracle of the first shot plus an ambient
estimate (the first shot's power spread uniformly and reflected 1 / (1 - rho_avg) times), solve,
then refine the links that carry more than the threshold under the solved radiosities and solve
again, until a round splits fewer than SETTLE_SHARE of the links (at most MAX_ROUNDS rounds).

The threshold: ``eps = link_tolerance x sum_e A_e S_e``, the luminous power all elements send
into the links (S = B, or B - E where the emitters' light is in the first shot), so the same
tolerance asks the same relative accuracy of a room and of a floor. After a solve a second,
receiver-relative threshold joins it (`receiver_thresholds`): where a source's radiosity and the
factor both vary across it, or a shadow crosses the link, sending the source's mean can be off
by its radiosity range times the factor; that must stay below RECEIVER_SHARE of what the
receiver gathers (floored at DIM_FLOOR of the mean irradiance), else the source is split.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from radiosity.transport.hierarchy.links import Links
from radiosity.transport.hierarchy.refine import Refiner
from radiosity.transport.hierarchy.solve import Gatherer, balance, pull_max, solve_push_pull
from radiosity.transport.hierarchy.tree import CLUSTER, build_tree
from radiosity.transport.hierarchy.visibility import Visibility
from raytrace.optics.colour import LUMINOUS

#: at most this many refinement rounds (each followed by a solve)
MAX_ROUNDS = 4
#: the rounds stop when one splits fewer than this share of the links
SETTLE_SHARE = 0.01
#: after a solve, a link is also split where sending its source's mean could be off by more than
#: this share of what its receiver gathers (`receiver_thresholds`): the absolute eps alone lets a
#: dim receiver beside a bright, uneven source (an emitting panel next to the wall it lights, the
#: Cornell box's light over the blocks' shadows) gather 1-2 % too little (docs/large-scenes.md);
#: ``[solve] receiver_share`` (radiosity.scene.settings) sets it per scene, 0 turning it off
RECEIVER_SHARE = 2e-3
#: ... with the receiver's irradiance taken as at least this share of the scene's mean, so that
#: black and unlit surfaces do not refine forever; low enough that a room lit only through a
#: door (sample_rooms/building's study: 4 % of the building's mean) is judged by its own light
DIM_FLOOR = 1e-2


@dataclass
class HierarchyResult:
    """Radiosity B (ne, 3) lm/m2 and irradiance H (ne, 3) lux of every element, the balance's row
    (``closure``) and source scales (ne,) and the raw link sums (``cut_sum``), the solve's
    convergence, and the record summary.json keeps under "transport" (`record`)."""

    B: np.ndarray
    H: np.ndarray
    closure: np.ndarray
    cut_sum: np.ndarray
    source_scale: np.ndarray
    iterations: int
    residual: float
    error_bound: float
    converged: bool
    method: str
    record: dict = field(default_factory=dict)
    tree: object = None
    links: object = None


def oracle_radiosity(tree, S_elem: np.ndarray) -> np.ndarray:
    """(n, 2) what the oracle judges each node by as a source: the largest luminous radiosity of
    its leaves (a link sends the node's mean; where the node holds a bright spot the error is
    bounded by the peak) and the range of its leaves' (a node of equal parts sends evenly)."""
    y = np.asarray(S_elem) @ LUMINOUS
    peak = np.zeros(tree.n_nodes)
    low = np.zeros(tree.n_nodes)
    leaf = tree.elem >= 0
    peak[leaf] = y[tree.elem[leaf]]
    low[leaf] = -y[tree.elem[leaf]]
    peak[~leaf] = -np.inf
    low[~leaf] = -np.inf
    pull_max(tree.parent, peak)
    pull_max(tree.parent, low)
    return np.stack([peak, peak + low], axis=1)


def receiver_thresholds(tree, H_elem: np.ndarray, eps: float, area_v: np.ndarray,
                        share: float = RECEIVER_SHARE) -> np.ndarray:
    """(n, 2) lm, the two thresholds of a link to each receiver node (`kernels.classify`): the
    oracle's ``eps``, and ``share`` x A_r x the least irradiance of r's leaves (luminous,
    lux, from the last solve ``H_elem`` (ne, 3); at least DIM_FLOOR x the area-weighted mean
    over the visible elements, ``area_v`` (ne,) m2, 0 where hidden) for the error of sending a
    source's mean where the receiver sees its bright and dark parts unequally; ``share`` 0: no
    second test (the second threshold infinite)."""
    out = np.full((tree.n_nodes, 2), float(eps))
    if not share > 0.0:
        out[:, 1] = np.inf
        return out
    y = np.asarray(H_elem, dtype=np.float64) @ LUMINOUS
    mean = float((area_v * y).sum() / max(float(area_v.sum()), 1e-300))
    if not mean > 0.0:
        out[:, 1] = np.inf  # nothing lit: no receiver to be relative to
        return out
    y = np.maximum(y, DIM_FLOOR * mean)
    low = np.full(tree.n_nodes, -np.inf)
    leaf = tree.elem >= 0
    low[leaf] = -y[tree.elem[leaf]]
    pull_max(tree.parent, low)  # -(the least over each node's leaves)
    out[:, 1] = share * tree.area * -low
    return out


def solve_hierarchy(mesh, engine, *, hidden, closure, rho, emit, direct, link_tolerance: float,
                    tolerance: float = 1e-4, max_sweeps: int = 10_000, send_emission: bool = True,
                    opaque=None, offset: float, panes=None, specular=None, max_links=None,
                    log=None, receiver_share: float = RECEIVER_SHARE) -> HierarchyResult:
    """Solve ``mesh`` hierarchically (see the module docstring).

    engine : raytrace Intersector over the mesh's patches (visibility rays)
    hidden, closure : (ne,) from `radiosity.transport.hierarchy.closure.hidden_and_closure`
    rho, emit, direct : (ne, 3) reflectance, emittance lm/m2, first-shot irradiance lux
    send_emission : False where ``direct`` already holds the emitters' light (shadow rays)
    opaque : (ne,) bool, the elements whose light the closure counts (all but panes)
    offset : m, the surface offset of rays; panes : (tri_patch, patch_normal, SpecularPatches)
        when clear panes let links through; specular : a `radiosity.transport.hierarchy.
        specular.SpecularLinks` for links by way of mirrors and panes, or None
    max_links : a cap from the memory budget (refinement stops there, recorded as capped)
    """
    say = log or (lambda msg: None)
    t_start = time.perf_counter()
    timings = {}
    visible = ~np.asarray(hidden, dtype=bool)
    opaque = np.ones(mesh.n_elements, bool) if opaque is None else np.asarray(opaque, dtype=bool)
    t0 = time.perf_counter()
    tree = build_tree(mesh, visible)
    timings["tree"] = time.perf_counter() - t0
    links = Links()
    vis = Visibility(tree, engine, offset, panes=panes)
    refiner = Refiner(tree, links, vis, max_links=max_links)
    if specular is not None:
        specular.bind(tree, refiner)
    rho = np.asarray(rho, dtype=np.float64)
    emit = np.asarray(emit, dtype=np.float64)
    direct = np.asarray(direct, dtype=np.float64)
    area_v = mesh.elem_area * visible

    def sent(B):
        return np.where(visible[:, None], B if send_emission else B - emit, 0.0)

    # round 0: the first shot plus an ambient estimate of the interreflections
    B_first = emit + rho * direct
    S0 = sent(B_first)
    rho_y = rho @ LUMINOUS
    total = float(area_v.sum())
    rho_avg = float((area_v * rho_y).sum() / total) if total > 0 else 0.0
    ambient = float((area_v * (S0 @ LUMINOUS)).sum()) / max(total, 1e-300) / max(1.0 - rho_avg, 1e-3)
    S_est = S0 + rho * ambient
    power = float((area_v * (S_est @ LUMINOUS)).sum())
    eps = link_tolerance * power
    t0 = time.perf_counter()
    b_or = oracle_radiosity(tree, S_est)
    refiner.refine(np.zeros(1, np.int64), np.zeros(1, np.int64), b_or, eps)
    if specular is not None:
        specular.refine(b_or, eps)
    timings["refine"] = time.perf_counter() - t0
    say(f"hierarchy: {tree.n_nodes} nodes, {len(links)} links after the first refinement")

    rounds = 0
    B0 = None
    history = []
    last = False
    while True:
        rounds += 1
        t0 = time.perf_counter()
        result, scale, src_scale, cut = _solve_links(tree, links, specular, closure, opaque, rho=rho, emit=emit,
                                                     direct=direct, send_emission=send_emission, B0=B0,
                                                     tolerance=tolerance, max_sweeps=max_sweeps)
        timings["solve"] = timings.get("solve", 0.0) + time.perf_counter() - t0
        history.append({"round": rounds, "links": len(links), "sweeps": result.iterations})
        if last or rounds >= MAX_ROUNDS or refiner.stats["capped"]:
            break
        S = sent(result.B)
        eps = link_tolerance * float((area_v * (S @ LUMINOUS)).sum())
        t0 = time.perf_counter()
        n_before = len(links)
        thresholds = receiver_thresholds(tree, result.H, eps, area_v, receiver_share)
        split = refiner.recheck(oracle_radiosity(tree, S), thresholds,
                                factors=specular.factors() if specular is not None else None)
        timings["refine"] += time.perf_counter() - t0
        history[-1]["split_after"] = int(split)
        say(f"hierarchy: round {rounds}: {result.iterations} sweeps, {split} links split")
        if split == 0:
            break
        last = split <= SETTLE_SHARE * max(n_before, 1)  # settled: one more solve with them
        B0 = result.B

    n_leaves = int(visible.sum())
    dev = np.abs(np.divide(np.asarray(closure) - cut, np.asarray(closure), out=np.zeros(len(cut)),
                           where=np.asarray(closure) > 0))[visible]
    w = mesh.elem_area[visible]
    link_error = float((w * dev).sum() / w.sum()) if len(w) else 0.0
    record = {
        "method": "hierarchical",
        "links": int(len(links)),
        "links_per_element": float(len(links) / max(n_leaves, 1)),
        "bytes": int(links.nbytes + tree.nbytes),
        "rounds": int(rounds),
        "error_estimate": float(max(result.error_bound, link_error)),
        "link_tolerance": float(link_tolerance), "receiver_share": float(receiver_share),
        "nodes": int(tree.n_nodes),
        "clusters": int((tree.kind == CLUSTER).sum()),
        "leaves": n_leaves,
        "link_bytes": int(links.nbytes),
        "tree_bytes": int(tree.nbytes),
        "closure_deviation": {"mean": link_error,
                              "p95": float(np.percentile(dev, 95)) if len(dev) else 0.0,
                              "max": float(dev.max()) if len(dev) else 0.0},
        "visibility_rays": int(vis.rays),
        "refinement": {k: v for k, v in refiner.stats.items()},
        "history": history,
        "solver_error_bound": float(result.error_bound),
        "timings": {**timings, "total": time.perf_counter() - t_start},
    }
    if specular is not None:
        record["specular"] = specular.record()
    return HierarchyResult(B=result.B, H=result.H, closure=scale, cut_sum=cut, source_scale=src_scale,
                           iterations=result.iterations,
                           residual=result.residual, error_bound=result.error_bound,
                           converged=result.converged, method=result.method, record=record,
                           tree=tree, links=links)


def _solve_links(tree, links, specular, closure, opaque, *, rho, emit, direct, send_emission, B0, tolerance,
                 max_sweeps):
    """One solve on fixed links: the links' operator, its rows and columns balanced to the
    closures (`balance`), then push-pull. Returns (SolveResult, row scale, source scale, cut sums)."""
    gatherer = Gatherer(tree, links, specular.weights() if specular is not None else None)
    scale, src_scale, cut, _ = balance(tree, gatherer, closure, opaque)
    result = solve_push_pull(tree, gatherer, rho=rho, emit=emit, direct=direct, closure=scale,
                             source_scale=src_scale, send_emission=send_emission, B0=B0,
                             tolerance=tolerance, max_sweeps=max_sweeps)
    return result, scale, src_scale, cut


def resolve_hierarchy(kept: HierarchyResult, *, closure, rho, emit, direct, tolerance: float = 1e-4,
                      max_sweeps: int = 10_000, send_emission: bool = True, opaque=None,
                      B0=None) -> HierarchyResult:
    """The system again on ``kept``'s tree and links (a `solve_hierarchy` result of the same mesh,
    no mirrors or panes) with a new first shot ``direct`` (ne, 3) lux: no refinement, no
    visibility rays; ``B0`` (ne, 3) the first guess (the last solution). What a zone of a
    building does in its later exchange rounds, where only the light through its openings
    changed (`radiosity.transport.zone_hierarchy`). The record is ``kept``'s, its error
    estimate and timings this solve's."""
    t0 = time.perf_counter()
    tree, links = kept.tree, kept.links
    opaque = np.ones(len(closure), bool) if opaque is None else np.asarray(opaque, dtype=bool)
    result, scale, src_scale, cut = _solve_links(tree, links, None, closure, opaque, rho=np.asarray(rho, np.float64),
                                                 emit=np.asarray(emit, np.float64),
                                                 direct=np.asarray(direct, np.float64), send_emission=send_emission,
                                                 B0=B0, tolerance=tolerance, max_sweeps=max_sweeps)
    link_error = kept.record.get("closure_deviation", {}).get("mean", 0.0)
    record = {**kept.record, "error_estimate": float(max(result.error_bound, link_error)),
              "solver_error_bound": float(result.error_bound), "resolved": True,
              "timings": {"solve": time.perf_counter() - t0, "total": time.perf_counter() - t0}}
    return HierarchyResult(B=result.B, H=result.H, closure=scale, cut_sum=cut, source_scale=src_scale,
                           iterations=result.iterations, residual=result.residual, error_bound=result.error_bound,
                           converged=result.converged, method=result.method, record=record, tree=tree, links=links)
