"""The candela table of a luminaire (`Photometry`): bilinear interpolation in both angles
and the exact integral of that interpolant for the total flux.

Frame (photometric type C, the frame of `Photometry`):
    gamma: polar angle from the nadir, which is -z of the luminaire (its aim), 0..180 deg.
    C: azimuth from the luminaire's +x axis (its length, the C0-C180 plane), counter-clockwise
    seen from above, so C = 90 is +y. Direction: (sin g cos C, sin g sin C, -cos g).

The table is expanded by symmetry to the full 0..360 deg of azimuth (see
radiosity.scene.photometry.symmetry); vertical angles may cover any part of 0..180 (usually
0..90, 90..180 or 0..180); outside the table the intensity is 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

#: two angles in a file closer than this (deg) are the same angle (symmetry planes, images)
ANGLE_TOL_DEG = 1e-6
#: query angles this far (deg) outside the gamma range of a table still get its edge value
EDGE_TOL_DEG = 1e-9


@dataclass(frozen=True, eq=False)
class Photometry:
    """Candela table of a luminaire, in the luminaire's own frame.

    Frame: photometric type C -- polar angle gamma from the nadir (down = -z of the
    luminaire, its aim direction), 0..180 deg; azimuth C from the luminaire's +x axis
    counter-clockwise seen from above, 0..360 deg. Type B files are converted to this C
    frame at load time (resampled onto a C/gamma grid, see the module docstring).

    Attributes
    ----------
    vertical_deg : ndarray, shape (nv,)
        gamma angles, deg, strictly ascending, within 0..180, nv >= 2. The table need not
        cover 0..180: outside its range the intensity is 0 cd.
    horizontal_deg : ndarray, shape (nh,)
        C angles, deg, strictly ascending from 0 to 360 inclusive (the 360 row equals the
        0 row for files read here), nh >= 2; symmetry already expanded.
    candela : ndarray, shape (nh, nv), float64
        Intensity, cd, already multiplied by the file's multiplier and ballast factors;
        as measured, with the luminaire aimed at the nadir (no tilt factor applied:
        `mounted` applies the factor of a luminaire's actual mounting).
    lumens : float
        Luminaire flux the file's header states, lm (see the module docstring for IES and
        EULUMDAT); NaN for IES absolute photometry (lumens per lamp = -1).
    source : str
        The file path, for messages.
    tilt : radiosity.scene.photometry.tilt.Tilt or None
        IES TILT=INCLUDE / TILT=<file> data not yet applied, else None.
    luminous : radiosity.scene.photometry.luminous.LuminousShape or None
        The luminous opening from the file's header (IES luminous width, length, height;
        EULUMDAT luminous area), metres; None where the file gives none (all zero).

    The arrays are stored as read-only float64 copies.
    """

    vertical_deg: np.ndarray
    horizontal_deg: np.ndarray
    candela: np.ndarray
    lumens: float
    source: str = "<table>"
    tilt: object = None  # Tilt | None
    luminous: object = None  # LuminousShape | None

    def __post_init__(self):
        v = frozen_array(self.vertical_deg)
        h = frozen_array(self.horizontal_deg)
        cd = frozen_array(self.candela)
        if v.ndim != 1 or v.size < 2 or np.any(np.diff(v) <= 0):
            raise ValueError("vertical_deg must be 1-D, strictly ascending, with >= 2 angles")
        if v[0] < -EDGE_TOL_DEG or v[-1] > 180.0 + EDGE_TOL_DEG:
            raise ValueError("vertical_deg must lie within 0..180")
        if h.ndim != 1 or h.size < 2 or np.any(np.diff(h) <= 0):
            raise ValueError("horizontal_deg must be 1-D, strictly ascending, with >= 2 angles")
        if abs(h[0]) > ANGLE_TOL_DEG or abs(h[-1] - 360.0) > ANGLE_TOL_DEG:
            raise ValueError("horizontal_deg must run from 0 to 360 inclusive")
        if cd.shape != (h.size, v.size):
            raise ValueError(f"candela must have shape (nh, nv) = {(h.size, v.size)}, got {cd.shape}")
        if not np.all(np.isfinite(cd)) or np.any(cd < 0):
            raise ValueError("candela must be finite and non-negative")
        tilt = self.tilt
        if self.luminous is not None and not hasattr(self.luminous, "projected_area"):
            raise ValueError("luminous must be a radiosity.scene.photometry.luminous.LuminousShape or None")
        if tilt is not None and not hasattr(tilt, "factor_for"):
            raise ValueError("tilt must be a radiosity.scene.photometry.tilt.Tilt or None")
        object.__setattr__(self, "vertical_deg", v)
        object.__setattr__(self, "horizontal_deg", h)
        object.__setattr__(self, "candela", cd)
        object.__setattr__(self, "lumens", float(self.lumens) if self.lumens is not None else math.nan)
        object.__setattr__(self, "source", str(self.source))
        object.__setattr__(self, "tilt", tilt)

    def __repr__(self) -> str:
        v, h = self.vertical_deg, self.horizontal_deg
        return (
            f"Photometry(source={self.source!r}, gamma {v[0]:g}..{v[-1]:g} deg x {v.size}, "
            f"C {h[0]:g}..{h[-1]:g} deg x {h.size}, max {self.candela.max():.6g} cd, "
            f"lumens={self.lumens:.6g}, tilt={'yes' if self.tilt is not None else 'no'})"
        )

    def mounted(self, frame, up=(0.0, 0.0, 1.0)) -> "Photometry":
        """The table as a luminaire mounted with ``frame`` emits it: every candela value times
        the tilt factor of that mounting (`Tilt.factor_for`; the rule per lamp-to-luminaire
        geometry is in radiosity.scene.photometry.tilt).

        frame : (3, 3) rows x, y, z of the luminaire in world coordinates (z = -aim)
        up : (3,) the scene's up vector
        Returns self when there are no tilt data, else a Photometry with ``tilt`` None.
        """
        if self.tilt is None:
            return self
        f = self.tilt.factor_for(frame, up)
        return replace(self, candela=self.candela * f, tilt=None)

    def intensity(self, gamma_rad, c_rad) -> np.ndarray:
        """Bilinear interpolation of the candela table.

        Parameters
        ----------
        gamma_rad, c_rad : array_like, broadcastable to one shape S
            Polar angle from the nadir and azimuth, radians. C is periodic (any value);
            gamma outside the table's range gives 0.

        Returns
        -------
        ndarray, shape S, cd (NaN where an input is NaN).
        """
        g = np.degrees(np.asarray(gamma_rad, dtype=float))
        c = np.degrees(np.asarray(c_rad, dtype=float))
        g, c = np.broadcast_arrays(g, c)
        c = np.clip(np.mod(c, 360.0), 0.0, 360.0)
        return bilinear(self.horizontal_deg, self.vertical_deg, self.candela, c, g)

    def intensity_dir(self, directions) -> np.ndarray:
        """Intensity toward directions in the luminaire frame.

        Parameters
        ----------
        directions : array_like, shape (n, 3) (or (..., 3))
            Direction vectors (normalised here; must be non-zero). Nadir = (0, 0, -1),
            C = 0 along +x, C = 90 along +y.

        Returns
        -------
        ndarray, shape (n,) (or (...)), cd.
        """
        d = np.asarray(directions, dtype=float)
        if d.shape[-1] != 3:
            raise ValueError(f"directions must have shape (n, 3), got {d.shape}")
        x, y, z = d[..., 0], d[..., 1], d[..., 2]
        rho = np.hypot(x, y)
        if np.any((rho == 0) & (z == 0)):
            raise ValueError("zero-length direction vector")
        gamma = np.arctan2(rho, -z)  # accurate near the poles, unlike arccos
        c = np.arctan2(y, x)
        return self.intensity(gamma, c)

    def flux(self) -> float:
        """Total flux, lm: the exact integral over the sphere of the bilinear interpolant.

        Integral of I(C, gamma) sin(gamma) dgamma dC: trapezoid weights in C (exact for a
        piecewise-linear function) times the exact integral of the piecewise-linear gamma
        profile against sin(gamma). Zero outside the table's gamma range.
        """
        wc, wg = sphere_weights(self.horizontal_deg, self.vertical_deg)
        return float(wc @ self.candela @ wg)


def frozen_array(a) -> np.ndarray:
    out = np.array(a, dtype=np.float64, copy=True)
    out.setflags(write=False)
    return out


def sphere_weights(h_deg: np.ndarray, v_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weights (nh,), (nv,) with flux = wc @ candela @ wg exactly for the bilinear interpolant.

    wc: trapezoid weights of the C grid, rad. wg: for each gamma interval [g0, g1] of width h,
    the hat functions integrate against sin g to
    left  = cos g0 - (sin g1 - sin g0) / h,   right = (sin g1 - sin g0) / h - cos g1.
    """
    c = np.radians(h_deg)
    dc = np.diff(c)
    wc = np.zeros_like(c)
    wc[:-1] += 0.5 * dc
    wc[1:] += 0.5 * dc
    g = np.radians(v_deg)
    g0, g1 = g[:-1], g[1:]
    mean_cos = (np.sin(g1) - np.sin(g0)) / (g1 - g0)
    wg = np.zeros_like(g)
    wg[:-1] += np.cos(g0) - mean_cos
    wg[1:] += mean_cos - np.cos(g1)
    return wc, wg


