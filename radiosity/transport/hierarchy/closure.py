"""Every element's own rays: which elements are hidden, and each leaf's closure.

Stratified cosine-weighted rays from stratified points on each element (the ray-cast rows'
sampling, compiled, with a counter-based random stream per element and ray) give, per element,
- the fraction of its hemisphere that meets the back of an opaque surface, and
- the fraction that lands on a surface's front (through clear panes with their Fresnel weights;
  at a mirror the whole weight lands, and the reflected branch goes on with the specular weight:
  the mirror shines with its own diffuse radiosity on top of the image, Sillion's ray trees in
  `radiosity.transport.specular.trace_tree`).
From these the matrix path's rules (`radiosity.formfactors.hidden_and_row_scale`) mark the hidden
elements (under furniture, inside solids) and renormalise cracks, and what is left is the
element's *closure*: what its form factors must sum to, 1 in a closed room.

The links of a leaf's cut (all its ancestors' links) approximate its form factors, and their sum
misses the closure by the links' error. The solve's balance (`radiosity.transport.hierarchy.
solve.balance`) scales the links' rows and columns to the closures, so the links' error
redistributes light instead of making or destroying it: a closed room conserves power, and the
furnace is exact.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from radiosity.scene import tolerances

#: closure rays: every element casts FIRST_RAYS; the elements of a polygon where any rays did not
#: all land on a front face (it sees an opening, a back face, a pane or a mirror) cast
#: settings.rays instead (as a row of the matrix path would), fewer where those would pass
#: MORE_RAYS_BUDGET in all (at least MORE_RAYS_MIN), which their closure and hidden test take
FIRST_RAYS = 16
MORE_RAYS_MIN = 64
MORE_RAYS_BUDGET = 1 << 24
#: an element whose first rays met back faces this often is hidden whatever more rays say
CERTAINLY_HIDDEN = 0.9
#: rays traced per batch
BATCH_RAYS = 1 << 20


@njit(cache=True, nogil=True, inline="always")
def _uniform(seed, e, k, c):  # pragma: no cover - compiled
    """A uniform number in [0, 1) from (seed, element, ray, coordinate): splitmix64 of the key."""
    z = np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(e) * np.uint64(0xBF58476D1CE4E5B9) \
        + np.uint64(k) * np.uint64(0x94D049BB133111EB) + np.uint64(c + 1) * np.uint64(0x2545F4914F6CDD1D)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True, parallel=True)
def element_samples(elems, corners, quad, normals, n_rays, seed, offset, origins, dirs):  # pragma: no cover
    """Stratified ray origins on each element and stratified cosine-weighted directions about its
    normal (n_rays a square; the position strata permuted against the direction strata), origins
    lifted ``offset`` along the normal: (len(elems) * n_rays, 3) each."""
    side = int(math.sqrt(n_rays) + 0.5)
    step = 1
    for cand in (7, 11, 13, 5, 3):  # a stride coprime to n_rays permutes the strata
        if n_rays % cand != 0:
            step = cand
            break
    for a in prange(len(elems)):
        e = elems[a]
        nx, ny, nz = normals[e, 0], normals[e, 1], normals[e, 2]
        # a frame about the normal: t perpendicular to n, b = n x t
        if abs(nx) > 0.9:
            tx, ty, tz = -nz, 0.0, nx
        else:
            tx, ty, tz = 0.0, -nz, ny
        norm = math.sqrt(tx * tx + ty * ty + tz * tz)
        tx, ty, tz = tx / norm, ty / norm, tz / norm
        bx, by, bz = ny * tz - nz * ty, nz * tx - nx * tz, nx * ty - ny * tx
        ax_, ay_, az_ = corners[e, 0, 0], corners[e, 0, 1], corners[e, 0, 2]
        ux, uy, uz = corners[e, 1, 0] - ax_, corners[e, 1, 1] - ay_, corners[e, 1, 2] - az_
        if quad[e]:
            vx, vy, vz = corners[e, 3, 0] - ax_, corners[e, 3, 1] - ay_, corners[e, 3, 2] - az_
        else:
            vx, vy, vz = corners[e, 2, 0] - corners[e, 1, 0], corners[e, 2, 1] - corners[e, 1, 1], \
                corners[e, 2, 2] - corners[e, 1, 2]
        for k in range(n_rays):
            q = a * n_rays + k
            u1 = ((k % side) + _uniform(seed, e, k, 0)) / side
            u2 = ((k // side) + _uniform(seed, e, k, 1)) / side
            pk = (k * step) % n_rays
            s = ((pk % side) + _uniform(seed, e, k, 2)) / side
            t = ((pk // side) + _uniform(seed, e, k, 3)) / side
            if quad[e]:
                px = ax_ + s * ux + t * vx
                py = ay_ + s * uy + t * vy
                pz = az_ + s * uz + t * vz
            else:
                r = math.sqrt(s)
                px = ax_ + r * (ux + t * vx)
                py = ay_ + r * (uy + t * vy)
                pz = az_ + r * (uz + t * vz)
            sr = math.sqrt(u1)
            phi = 2.0 * math.pi * u2
            lx, ly, lz = sr * math.cos(phi), sr * math.sin(phi), math.sqrt(max(1.0 - u1, 0.0))
            origins[q, 0] = px + offset * nx
            origins[q, 1] = py + offset * ny
            origins[q, 2] = pz + offset * nz
            dirs[q, 0] = lx * tx + ly * bx + lz * nx
            dirs[q, 1] = lx * ty + ly * by + lz * ny
            dirs[q, 2] = lx * tz + ly * bz + lz * nz


def element_rays(mesh, engine, tri_patch, n_rays: int, *, elems=None, spec=None, depth: int = 4,
                 min_weight: float = 1e-3, seed: int = 0, own=None):
    """(front (k,), back (k,)) fractions of the rays of elements ``elems`` (default: all; see
    the module docstring).

    engine : raytrace Intersector over ``mesh.patch_triangles()``, tri_patch its (nt,) patch ids;
    spec : SpecularPatches or None (mirrors and panes followed as ray trees to ``depth``).
    own : (np,) bool or None; given (a zone's patches), a third value is returned: the rays'
    landings on the other patches, (k, np) float64 CSR, the share of element a's rays that
    lands on patch p (its row sums are part of ``front``): a zone's coupling to the rest.
    """
    elems = np.arange(mesh.n_elements, dtype=np.int64) if elems is None else np.asarray(elems, np.int64)
    offset = tolerances.SURFACE_OFFSET * mesh.diagonal
    c = mesh.elem_corners
    quad = c[:, 3] >= 0
    corners = mesh.vertices[np.where(quad[:, None], c, c[:, [0, 1, 2, 2]])]
    front = np.zeros(len(elems))
    back = np.zeros(len(elems))
    foreign = []  # (rows, patches, weights) of the landings off ``own``, per batch
    per = max(1, BATCH_RAYS // n_rays)
    for start in range(0, len(elems), per):
        sel = elems[start:start + per]
        k = len(sel)
        origins = np.empty((k * n_rays, 3))
        dirs = np.empty((k * n_rays, 3))
        element_samples(sel, corners, quad, mesh.elem_normal, n_rays, seed, offset, origins, dirs)
        out = slice(start, start + k)
        if spec is not None:
            from radiosity.formfactors.ray_trees import trace_tree

            owner = np.repeat(np.arange(k), n_rays)
            rec, target, w, b = trace_tree(engine, tri_patch, mesh.patch_normal, spec, origins, dirs, owner,
                                           1.0 / n_rays, offset, depth, min_weight, deposit="radiance")
            front[out] = np.bincount(rec, weights=w, minlength=k)
            back[out] = np.bincount(b, minlength=k) / n_rays
            if own is not None:
                off = ~own[target]
                foreign.append((rec[off] + start, target[off], w[off]))
            continue
        hits = engine.intersect(origins, dirs)
        lands = hits.hit & ~hits.backface
        front[out] = lands.reshape(k, n_rays).mean(axis=1)
        back[out] = (hits.hit & hits.backface).reshape(k, n_rays).mean(axis=1)
        if own is not None:
            target = tri_patch[np.maximum(hits.triangle, 0)]
            off = np.flatnonzero(lands & ~own[target])
            foreign.append((off // n_rays + start, target[off], np.full(len(off), 1.0 / n_rays)))
    if own is None:
        return front, back
    return front, back, _landings(foreign, len(elems), len(own))


def _landings(pieces, k: int, n_patches: int):
    """(k, n_patches) float64 CSR of (row, patch, weight) landings, duplicates summed."""
    from scipy.sparse import csr_matrix

    rows = np.concatenate([np.zeros(0, np.int64)] + [p[0] for p in pieces])
    cols = np.concatenate([np.zeros(0, np.int64)] + [p[1] for p in pieces])
    vals = np.concatenate([np.zeros(0)] + [p[2] for p in pieces])
    out = csr_matrix((vals, (rows, cols)), shape=(k, n_patches))
    out.sum_duplicates()
    return out


def hidden_and_closure(mesh, engine, tri_patch, max_rays: int, *, spec=None, depth: int = 4,
                       min_weight: float = 1e-3, elems=None, own=None):
    """(hidden (ne,) bool, closure (ne,) float64, back (ne,) float64, rays cast) of every element
    (FIRST_RAYS each, up to ``max_rays`` for those that need more, see MORE_RAYS_BUDGET).

    A zone of a building (`radiosity.transport.zone_hierarchy`): ``elems`` (k,) its elements and
    ``own`` (np,) bool its patches; the rays are the same, cast in the whole scene's ``engine``,
    and the arrays are the k elements': closure is the share landing on the zone's own patches
    (what its hierarchy's links sum to), and a fifth value is returned, the share landing on
    each other patch, (k, np) CSR (the zone's coupling F_zw; closure + its row sums is the
    element's whole closure). Hidden and crack rules are the whole scene's, element by element;
    the polygons whose first rays reach another zone's patches cast the second rays too (the
    coupling is estimated from them, as an opening's closure is).
    """
    from radiosity.formfactors import hidden_and_row_scale

    all_elems = elems is None
    elems = np.arange(mesh.n_elements, dtype=np.int64) if all_elems else np.asarray(elems, np.int64)
    kw = {"spec": spec, "depth": depth, "min_weight": min_weight, "own": own}
    first = element_rays(mesh, engine, tri_patch, FIRST_RAYS, elems=elems, **kw)
    front, back = first[0], first[1]
    rays = FIRST_RAYS * len(elems)
    # the polygons where any element's rays did not all land on a front face cast more rays from
    # every element (deciding element by element would keep the 16 rays' 1 where they happened to
    # miss an opening: a bias of about 1 % in an open box)
    poly = mesh.patch_polygon[mesh.elem_patch[elems]]
    open_poly = np.zeros(int(mesh.patch_polygon.max()) + 1, bool)
    open_poly[poly[(np.abs(front - 1.0) > 1e-12) & (back < CERTAINLY_HIDDEN)]] = True
    foreign = first[2] if own is not None else None
    if own is not None:  # a zone: the polygons that see another zone (through an opening) too
        open_poly[poly[(np.diff(foreign.indptr) > 0) & (back < CERTAINLY_HIDDEN)]] = True
    again = np.flatnonzero(open_poly[poly] & (back < CERTAINLY_HIDDEN))
    more = min(int(max_rays), max(MORE_RAYS_MIN, MORE_RAYS_BUDGET // max(len(again), 1)))
    more = int(math.isqrt(more) ** 2)
    if len(again) and more > FIRST_RAYS:
        second = element_rays(mesh, engine, tri_patch, more, elems=elems[again], seed=1, **kw)
        front[again], back[again] = second[0], second[1]
        rays += more * len(again)
        if own is not None:
            foreign = _replace_rows(foreign, again, second[2])
    if all_elems:
        hidden, scale = hidden_and_row_scale(front, back, mesh)
        return hidden, front * scale, back, rays
    # the rules read the whole mesh (an empty row's back inside a solid): the others pass as full
    full_front, full_back = np.ones(mesh.n_elements), np.zeros(mesh.n_elements)
    full_front[elems], full_back[elems] = front, back
    hidden, scale = hidden_and_row_scale(full_front, full_back, mesh)
    hidden, scale = hidden[elems], scale[elems]
    own_share = np.maximum(front - np.asarray(foreign.sum(axis=1)).ravel(), 0.0)
    return hidden, own_share * scale, back, rays, foreign.multiply(scale[:, None]).tocsr()


def _replace_rows(M, rows: np.ndarray, new):
    """CSR ``M`` with its rows ``rows`` (r,) replaced by ``new``'s (r, n) rows."""
    from scipy.sparse import csr_matrix

    keep = np.ones(M.shape[0], bool)
    keep[rows] = False
    R = csr_matrix((np.ones(M.shape[0]), (np.arange(M.shape[0]), np.arange(M.shape[0]))), shape=(M.shape[0],) * 2)
    kept = R[keep].T @ M[keep]  # the kept rows where they were, zeros elsewhere
    placed = R[rows].T @ new
    out = (kept + placed).tocsr()
    out.sum_duplicates()
    return out

