"""What the walkthrough shows: display colours through the one tone curve
(`raytrace.optics.tonemap`), its automatic exposure over the visible elements, and the range of
the false-colour luminance scale."""

from __future__ import annotations

import numpy as np

from radiosity.scene.errors import InputError
from radiosity.results.export import solution_exposure
from radiosity.results.solution import Solution
from raytrace.optics import tonemap

#: tone curves: "clip" (as the glTF/PLY colours) or "reinhard"
TONE_CURVES = tonemap.CURVES
#: extended Reinhard: the exposure-scaled luminance that maps to display white (fixed, so that
#: an exposure change moves every colour the same way)
REINHARD_WHITE = 4.0
#: false colour: colour map, and the dynamic range shown (decades below the brightest
#: non-emitting element; darker is drawn in the lowest colour)
FALSE_COLOR_CMAP = "turbo"
FALSE_COLOR_DECADES = 3.0


def auto_exposure(sol: Solution) -> float:
    """The automatic exposure (1 / (cd/m2)): the glTF / PLY colours' one,
    `radiosity.results.export.solution_exposure` (the 95th percentile of the visible elements'
    luminance shown at 0.8)."""
    return solution_exposure(sol)


def display_codes(linear: np.ndarray, exposure: float, tone: str = "clip") -> np.ndarray:
    """(..., 3) uint8 sRGB display colours of linear values (..., 3) cd/m2 per channel
    (radiosity / pi) at ``exposure`` 1 / (cd/m2), by `raytrace.optics.tonemap.tone_map_srgb8`
    with the curve ``tone`` (one of TONE_CURVES; Reinhard's white at REINHARD_WHITE)."""
    if tone not in TONE_CURVES:
        raise InputError(None, "tone", f"unknown tone curve '{tone}' (use one of {', '.join(TONE_CURVES)})")
    return tonemap.tone_map_srgb8(linear, exposure, curve=tone, white=REINHARD_WHITE)


def false_color_range(sol: Solution) -> tuple[float, float]:
    """(lo, hi) cd/m2 of the false-colour scale: the brightest visible non-emitting element, and
    FALSE_COLOR_DECADES below it (or the darkest lit element, if that is brighter)."""
    lum = sol.luminance
    ok = ~sol.hidden & ~np.any(sol.emittance > 0, axis=1) & (lum > 0)
    if not ok.any():
        ok = ~sol.hidden & (lum > 0)
    if not ok.any():
        return 1e-3, 1.0
    hi = float(lum[ok].max())
    lo = max(float(lum[ok].min()), hi * 10.0 ** -FALSE_COLOR_DECADES)
    if not lo < hi:
        lo = hi / 10.0
    return lo, hi
