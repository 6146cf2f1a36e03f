"""Melanopic EDI and DER at sensor points (CIE S 026:2018) and the WELL v2 L03 check.

At each point the spectral scene's channels (`radiosity.transport.points.PointLight.channels`)
give the melanopic equivalent daylight (D65) illuminance EDI (lux, the sum of the melanopic
channels) and the luminous value E_v (the luminous channels); the melanopic daylight efficacy
ratio is DER = EDI / E_v (`raytrace.optics.spectral`: D65 has DER 1, illuminant A 0.4958). Grid
CSVs gain ``melanopic_edi`` and ``melanopic_der``; report.json ``melanopic`` per grid: the
statistics and, where the grid gives ``melanopic_edi`` (a threshold, lux), which points reach
it (``passing``: row numbers of the CSV, from 0) and whether ``melanopic_share`` of them do.
"""

from __future__ import annotations

import numpy as np

from raytrace.optics.spectral import channel_totals


def edi_der(channels: np.ndarray, bands: int) -> tuple[np.ndarray, np.ndarray]:
    """(EDI (k,) lux, DER (k,)) of channel values (k, 2 bands); DER 0 where there is no light."""
    lum, mel = channel_totals(channels, bands)
    der = np.divide(mel, lum, out=np.zeros_like(mel), where=lum > 0)
    return mel, der


def melanopic_stats(grid, edi: np.ndarray, der: np.ndarray, *, kind: str = "plane") -> dict:
    """report.json ``melanopic.NAME``."""
    if len(edi) == 0:
        out = {"EDI_avg": 0.0, "EDI_min": 0.0, "EDI_max": 0.0, "DER_avg": 0.0, "DER_min": 0.0, "DER_max": 0.0,
               "points": 0}
    else:
        out = {"EDI_avg": float(edi.mean()), "EDI_min": float(edi.min()), "EDI_max": float(edi.max()),
               "DER_avg": float(der.mean()), "DER_min": float(der.min()), "DER_max": float(der.max()),
               "points": int(len(edi))}
    out["kind"] = kind
    threshold = getattr(grid, "melanopic_edi", None)
    if threshold is not None:
        ok = edi >= threshold
        share = float(ok.mean()) if len(edi) else 0.0
        out.update({"threshold": float(threshold), "share_required": float(grid.melanopic_share),
                    "points_passing": int(ok.sum()), "share_passing": share,
                    "passing": np.nonzero(ok)[0].tolist(),
                    "pass": bool(len(edi) > 0 and share >= grid.melanopic_share - 1e-12),
                    "standard": "WELL v2 L03: melanopic EDI at the eye, vertical"})
    return out
