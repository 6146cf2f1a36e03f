"""The radiosity solve on any number of channels (radiosity.transport.solve: the k-channel
Gauss-Seidel kernel a spectral solve sweeps all its channels with): against a dense direct solve
of each channel, and against the same channels three at a time through the RGB kernel."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import random as sparse_random

from radiosity.transport import system
from radiosity.transport.solve import solve_patches


def _system(n=300, k=7, seed=3):
    """A patch system like a room's: K >= 0 sparse with row sums 0.6..0.99, rho in [0, 0.95),
    emittance on a few patches."""
    rng = np.random.default_rng(seed)
    K = sparse_random(n, n, density=0.08, random_state=seed, format="csr")
    K.setdiag(0.0)
    K.eliminate_zeros()
    rows = np.asarray(K.sum(axis=1)).ravel()
    K = (K.multiply((rng.uniform(0.6, 0.99, n) / np.maximum(rows, 1e-12))[:, None])).tocsr()
    K.sort_indices()
    rho = rng.uniform(0.0, 0.95, (n, k))
    E = np.where(rng.random((n, 1)) < 0.05, rng.uniform(100, 1000, (n, k)), 0.0)
    return K, rho, E, rng.uniform(0.1, 1.0, n)


@pytest.mark.parametrize("k", [1, 2, 7, 32])
def test_k_channels_against_a_dense_solve(k):
    """Each channel's B within the solve's own error bound of (I - rho K)^-1 E (tolerance 1e-9;
    the bound is on max |error| / max |B|)."""
    K, rho, E, area = _system(k=k)
    res = solve_patches(K, rho, E, area, tolerance=1e-9)
    assert res.converged and res.B.shape == E.shape
    dense = K.toarray()
    for c in range(k):
        want = np.linalg.solve(np.eye(K.shape[0]) - rho[:, c:c + 1] * dense, E[:, c])
        assert np.max(np.abs(res.B[:, c] - want)) <= 1e-9 * np.max(np.abs(want))


def test_all_at_once_equals_three_at_a_time():
    """Six channels swept together against two triples through the RGB kernel: channels do not
    mix, so where both stop at the same sweep the results are the same to the last bit, and
    always within the tolerance; the spectral solve's wrapper splits and pads as asked."""
    K, rho, E, area = _system(k=6)
    together = solve_patches(K, rho, E, area, tolerance=1e-6)
    parts = [solve_patches(K, np.ascontiguousarray(rho[:, s:s + 3]), np.ascontiguousarray(E[:, s:s + 3]), area,
                           tolerance=1e-6) for s in (0, 3)]
    triples = np.concatenate([p.B for p in parts], axis=1)
    assert together.iterations == max(p.iterations for p in parts)
    for p, s in zip(parts, (0, 3)):
        if p.iterations == together.iterations:
            assert np.array_equal(together.B[:, s:s + 3], p.B)
    assert np.max(np.abs(together.B - triples)) <= 2e-6 * np.max(np.abs(triples))

    calls = []

    def solve(direct, r, e, ed):
        calls.append(direct.shape[1])
        res = solve_patches(K, r, e + direct, area, tolerance=1e-9)
        return res, res.B, res.B

    rho7, E7 = np.concatenate([rho, rho[:, :1]], axis=1), np.concatenate([E, E[:, :1]], axis=1)
    H_all, _, sweeps_all = system.solve_channels(solve, np.zeros_like(E7), rho7, E7)
    H_three, _, sweeps_three = system.solve_channels(solve, np.zeros_like(E7), rho7, E7, per_call=3)
    assert calls == [7, 3, 3, 3] and len(sweeps_all) == 1 and len(sweeps_three) == 3
    assert H_all.shape == H_three.shape == (K.shape[0], 7)
    assert np.max(np.abs(H_all - H_three)) <= 2e-9 * np.max(np.abs(H_three))
