"""The solve over links: gather at every level, push down to the leaves, pull up the means.

One sweep (a Jacobi step of the hierarchical system):
1. gather: every link adds F V S_s to its receiver's slot (S: the radiosity a node sends into
   the links, the area-weighted mean of its leaves');
2. push: each node's slots take its parent's accumulated irradiance (a cluster's six channels go
   to a leaf or planar child weighted by the child's half-axis weights, `tree.orientation_weights`),
   so a leaf ends with the sum over its ancestors' links;
3. leaves: H_e = (own links) + c_e x (inherited) + direct_e, B_e = E_e + rho_e H_e, with c_e the
   row scale of `balance` (the links' factors summed over the leaf's cut meet its closure, the
   ray-cast fraction of its hemisphere that meets a surface, `radiosity.transport.hierarchy.
   closure`; and each leaf sends its closure's worth);
4. pull: S of every node = the area-weighted mean of its children's.

Each sweep is followed by an ambient correction (the coarse-grid term of the matrix path's
solver, `radiosity.transport.solve`): the residual's part along the uniform mode, which a closed
room near rho = 1 relaxes slowly, is added at once. The stop rule is the matrix path's: the
bound ||r||_inf / (1 - q) on the error of B relative to ||B||_inf, q = max rho_e c_e.

Push and pull conserve power across levels: what the links bring to a node,
A_node H_node (a cluster: sum_k axes_k H_k), reaches its leaves undivided (sum A_e H_e), and a
node's A S is the sum of its leaves' (tests/test_hierarchy.py).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

from raytrace.optics.colour import LUMINOUS
from radiosity.transport.hierarchy.links import VIS_SCALE
from radiosity.transport.hierarchy.tree import CLUSTER


@njit(cache=True, parallel=True)
def _gather_csr(order, starts, recv, src, ff, vis, slot, width, weight, S, H):  # pragma: no cover
    """H[slot[r] + k] += weight ff[l, k] vis[l] / VIS_SCALE S[src[l]] over the links l of each
    receiver: links ``order[starts[i]:starts[i + 1]]`` share one receiver."""
    for i in prange(len(starts) - 1):
        a, b = starts[i], starts[i + 1]
        r = recv[order[a]]
        base = slot[r]
        for k in range(width):
            s0 = 0.0
            s1 = 0.0
            s2 = 0.0
            for q in range(a, b):
                link = order[q]
                f = ff[link, k] * vis[link] * (weight / VIS_SCALE)
                j = src[link]
                s0 += f * S[j, 0]
                s1 += f * S[j, 1]
                s2 += f * S[j, 2]
            H[base + k, 0] += s0
            H[base + k, 1] += s1
            H[base + k, 2] += s2


@njit(cache=True)
def push(parent, kind, slot, coef, H):  # pragma: no cover - compiled
    """Add every node's parent's accumulated slots to its own, parents first (in place)."""
    for node in range(1, len(parent)):
        p = parent[node]
        bp = slot[p]
        bn = slot[node]
        if kind[p] == CLUSTER:
            if kind[node] == CLUSTER:
                for k in range(6):
                    for c in range(3):
                        H[bn + k, c] += H[bp + k, c]
            else:
                for k in range(6):
                    w = coef[node, k]
                    if w != 0.0:
                        for c in range(3):
                            H[bn, c] += w * H[bp + k, c]
        else:
            for c in range(3):
                H[bn, c] += H[bp, c]


@njit(cache=True)
def pull(parent, area, S):  # pragma: no cover - compiled
    """S of every inner node (zero on entry) = the area-weighted mean of its children's,
    children first (in place; the leaves' rows filled on entry)."""
    for node in range(len(parent) - 1, 0, -1):
        p = parent[node]
        w = area[node] / area[p]
        for c in range(S.shape[1]):
            S[p, c] += w * S[node, c]


@njit(cache=True)
def pull_max(parent, values):  # pragma: no cover - compiled
    """values of every inner node = the max of its children's (in place, leaves filled)."""
    for node in range(len(parent) - 1, 0, -1):
        p = parent[node]
        if values[node] > values[p]:
            values[p] = values[node]


@njit(cache=True)
def pull_sum(parent, values):  # pragma: no cover - compiled
    """values of every inner node (zero on entry) += its children's, children first (sums,
    not means; rows of any width)."""
    for node in range(len(parent) - 1, 0, -1):
        p = parent[node]
        for c in range(values.shape[1]):
            values[p, c] += values[node, c]


@njit(cache=True)
def _scatter_columns(recv, src, ff, vis, width, weight, W, T):  # pragma: no cover - compiled
    """T[src] += weight ff vis / VIS_SCALE . W[recv] over the links of one store (W (n, width):
    what each receiver node's leaves take per unit of factor)."""
    for link in range(len(recv)):
        r = recv[link]
        acc = 0.0
        for k in range(width):
            acc += ff[link, k] * W[r, k]
        T[src[link]] += acc * vis[link] * (weight / VIS_SCALE)


@njit(cache=True)
def push_nodes(parent, values):  # pragma: no cover - compiled
    """values of every node += its parent's (accumulated), parents first."""
    for node in range(1, len(parent)):
        values[node] += values[parent[node]]


class Gatherer:
    """The links of a hierarchy, sorted by receiver once, gathered and pushed to the leaves."""

    def __init__(self, tree, links, weights: dict | None = None):
        self.tree = tree
        self.parts = []
        for store in links:
            if len(store) == 0:
                continue
            order = np.argsort(store.recv, kind="stable").astype(np.int64)
            r_sorted = store.recv[order]
            starts = np.flatnonzero(np.r_[True, r_sorted[1:] != r_sorted[:-1]])
            starts = np.append(starts, len(order)).astype(np.int64)
            w = 1.0 if weights is None else float(weights.get(store.via, 1.0))
            self.parts.append((order, starts, store, w))

    def slots(self, S_nodes: np.ndarray) -> np.ndarray:
        """(n_slots, 3) what every node's receiver slots gather through their own links, for
        node radiosities S_nodes (n, 3) (before the push)."""
        t = self.tree
        H = np.zeros((t.n_slots, 3))
        for order, starts, store, w in self.parts:
            _gather_csr(order, starts, store.recv, store.src, store.ff, store.vis, t.slot, store.width,
                        w, S_nodes, H)
        return H


def source_nodes(tree, S_elem: np.ndarray, src_scale=None) -> np.ndarray:
    """(n, 3) what every node sends per unit of factor: a leaf its own radiosity, a larger node the
    area-weighted mean of its leaves' scaled by their source scale (`balance`)."""
    S_elem = np.asarray(S_elem, dtype=np.float64)
    scaled = S_elem if src_scale is None else S_elem * np.asarray(src_scale)[:, None]
    out = node_values(tree, scaled)
    leaf = tree.elem >= 0
    out[leaf] = S_elem[tree.elem[leaf]]
    return out


def gathered(tree, gatherer: Gatherer, S_elem: np.ndarray, src_scale=None):
    """(own (ne, 3), inherited (ne, 3)): what each visible element gathers through its own links
    (receiver: the element's leaf) and through its ancestors' (pushed down), when the elements
    send S_elem (ne, 3) (`source_nodes`); 0 for hidden elements."""
    t = tree
    H = gatherer.slots(source_nodes(t, S_elem, src_scale))
    vis = t.elem_node >= 0
    leaf_slots = t.slot[t.elem_node[vis]]
    own = np.zeros((len(t.elem_node), 3))
    own[vis] = H[leaf_slots]
    push(t.parent, t.kind, t.slot, t.coef, H)
    inherited = np.zeros_like(own)
    inherited[vis] = H[leaf_slots] - own[vis]
    return own, inherited


def leaf_gathered(tree, gatherer: Gatherer, S_elem: np.ndarray) -> np.ndarray:
    """(ne, 3) all each visible element gathers through the links (unscaled)."""
    own, inherited = gathered(tree, gatherer, S_elem)
    return own + inherited


def column_gathered(tree, gatherer: Gatherer, row_scale: np.ndarray, receiving=None):
    """(own (ne,), inherited (ne,)): what each visible element sends through the links per unit of
    its radiosity, as power (lm per lm/m2): through its own outgoing links (source: its leaf) and
    through its ancestors' (shared by area). A link's receiver takes A_e for a leaf receiver and
    sum A_e x ``row_scale`` (ne,) over a larger receiver's leaves (the scale of their inherited
    part, `balance`); ``receiving`` (ne,) bool: the leaves that count as receivers (a pane passes
    on what reaches it: the closures count it where it lands). For exact, reciprocal factors the
    two sum to A_q times the closure."""
    t = tree
    leaf = t.elem >= 0
    le = t.elem[leaf]
    recv = np.ones(len(t.elem_node)) if receiving is None else np.asarray(receiving, dtype=np.float64)
    W1 = np.zeros((t.n_nodes, 1))
    W1[leaf, 0] = t.area[leaf] * np.asarray(row_scale)[le] * recv[le]
    W6 = np.zeros((t.n_nodes, 6))
    W6[leaf] = W1[leaf] * t.coef[leaf]
    pull_sum(t.parent, W1)
    pull_sum(t.parent, W6)
    W1[leaf, 0] = t.area[leaf] * recv[le]  # a leaf's own links: its own area, unscaled
    T = np.zeros(t.n_nodes)
    for order, starts, store, w in gatherer.parts:
        _scatter_columns(store.recv, store.src, store.ff, store.vis, store.width, w,
                         W1 if store.width == 1 else W6, T)
    own = np.zeros(len(t.elem_node))
    own[le] = T[leaf]
    U = T / t.area
    U[leaf] = 0.0
    push_nodes(t.parent, U)
    inherited = np.zeros(len(t.elem_node))
    inherited[le] = U[leaf] * t.area[leaf]
    return own, inherited


def balance(tree, gatherer: Gatherer, closure: np.ndarray, opaque: np.ndarray, *, rounds: int = 4,
            clamp: float = 3.0):
    """(row scale (ne,), source scale (ne,), raw row sums (ne,), raw column sums (ne,)) that make
    the links' operator meet the two sums exact form factors meet: every leaf gathers its
    closure c_e from a uniform scene (rows: sum_q K_eq = c_e) and sends its closure's worth out
    (columns: sum_e A_e K_eq = A_q c_q, by reciprocity), alternating the two (Sinkhorn's
    iteration), ending on the rows.

    A leaf's own links are its own (exact to the estimate); what it inherits from its ancestors'
    links is their area average, and is what the scales correct: a leaf gathers own + row scale x
    inherited, and sends through its ancestors' links its radiosity x source scale. Rows alone
    would make the furnace exact, but a bright spot in the middle of a surface (which sees the
    room better than its coarser ancestors do) would send too little; columns alone, the reverse;
    both make a closed room conserve power. The closures are the elements' own ray estimates
    (`closure.py`), not the links': where they are 1 (a closed room) the furnace comes out exact
    by this construction, so it tests nothing of the links; the raw sums' departure from the
    closures is the links' error (the error estimate, and what tests/test_hierarchy.py holds
    against the closed form 1). Scales are clamped to
    [1/clamp, clamp]; hidden elements get 0; panes send nothing (``opaque`` False)."""
    visible = tree.elem_node >= 0
    area = np.zeros(len(tree.elem_node))
    area[tree.elem[tree.elem >= 0]] = tree.area[tree.elem >= 0]
    c = np.where(visible, np.asarray(closure, dtype=np.float64), 0.0)
    src = np.where(visible & opaque, 1.0, 0.0)
    uniform = np.repeat(src[:, None], 3, axis=1)
    lo, hi = 1.0 / clamp, clamp
    d_col = src.copy()
    raw_rows = raw_cols = None

    def rows_scale(d_col):
        own, inh = gathered(tree, gatherer, uniform, d_col)
        own, inh = own[:, 0], inh[:, 0]
        d = np.divide(c - own, inh, out=np.ones_like(c), where=inh > 0)
        return np.where(visible, np.clip(d, lo, hi), 0.0), own + inh

    for k in range(rounds):
        d_row, sums = rows_scale(d_col)
        if k == 0:
            raw_rows = sums
            o, i = column_gathered(tree, gatherer, np.where(visible, 1.0, 0.0), src > 0)
            raw_cols = np.divide(o + i, area, out=np.zeros_like(c), where=area > 0)
        own, inh = column_gathered(tree, gatherer, d_row, src > 0)
        d = np.divide(area * c - own, inh, out=np.ones_like(c), where=inh > 0)
        d_col = np.where(src > 0, np.clip(d, lo, hi), 0.0)
    d_row, _ = rows_scale(d_col)
    return d_row, d_col, raw_rows, raw_cols


@dataclass
class HierarchySolve:
    """How the push-pull iteration went: B, H at the leaves (ne, 3), and the convergence."""

    B: np.ndarray
    H: np.ndarray
    iterations: int
    residual: float
    error_bound: float
    converged: bool
    seconds: float
    method: str = "jacobi+ambient (push-pull)"
    history: list = field(default_factory=list)


def node_values(tree, leaf_values: np.ndarray) -> np.ndarray:
    """(n, c) the area-weighted means of per-element values (ne, c) over every node."""
    vals = np.asarray(leaf_values, dtype=np.float64)
    out = np.zeros((tree.n_nodes, vals.shape[1]))
    leaf = tree.elem >= 0
    out[leaf] = vals[tree.elem[leaf]]
    pull(tree.parent, tree.area, out)
    return out


def solve_push_pull(tree, gatherer: Gatherer, *, rho, emit, direct, closure, source_scale=None,
                    send_emission: bool = True, B0=None, tolerance: float = 1e-4,
                    max_sweeps: int = 10_000) -> HierarchySolve:
    """Iterate to B = E + rho (c G(S) + direct), S = B (or B - E where the emitters' light is
    already in ``direct``: send_emission False), G the gather-push through the links.

    rho, emit, direct : (ne, 3) reflectance, emittance (lm/m2), first-shot irradiance (lux);
    closure : (ne,) the leaves' row scale of what they inherit (`balance`; 0 for hidden
    elements); source_scale : (ne,) the scale of each leaf's radiosity in its ancestors' links
    (`balance`), 1 if None; B0 : a warm start.
    Hidden elements (not in the tree) get H = direct (0 there) and B = E + rho direct.
    """
    start = time.perf_counter()
    ne = len(tree.elem_node)
    visible = tree.elem_node >= 0
    area = np.zeros(ne)
    area[tree.elem[tree.elem >= 0]] = tree.area[tree.elem >= 0]
    rho = np.asarray(rho, dtype=np.float64)
    emit = np.asarray(emit, dtype=np.float64)
    direct = np.asarray(direct, dtype=np.float64)
    c = np.asarray(closure, dtype=np.float64)
    d_src = np.ones(ne) if source_scale is None else np.asarray(source_scale, dtype=np.float64)
    B = (emit + rho * direct) if B0 is None else np.array(B0, dtype=np.float64)
    # the uniform mode: B += u changes what a leaf gathers by its closure u (the balanced rows),
    # its residual by -(1 - rho closure) u; measured once from the operator itself
    own1, inh1 = gathered(tree, gatherer, np.ones((ne, 3)), d_src)
    c_rows = own1[:, 0] + c * inh1[:, 0]
    coarse_den = (area[:, None] * (1.0 - rho * c_rows[:, None])).sum(axis=0)
    q = float(np.max(rho * c_rows[:, None])) if ne else 0.0  # the matrix path's max rho x row sum
    amplification = 1.0 / (1.0 - q) if q < 1.0 else np.inf
    history = []
    err, res, it = np.inf, np.inf, 0
    H = direct.copy()
    while it < max_sweeps:
        it += 1
        own, inh = gathered(tree, gatherer, B if send_emission else B - emit, d_src)
        H = own + c[:, None] * inh + direct
        target = emit + rho * H
        r = np.where(visible[:, None], target - B, 0.0)
        scale = np.maximum(np.max(np.abs(B), axis=0), 1e-300)
        rel = float(np.max(np.max(np.abs(r), axis=0) / scale))
        err, res = (rel * amplification if np.isfinite(amplification) else rel), rel
        history.append(err)
        if err <= tolerance or not np.all(np.isfinite(target)):
            B = target
            break
        # Jacobi step, then the uniform mode of the residual the step leaves (rho K r ~ rho c r)
        u = np.divide((area[:, None] * rho * c_rows[:, None] * r).sum(axis=0), coarse_den,
                      out=np.zeros(3), where=coarse_den > 0)
        B = target + np.where(visible[:, None], u[None, :], 0.0)
    H = np.where(visible[:, None], H, direct)
    return HierarchySolve(B=B, H=H, iterations=it, residual=res, error_bound=err,
                          converged=bool(err <= tolerance), seconds=time.perf_counter() - start,
                          history=history)


def luminous(values: np.ndarray) -> np.ndarray:
    """(m,) the luminous (Y) part of RGB rows (m, 3)."""
    return np.asarray(values) @ LUMINOUS
