"""The luminous opening of a luminaire (`LuminousShape`): its shape and size from the IES or
EULUMDAT header, and its projected area toward a direction, the area a glare rating divides the
intensity by (luminance = I / A_projected, CIE 117).

Frame: the photometric frame of `radiosity.scene.photometry.table` -- length along +x (the
C0-C180 plane), width along +y (C90-C270), height along z (nadir = -z).

Shapes (IES LM-63-2002 section 4.9, Table 1: the signs of width, length and height):

========================  ====================================================================
``"rectangle"``           w > 0, l > 0, h >= 0: a box, bottom ``l x w``, sides of height h
                          (EULUMDAT: length and width of the luminous area, the four heights
                          C0, C90, C180, C270 of its sides)
``"ellipse"``             w < 0, l < 0, h >= 0: a vertical (elliptic) cylinder, diameters
                          |l| along x and |w| along y (a disk where h = 0; circular where
                          |w| = |l|; EULUMDAT: width 0, diameter = length)
``"ellipsoid"``           w < 0, l < 0, h < 0: diameters |l|, |w|, |h| (a sphere where equal)
``"cylinder_x"``          w < 0, l > 0, h < 0: a horizontal cylinder along x, length l,
                          diameters |w| (y) and |h| (z)
``"cylinder_y"``          w > 0, l < 0, h < 0: a horizontal cylinder along y, length w,
                          diameters |l| (x) and |h| (z)
========================  ====================================================================

Projected areas (d a unit direction (dx, dy, dz) in the luminaire frame, the direction from
the luminaire toward the observer; a convex body shows the observer one face of each pair):

* rectangle: l w |dz| + w h_C0 max(dx, 0) + w h_C180 max(-dx, 0) + l h_C90 max(dy, 0)
  + l h_C270 max(-dy, 0)
* ellipse (semi-axes a = |l|/2, b = |w|/2, height h): pi a b |dz| + 2 h sqrt(a^2 dy^2 + b^2 dx^2)
* ellipsoid (semi-axes a, b, c): pi sqrt((b c dx)^2 + (a c dy)^2 + (a b dz)^2)
* cylinder along x (length L, semi-axes b (y), c (z)): pi b c |dx| + 2 L sqrt(b^2 dz^2 + c^2 dy^2)

All lengths in metres, areas in m2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SHAPES = ("rectangle", "ellipse", "ellipsoid", "cylinder_x", "cylinder_y")


@dataclass(frozen=True)
class LuminousShape:
    """A luminous opening, in metres, in the photometric frame (length x, width y, height z).

    kind : one of `SHAPES`
    length, width : float, m (diameters for the round kinds: length along x, width along y;
        for ``cylinder_y`` the width is the cylinder's length)
    heights : (4,) float, m, the heights of the sides facing C0 (+x), C90 (+y), C180 (-x) and
        C270 (-y) for a rectangle; for the round kinds all four are the one height (the
        vertical diameter of an ellipsoid or horizontal cylinder)
    """

    kind: str
    length: float
    width: float
    heights: tuple = (0.0, 0.0, 0.0, 0.0)

    def __post_init__(self):
        if self.kind not in SHAPES:
            raise ValueError(f"kind must be one of {SHAPES}, got {self.kind!r}")
        hs = tuple(float(h) for h in self.heights)
        if len(hs) != 4 or not all(math.isfinite(h) and h >= 0 for h in hs):
            raise ValueError("heights must be 4 finite non-negative lengths")
        if not (math.isfinite(self.length) and math.isfinite(self.width)
                and self.length >= 0 and self.width >= 0):
            raise ValueError("length and width must be finite and non-negative")
        object.__setattr__(self, "length", float(self.length))
        object.__setattr__(self, "width", float(self.width))
        object.__setattr__(self, "heights", hs)

    @classmethod
    def rectangle(cls, length: float, width: float, height: float = 0.0) -> "LuminousShape":
        """A flat (height 0) or box-shaped opening ``length`` (x) by ``width`` (y), m."""
        return cls("rectangle", length, width, (height,) * 4)

    def projected_area(self, directions) -> np.ndarray:
        """Area seen from each direction, m2.

        directions : (m, 3) float64 directions in the luminaire frame (normalised here),
            from the luminaire toward the observer. Returns (m,) float64, m2.
        """
        d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
        d = d / np.maximum(np.linalg.norm(d, axis=1), 1e-300)[:, None]
        dx, dy, dz = d[:, 0], d[:, 1], d[:, 2]
        l, w = self.length, self.width
        h0, h90, h180, h270 = self.heights
        if self.kind == "rectangle":
            return (l * w * np.abs(dz) + w * (h0 * np.maximum(dx, 0) + h180 * np.maximum(-dx, 0))
                    + l * (h90 * np.maximum(dy, 0) + h270 * np.maximum(-dy, 0)))
        a, b, h = 0.5 * l, 0.5 * w, h0
        if self.kind == "ellipse":
            return math.pi * a * b * np.abs(dz) + 2.0 * h * np.sqrt(a * a * dy * dy + b * b * dx * dx)
        c = 0.5 * h
        if self.kind == "ellipsoid":
            return math.pi * np.sqrt((b * c * dx) ** 2 + (a * c * dy) ** 2 + (a * b * dz) ** 2)
        if self.kind == "cylinder_x":
            return math.pi * b * c * np.abs(dx) + 2.0 * l * np.sqrt(b * b * dz * dz + c * c * dy * dy)
        # cylinder_y: length w along y, diameters l (x) and h (z)
        return math.pi * a * c * np.abs(dy) + 2.0 * w * np.sqrt(a * a * dz * dz + c * c * dx * dx)


def ies_shape(width: float, length: float, height: float) -> LuminousShape | None:
    """The shape the signs of an IES file's luminous width, length and height give (in metres
    already); None for a point (all 0) or a combination LM-63 does not define."""
    w, l, h = float(width), float(length), float(height)
    if w == 0 and l == 0 and h == 0:
        return None
    if w >= 0 and l >= 0 and h >= 0:
        if w == 0 or l == 0:  # a vertical luminous face only: a side of height h
            return LuminousShape("rectangle", l, w, (h,) * 4) if h > 0 else None
        return LuminousShape.rectangle(l, w, h)
    if w < 0 and l < 0 and h >= 0:
        return LuminousShape("ellipse", -l, -w, (h,) * 4)
    if w < 0 and l < 0 and h < 0:
        return LuminousShape("ellipsoid", -l, -w, (-h,) * 4)
    if w < 0 and l > 0 and h < 0:
        return LuminousShape("cylinder_x", l, -w, (-h,) * 4)
    if w > 0 and l < 0 and h < 0:
        return LuminousShape("cylinder_y", -l, w, (-h,) * 4)
    return None


def ldt_shape(length: float, width: float, heights) -> LuminousShape | None:
    """The luminous area of a EULUMDAT header (lines 16-21, in metres already): length (x) or
    diameter, width (y; 0 for a round area), heights of the sides at C0, C90, C180, C270.
    None where the area is 0 (no luminous dimensions)."""
    l, w = float(length), float(width)
    hs = tuple(max(0.0, float(x)) for x in heights)
    if l <= 0:
        return None
    if w <= 0:  # round: diameter l, side height the mean of the four
        return LuminousShape("ellipse", l, l, (sum(hs) / 4.0,) * 4)
    return LuminousShape("rectangle", l, w, hs)
