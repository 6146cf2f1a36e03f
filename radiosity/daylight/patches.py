"""Sky subdivisions: Tregenza's 145 patches and Reinhart's finer MF:n subdivisions.

Reinhart's scheme (the one Radiance's reinhart.cal and gendaymtx -m use) splits Tregenza's
seven altitude bands of 12 degrees into ``mf`` bands each, altitude width
90 / (7 mf + 0.5) degrees, with ``mf`` times Tregenza's 30, 30, 24, 24, 18, 12, 6 patches per
band, under one polar cap of half a band's width: 144 mf^2 + 1 patches (145, 577, 2305 for
mf = 1, 2, 4).

Frame: directions in a local frame with x east, y north, z up. Within a band, patch j spans
azimuths [(j - 1/2), (j + 1/2)) times 360 / n degrees, measured from north toward east, so the
first patch of each band is centred on north. Patches run band by band from the horizon up; the
cap is the last patch.

Solid angles are exact: a band patch between altitudes a0 and a1 subtends
(sin a1 - sin a0) 2 pi / n sr, the cap 2 pi (1 - sin a0); they sum to 2 pi.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TREGENZA_BANDS = (30, 30, 24, 24, 18, 12, 6)


@dataclass(frozen=True)
class SkyPatches:
    """A Reinhart MF:``mf`` subdivision of the upper hemisphere (mf = 1: Tregenza's).

    band_lo, band_hi : (nb,) float64, band altitude limits in radians (the cap is the last band)
    band_count : (nb,) int64, patches per band; band_start : (nb,) first patch index of a band
    directions : (n, 3) float64, unit patch centres (x east, y north, z up)
    solid_angle : (n,) float64, sr
    """

    mf: int
    band_lo: np.ndarray
    band_hi: np.ndarray
    band_count: np.ndarray
    band_start: np.ndarray
    directions: np.ndarray
    solid_angle: np.ndarray

    @property
    def n(self) -> int:
        return len(self.solid_angle)

    def index(self, dirs) -> np.ndarray:
        """(m,) int64 patch of each unit direction (m, 3) (local frame); -1 at or below the horizon."""
        d = np.asarray(dirs, dtype=np.float64)
        alt = np.arcsin(np.clip(d[:, 2], -1.0, 1.0))
        band = np.clip(np.searchsorted(self.band_hi, alt, side="right"), 0, len(self.band_hi) - 1)
        n = self.band_count[band]
        az = np.mod(np.arctan2(d[:, 0], d[:, 1]), 2.0 * np.pi)  # from north toward east
        j = np.floor(az / (2.0 * np.pi) * n + 0.5).astype(np.int64) % n
        return np.where(d[:, 2] > 0, self.band_start[band] + j, -1)

    def samples(self, per_side: int) -> np.ndarray:
        """(n, per_side^2, 3) directions at the centres of equal-solid-angle cells of each patch
        (cells even in sin(altitude) and azimuth): a patch's average of a function is the mean
        over its cells."""
        k = per_side
        f = (np.arange(k) + 0.5) / k
        out = np.empty((self.n, k * k, 3))
        for b in range(len(self.band_count)):
            n, s0 = int(self.band_count[b]), int(self.band_start[b])
            lo, hi = np.sin(self.band_lo[b]), np.sin(self.band_hi[b])
            z = lo + (hi - lo) * f  # (k,)
            j = np.arange(n)[:, None] + f[None, :] - 0.5  # (n, k) fractional azimuth index
            az = j * 2.0 * np.pi / n
            zz = np.broadcast_to(z[None, None, :], (n, k, k))
            aa = np.broadcast_to(az[:, :, None], (n, k, k))
            r = np.sqrt(1.0 - zz * zz)
            cell = np.stack([r * np.sin(aa), r * np.cos(aa), zz], axis=-1).reshape(n, k * k, 3)
            out[s0:s0 + n] = cell
        return out

    def nearest(self, dirs, count: int = 3):
        """The ``count`` patches nearest each unit direction (m, 3) and weights summing to 1,
        inversely proportional to the angle to each centre: ((m, count) int64, (m, count))."""
        d = np.asarray(dirs, dtype=np.float64)
        cos = d @ self.directions.T
        idx = np.argsort(-cos, axis=1)[:, :count]
        ang = np.arccos(np.clip(np.take_along_axis(cos, idx, axis=1), -1.0, 1.0))
        w = 1.0 / np.maximum(ang, 1e-4)
        return idx, w / w.sum(axis=1, keepdims=True)


def reinhart(mf: int = 1) -> SkyPatches:
    """The Reinhart MF:``mf`` subdivision (mf = 1: Tregenza's 145 patches)."""
    if mf < 1 or int(mf) != mf:
        raise ValueError(f"the subdivision must be a positive whole number, got {mf!r}")
    mf = int(mf)
    width = np.radians(90.0 / (7 * mf + 0.5))
    nb = 7 * mf
    lo = np.arange(nb + 1) * width
    hi = np.append(lo[1:nb + 1], np.pi / 2)
    count = np.array([mf * TREGENZA_BANDS[r // mf] for r in range(nb)] + [1], dtype=np.int64)
    start = np.concatenate([[0], np.cumsum(count)[:-1]]).astype(np.int64)
    dirs, omega = [], []
    for b in range(nb + 1):
        n = int(count[b])
        if b == nb:
            dirs.append(np.array([[0.0, 0.0, 1.0]]))
            omega.append(np.array([2.0 * np.pi * (1.0 - np.sin(lo[b]))]))
            continue
        alt = 0.5 * (lo[b] + hi[b])
        az = np.arange(n) * 2.0 * np.pi / n
        dirs.append(np.stack([np.cos(alt) * np.sin(az), np.cos(alt) * np.cos(az),
                              np.full(n, np.sin(alt))], axis=1))
        omega.append(np.full(n, (np.sin(hi[b]) - np.sin(lo[b])) * 2.0 * np.pi / n))
    return SkyPatches(mf=mf, band_lo=lo, band_hi=hi, band_count=count, band_start=start,
                      directions=np.concatenate(dirs), solid_angle=np.concatenate(omega))


def tregenza() -> SkyPatches:
    """Tregenza's 145 patches."""
    return reinhart(1)
