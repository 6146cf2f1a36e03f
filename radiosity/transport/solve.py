"""Solve (I - rho K) B = E for the patch radiosities, per colour channel (RGB, or a spectral
solve's channels, all swept in one pass over K).

Two levels (Cohen et al. 1986): F holds element-to-patch form factors; the patch system uses
K = area-weighted sum of its elements' rows, K[p, q] = sum_{e in p} A_e F[e, q] / A_p. Element
radiosities follow in one gather: H_e = sum_q F[e, q] B_q, B_e = E_e + rho_e H_e.

Methods (measured in benchmarks/solver.py):
- ``gauss-seidel`` (default): sweeps in place, each followed by an ambient correction — the
  residual's area-weighted mean is removed by adding a uniform radiosity (a one-unknown coarse
  grid, Cohen et al.'s ambient term made exact). The slow mode of a bright room (rho -> 1) is the
  near-uniform one, so this keeps the sweep count low even at rho = 0.999.
- ``jacobi``: plain simultaneous sweeps, for comparison.
- ``gmres``: scipy's restarted GMRES on the same operator.

Stopping rule: with r = E - (I - rho K) B, the error obeys ||e||_inf <= ||r||_inf / (1 - q),
q = max_p rho_p sum_q K[p, q] < 1. We stop when that bound, relative to ||B||_inf, is below the
tolerance: a bound on the error in B, not the raw residual, which near rho = 1 hides a 1/(1-rho)
larger error.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from raytrace.optics.colour import LUMINOUS


@dataclass
class SolveResult:
    """Patch radiosities and how the solve went.

    B : (np, k) float64, lm/m2 (k = 3 for RGB); iterations : sweeps; residual : ||r||_inf / ||B||_inf;
    error_bound : the relative error bound the loop stopped on; converged : bool
    history : per-sweep error bounds
    """

    B: np.ndarray
    iterations: int
    residual: float
    error_bound: float
    converged: bool
    method: str
    seconds: float
    history: list = field(default_factory=list)


def patch_matrix(F, elem_patch, elem_area, visible, n_patches):
    """K (np, np) CSR float64 from element rows F (ne, np); hidden elements take no part."""
    from scipy.sparse import csr_matrix

    w = elem_area * visible
    wsum = np.bincount(elem_patch, weights=w, minlength=n_patches)
    inv = np.divide(1.0, wsum, out=np.zeros(n_patches), where=wsum > 0)
    # weights and F in float32 (F can be gigabytes: no float64 copy of it), K in float64
    P = csr_matrix(((w * inv[elem_patch]).astype(np.float32), (elem_patch, np.arange(len(elem_patch)))),
                   shape=(n_patches, len(elem_patch)))
    K = (P @ F).tocsr().astype(np.float64)
    K.sort_indices()
    return K


@njit(cache=True, inline="always")
def _row(indptr, indices, data, B, i):
    """Row i of K times B, the three channels in one pass over the row."""
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    for k in range(indptr[i], indptr[i + 1]):
        j = indices[k]
        d = data[k]
        s0 += d * B[j, 0]
        s1 += d * B[j, 1]
        s2 += d * B[j, 2]
    return s0, s1, s2


@njit(cache=True)
def _gs_sweep(indptr, indices, data, rho, E, B):
    """One in-place Gauss-Seidel sweep."""
    for i in range(B.shape[0]):
        s0, s1, s2 = _row(indptr, indices, data, B, i)
        B[i, 0] = E[i, 0] + rho[i, 0] * s0
        B[i, 1] = E[i, 1] + rho[i, 1] * s1
        B[i, 2] = E[i, 2] + rho[i, 2] * s2


@njit(cache=True)
def _matvec(indptr, indices, data, B, out):
    """out = K B (single-threaded: on two shared cores a thread pool lost more than it
    gained, benchmarks/solver.py)."""
    for i in range(B.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = _row(indptr, indices, data, B, i)


@njit(cache=True, inline="always")
def _row_dot_k(indptr, indices, data, B, i, s):  # pragma: no cover - compiled
    """s (k,) = row i of K times B (n, k), every channel in one pass over the row."""
    for c in range(B.shape[1]):
        s[c] = 0.0
    for p in range(indptr[i], indptr[i + 1]):
        j = indices[p]
        d = data[p]
        for c in range(B.shape[1]):
            s[c] += d * B[j, c]


@njit(cache=True)
def _gs_sweep_k(indptr, indices, data, rho, E, B, s):
    """One in-place Gauss-Seidel sweep on any number of channels k (B (n, k)): one pass over
    K's rows for all channels (a spectral solve's 2 x bands), ``s`` (k,) scratch."""
    k = B.shape[1]
    for i in range(B.shape[0]):
        _row_dot_k(indptr, indices, data, B, i, s)
        for c in range(k):
            B[i, c] = E[i, c] + rho[i, c] * s[c]


@njit(cache=True)
def _matvec_k(indptr, indices, data, B, out, s):
    """out = K B on any number of channels (B, out (n, k)), ``s`` (k,) scratch."""
    k = B.shape[1]
    for i in range(B.shape[0]):
        _row_dot_k(indptr, indices, data, B, i, s)
        for c in range(k):
            out[i, c] = s[c]


def solve_patches(K, rho, E, area, *, tolerance=1e-4, method="gauss-seidel", max_sweeps=10_000,
                  ambient: bool = True, progress=None) -> SolveResult:
    """Solve (I - rho K) B = E.

    K : (np, np) CSR; rho, E : (np, k) reflectance and emittance (lm/m2), k = 3 (RGB) or any
    channel count (a spectral solve's, swept all at once); area : (np,) m2 (zero for hidden
    patches). Returns a SolveResult (B (np, k)).
    """
    start = time.perf_counter()
    rho = np.ascontiguousarray(rho, dtype=np.float64)
    E = np.ascontiguousarray(E, dtype=np.float64)
    n = K.shape[0]
    indptr = K.indptr.astype(np.int64, copy=False)
    indices = K.indices.astype(np.int32, copy=False)
    data = K.data.astype(np.float64, copy=False)
    rowsum = np.asarray(K.sum(axis=1)).ravel()
    q = float(np.max(rho * rowsum[:, None])) if n else 0.0
    amplification = 1.0 / (1.0 - q) if q < 1.0 else np.inf
    # coarse (ambient) correction: B += c * 1 changes r by -c (1 - rho * rowsum)
    coarse = area[:, None] * (1.0 - rho * rowsum[:, None])
    coarse_den = coarse.sum(axis=0)
    KB = np.zeros_like(E)
    k = E.shape[1]
    # three channels: the RGB kernels (the row's three sums in registers); any other count: the
    # k-channel kernels, one pass over K per sweep for all channels
    scratch = np.zeros(k)

    def matvec(indptr, indices, data, B, out):
        if k == 3:
            _matvec(indptr, indices, data, B, out)
        else:
            _matvec_k(indptr, indices, data, B, out, scratch)

    def sweep(B):
        if k == 3:
            _gs_sweep(indptr, indices, data, rho, E, B)
        else:
            _gs_sweep_k(indptr, indices, data, rho, E, B, scratch)

    def residual(B):
        matvec(indptr, indices, data, B, KB)
        return E + rho * KB - B

    def bound(r, B):
        scale = np.maximum(np.max(np.abs(B), axis=0), 1e-300)
        rel = np.max(np.abs(r), axis=0) / scale
        if np.isfinite(amplification):
            return float(np.max(rel) * amplification), float(np.max(rel))
        return float(np.max(rel)), float(np.max(rel))

    history = []
    if method == "gmres":
        B, its = _gmres(K, rho, E, tolerance / min(amplification, 1e12), max_sweeps)
        r = residual(B)
        err, res = bound(r, B)
        history.append(err)
        return SolveResult(B=B, iterations=its, residual=res, error_bound=err,
                           converged=err <= tolerance, method=method,
                           seconds=time.perf_counter() - start, history=history)

    B = E.copy()
    err, res, it = np.inf, np.inf, 0
    Bnew = np.empty_like(B)
    while it < max_sweeps:
        it += 1
        if method == "jacobi":
            matvec(indptr, indices, data, B, KB)
            np.multiply(rho, KB, out=Bnew)
            Bnew += E
            B, Bnew = Bnew, B
        elif method == "gauss-seidel":
            sweep(B)
        else:
            raise ValueError(f"unknown solver method {method!r}")
        r = residual(B)
        if ambient and method == "gauss-seidel":
            c = np.divide((area[:, None] * r).sum(axis=0), coarse_den,
                          out=np.zeros(k), where=coarse_den > 0)
            B += c
            r -= c * (1.0 - rho * rowsum[:, None])
        err, res = bound(r, B)
        history.append(err)
        if progress is not None:
            progress(it, err)
        if err <= tolerance:
            break
        if not np.all(np.isfinite(B)):
            break
    return SolveResult(B=B, iterations=it, residual=res, error_bound=err,
                       converged=bool(err <= tolerance), method=method,
                       seconds=time.perf_counter() - start, history=history)


def _gmres(K, rho, E, rtol, maxiter):
    from scipy.sparse.linalg import LinearOperator, gmres

    n = K.shape[0]
    B = np.zeros_like(E)
    total = 0
    for c in range(E.shape[1]):
        r = rho[:, c]
        op = LinearOperator((n, n), matvec=lambda x, r=r: x - r * (K @ x), dtype=np.float64)
        count = [0]

        def cb(_, count=count):
            count[0] += 1

        x, _ = gmres(op, E[:, c], x0=E[:, c], rtol=max(rtol, 1e-15), atol=0.0, restart=50,
                     maxiter=maxiter, callback=cb, callback_type="pr_norm")
        B[:, c] = x
        total = max(total, count[0])
    return B, total


def gather_elements(F, B_patch, rho_e, E_e, visible, *, direct=None):
    """Element irradiance H (ne, 3) lux and radiosity (ne, 3) lm/m2 from patch radiosities,
    plus the luminaires' ``direct`` irradiance (ne, 3) where given."""
    H = np.asarray(F @ B_patch)
    if direct is not None:
        H = H + direct
    H[~visible] = 0.0
    return H, E_e + rho_e * H


def energy_balance(area, E, rho, H, B, rowsum, visible, *, direct=None) -> dict:
    """Luminous flux bookkeeping over visible elements, lm (Y of the RGB flux).

    emitted = sum A E + the luminaires' flux landing on surfaces (sum A H_direct); absorbed = sum A (1 - rho) H; escaped = sum A B (1 - rowsum) (light that
    leaves the scene or hits the black back of a one-sided surface); residual = the rest.
    """
    a = (area * visible)[:, None]
    emitted = float((a * E).sum(axis=0) @ LUMINOUS)
    if direct is not None:
        emitted += float((a * direct).sum(axis=0) @ LUMINOUS)
    absorbed = float((a * (1.0 - rho) * H).sum(axis=0) @ LUMINOUS)
    escaped = float((a * B * np.clip(1.0 - rowsum, 0.0, None)[:, None]).sum(axis=0) @ LUMINOUS)
    resid = emitted - absorbed - escaped
    return {"emitted_lm": emitted, "absorbed_lm": absorbed, "escaped_lm": escaped,
            "residual_lm": resid, "relative_residual": resid / emitted if emitted else 0.0}