def bilinear(xg, yg, table, x, y) -> np.ndarray:
    """Bilinear interpolation of ``table`` (len(xg), len(yg)) at points (x, y) of one shape.

    Points outside the grid's y range (beyond EDGE_TOL_DEG) or x range give 0; NaN gives NaN.
    Exact (bit for bit) at grid nodes.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    inside = (
        (x >= xg[0] - EDGE_TOL_DEG)
        & (x <= xg[-1] + EDGE_TOL_DEG)
        & (y >= yg[0] - EDGE_TOL_DEG)
        & (y <= yg[-1] + EDGE_TOL_DEG)
    )
    xc = np.clip(x, xg[0], xg[-1])
    yc = np.clip(y, yg[0], yg[-1])
    i = np.clip(np.searchsorted(xg, xc, side="right") - 1, 0, len(xg) - 2)
    j = np.clip(np.searchsorted(yg, yc, side="right") - 1, 0, len(yg) - 2)
    s = (xc - xg[i]) / (xg[i + 1] - xg[i])
    t = (yc - yg[j]) / (yg[j + 1] - yg[j])
    val = (
        table[i, j] * ((1.0 - s) * (1.0 - t))
        + table[i + 1, j] * (s * (1.0 - t))
        + table[i, j + 1] * ((1.0 - s) * t)
        + table[i + 1, j + 1] * (s * t)
    )
    val = np.where(inside, val, 0.0)
    return np.where(np.isnan(x) | np.isnan(y), np.nan, val)


