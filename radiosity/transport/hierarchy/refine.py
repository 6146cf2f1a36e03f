"""Refinement of links by the BF oracle (Hanrahan, Salzman and Aupperle 1991).

Starting from the root linked to itself, a candidate link is classified
(`radiosity.transport.hierarchy.kernels.classify`): dropped, kept, or replaced by the links of
its receiver's or its source's children, until every link carries at most ``eps`` lumens
(B_s F_rs A_r, luminous). A kept link's visibility is then cast
(`radiosity.transport.hierarchy.visibility`); one that is partly visible and carries more than
PARTIAL_SHARE of ``eps`` is split again, on the receiver's side where it can be (a shadow's edge
crosses it: the receiver shows it), one that is not visible at all is dropped. A partly visible
link whose source's radiosity range times its factor exceeds the receiver-relative threshold
(`radiosity.transport.hierarchy.transport.receiver_thresholds`) is split on the source's side:
the shadow may fall on the source's dark part (the floor under a desk, seen from above past the
desk), and the source's mean would then not be what passes. A link whose rays are all blocked
but that would carry more than OCCLUDED_SHARE of ``eps`` unoccluded is split, not dropped (its
few sample points may all miss the part of a large source seen through an opening: the lit
room's far wall seen from the dark room through the door, `OCCLUDED_SHARE`).

Candidates are processed depth first in chunks (memory stays bounded by the chunk size times the
depth). `recheck` refines the kept links again after a solve, with the new radiosities: those
now above ``eps`` are split (links are never merged back).
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from radiosity.transport.hierarchy import kernels as K
from radiosity.transport.hierarchy.links import VIS_SCALE
from radiosity.transport.hierarchy.tree import CLUSTER, LEAF, SAMPLES

#: candidates classified per chunk
CHUNK = 1 << 19
#: a partly visible link carrying more than this share of eps is split again
PARTIAL_SHARE = 0.25
#: a link whose rays are all blocked but that would carry more than this share of eps unoccluded
#: is split, not dropped, while one of its nodes is no leaf: its sample points may all miss the
#: part of the source seen through an opening (a room lit through a door: the far wall's sliver
#: seen past the jamb)
OCCLUDED_SHARE = 0.25


@njit(cache=True)
def _split_sides(rs, ss, kind, area):  # pragma: no cover - compiled
    """(m,) SPLIT_R / SPLIT_S for the larger non-leaf node of each link, FINAL for two leaves."""
    out = np.empty(len(rs), np.int8)
    for t in range(len(rs)):
        out[t] = K._split_side(rs[t], ss[t], kind, area)
    return out


@njit(cache=True)
def _split_first(rs, ss, kind, source):  # pragma: no cover - compiled
    """(m,) which side of each link to split: with ``source`` SPLIT_S where the source is no
    leaf, else SPLIT_R where the receiver is none; without, the receiver first; FINAL where
    both are leaves."""
    out = np.empty(len(rs), np.int8)
    for t in range(len(rs)):
        first, second = (ss[t], rs[t]) if source else (rs[t], ss[t])
        if kind[first] != LEAF:
            out[t] = K.SPLIT_S if source else K.SPLIT_R
        elif kind[second] != LEAF:
            out[t] = K.SPLIT_R if source else K.SPLIT_S
        else:
            out[t] = K.FINAL
    return out


def _effective(tree, r, ff):
    """(m,) the power-weighted factor of links to receivers r with factors ff (m, 1 or 6)."""
    if ff.shape[1] == 1:
        return ff[:, 0].astype(np.float64)
    return (ff.astype(np.float64) * tree.axes[r]).sum(axis=1) / tree.area[r]


class Refiner:
    """Refines candidate links of ``tree`` into ``links`` (a `radiosity.transport.hierarchy.
    links.Links`), with ``visibility`` (a `Visibility`) for the kept ones, and counts its work."""

    def __init__(self, tree, links, visibility, *, max_links: int | None = None):
        self.tree, self.links, self.visibility = tree, links, visibility
        self.max_links = max_links
        self._geometry = None
        self.specular = None  # a SpecularLinks casting the visibility of links by way of reflectors
        self.stats = {"candidates": 0, "kept": 0, "occluded": 0, "split_partial": 0, "split_shaded": 0,
                      "split_occluded": 0,
                      "dense_visibility": 0, "classify_seconds": 0.0, "visibility_seconds": 0.0,
                      "capped": False}

    def thresholds(self, eps) -> np.ndarray:
        """(n, 2) the thresholds (lm) of a link to each receiver node (`kernels.classify`):
        ``eps`` as given, or one float for the oracle's error (no threshold on the source's
        unevenness)."""
        if np.ndim(eps) == 0:
            out = np.full((self.tree.n_nodes, 2), np.inf)
            out[:, 0] = float(eps)
            return out
        return np.asarray(eps, dtype=np.float64)

    def refine(self, rs, ss, b_oracle, eps, *, via: int = -1, factor=None) -> None:
        """Refine candidates (rs, ss) (m,) int64 under the oracle (b_oracle (n, 2): each node's
        largest luminous radiosity and its leaves' range, lm/m2; eps lm, one float or (n, 2) per
        receiver node, `thresholds`). ``factor`` replaces the straight link factor for specular
        paths (via >= 0)."""
        t = self.tree
        eps = self.thresholds(eps)
        stack = [(np.asarray(rs, np.int64), np.asarray(ss, np.int64))]
        while stack:
            r, s = stack.pop()
            if len(r) > CHUNK:
                for a in range(0, len(r), CHUNK):
                    stack.append((r[a:a + CHUNK], s[a:a + CHUNK]))
                continue
            if len(r) == 0:
                continue
            self.stats["candidates"] += len(r)
            f, err, status = self._classify(r, s, b_oracle, eps, factor)
            fin = np.flatnonzero(status == K.FINAL)
            if self.max_links is not None and len(self.links) + len(fin) > self.max_links:
                self.stats["capped"] = True  # out of the link budget: keep what is linked
                fin = fin[: max(self.max_links - len(self.links), 0)]
                status[:] = K.DROP
            if len(fin):
                t0 = time.perf_counter()
                v = self._visibility(r[fin], s[fin], via)
                # a heavy link whose few rays all agree: every pair of sample points again
                heavy = err[fin] > PARTIAL_SHARE * eps[r[fin], 0]
                sure = np.flatnonzero(((v <= 0) | (v >= 1)) & heavy
                                      & ((t.kind[r[fin]] != LEAF) | (t.kind[s[fin]] != LEAF)))
                if len(sure):
                    v[sure] = self._visibility(r[fin[sure]], s[fin[sure]], via, dense=True)
                    self.stats["dense_visibility"] += len(sure)
                self.stats["visibility_seconds"] += time.perf_counter() - t0
                partial = (v > 0) & (v < 1) & heavy
                if partial.any():
                    # a shadow's edge crosses the link: resolve it on the receiver, where it shows
                    sides = _split_first(r[fin[partial]], s[fin[partial]], t.kind, False)
                    again = sides != K.FINAL
                    status[fin[partial][again]] = sides[again]
                    self.stats["split_partial"] += int(again.sum())
                    partial[np.flatnonzero(partial)[~again]] = False
                # a shadow that falls where the source is dark or bright (the light under a desk
                # seen past the desk): the source's mean would not be what passes; split the source
                fr, fs = r[fin], s[fin]
                shade = (v > 0) & (v < 1) & ~partial & (via < 0) & (
                    b_oracle[fs, 1] * t.area[fr] * _effective(t, fr, f[fin]) > eps[fr, 1])
                if shade.any():
                    sides = _split_first(fr[shade], fs[shade], t.kind, True)
                    again = sides != K.FINAL
                    status[fin[shade][again]] = sides[again]
                    self.stats["split_shaded"] += int(again.sum())
                    partial[np.flatnonzero(shade)[again]] = True
                hidden = (v <= 0) & (via < 0) & (err[fin] > OCCLUDED_SHARE * eps[r[fin], 0])
                if hidden.any():
                    sides = _split_sides(r[fin[hidden]], s[fin[hidden]], t.kind, t.area)
                    again = sides != K.FINAL
                    status[fin[hidden][again]] = sides[again]
                    self.stats["split_occluded"] += int(again.sum())
                    v[np.flatnonzero(hidden)[again]] = -1.0  # neither kept nor counted occluded
                keep = (v > 0) & ~partial
                self.stats["occluded"] += int((v == 0).sum())
                self._store(r[fin[keep]], s[fin[keep]], f[fin[keep]], v[keep], via)
            cr, cs = K.expand(r, s, status, t.first_child, t.n_child)
            if len(cr):
                stack.append((cr, cs))

    def _visibility(self, r, s, via, *, dense=False):
        if via >= 0:
            return self.specular.visibility(r, s, via, dense=dense)
        return self.visibility(r, s, dense=dense)

    def _classify(self, r, s, b_oracle, eps, factor=None):
        """(factors (m, 6), oracle error (m,), status (m,)) of candidates (r, s)."""
        t = self.tree
        t0 = time.perf_counter()
        f = np.empty((len(r), 6))
        err = np.empty(len(r))
        status = np.empty(len(r), np.int8)
        if factor is None:
            if self._geometry is None:
                self._geometry = K.geometry(t)
            K.classify(r, s, t.kind, t.lo, t.hi, t.polygon, t.elem, t.area, t.n_corners, t.has_outline,
                       t.first_child, t.n_child, t.radius, self._geometry, self._geometry, np.zeros(10),
                       b_oracle, eps, f, err, status)
        else:
            factor(r, s, b_oracle, eps, f, err, status)
        self.stats["classify_seconds"] += time.perf_counter() - t0
        return f, err, status

    def _store(self, r, s, f, v, via) -> None:
        if len(r) == 0:
            return
        t = self.tree
        if via >= 0:
            # by way of a reflector: the specular weight and the aperture's share are in v; keep
            # them in the factor (float32), not in the 8 bits of the visibility
            f = f * v[:, None]
            v = np.ones_like(v)
        cluster = t.kind[r] == CLUSTER
        self.stats["kept"] += len(r)
        if (~cluster).any():
            self.links.store(via, 1).append(r[~cluster], s[~cluster], f[~cluster, :1], v[~cluster])
        if cluster.any():
            self.links.store(via, 6).append(r[cluster], s[cluster], f[cluster], v[cluster])

    def recheck(self, b_oracle, eps, *, factors: dict | None = None) -> int:
        """Split the kept links the oracle now refines (b_oracle after a solve): those whose
        power could exceed ``eps`` (one float or (n, 2) per receiver node) are classified again,
        and replaced by their children links where the oracle splits them. Returns how many
        were split."""
        t = self.tree
        eps = self.thresholds(eps)
        split = 0
        for store in list(self.links):
            if len(store) == 0:
                continue
            r = store.recv.astype(np.int64)
            s = store.src.astype(np.int64)
            f_eff = _effective(t, r, store.ff)
            # the oracle's error is at most SAMPLES times the power the link carries unoccluded
            carried = f_eff * t.area[r] * SAMPLES
            maybe = np.flatnonzero((b_oracle[s, 0] * carried > eps[r, 0]) | (b_oracle[s, 1] * carried > eps[r, 1]))
            if len(maybe) == 0:
                continue
            factor = None if factors is None else factors.get(store.via)
            status = self._classify(r[maybe], s[maybe], b_oracle, eps, factor)[2]
            # partly visible links whose shadow may fall on the source's dark or bright part
            vm = store.vis[maybe]
            shade = ((status == K.FINAL) & (vm > 0) & (vm < VIS_SCALE)
                     & (b_oracle[s[maybe], 1] * carried[maybe] / SAMPLES > eps[r[maybe], 1]))
            if shade.any():
                status[shade] = _split_first(r[maybe][shade], s[maybe][shade], t.kind, True)
                self.stats["split_shaded"] += int((status[shade] != K.FINAL).sum())
            go = (status == K.SPLIT_R) | (status == K.SPLIT_S)
            idx = maybe[go]
            if len(idx) == 0:
                continue
            mask = np.zeros(len(store), bool)
            mask[idx] = True
            rr, ss, st = r[idx], s[idx], status[go]
            store.remove(mask)
            split += len(idx)
            cr, cs = K.expand(rr, ss, st, t.first_child, t.n_child)
            self.refine(cr, cs, b_oracle, eps, via=store.via, factor=factor)
        return split
