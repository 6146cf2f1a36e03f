"""A homogeneous participating medium (haze, fog, smoke) in an optional axis-aligned box: its
optical laws for the volume render and the volume photon map (Jensen and Christensen 1998).

* Coefficients per metre and per RGB channel: absorption ``sigma_a``, scattering ``sigma_s``,
  extinction ``sigma_t = sigma_a + sigma_s``, single-scattering ``albedo = sigma_s / sigma_t``.
* Beer-Lambert: a segment of length ``t`` from ``o`` along unit ``d`` has transmittance
  ``exp(-sigma_t s)``, ``s`` the length of the segment inside the box (the whole segment
  without a box).
* Free flights (`sample_flight`) are sampled with one scalar coefficient for all channels,
  ``sigma_bar`` = the luminous value of ``sigma_t`` (Y = 0.2126 R + 0.7152 G + 0.0722 B), pdf
  ``sigma_bar exp(-sigma_bar s)`` inside the box. The per-channel weight of the sample makes the
  estimate exact for a coloured medium: ``sigma_s exp(-sigma_t s) / (sigma_bar exp(-sigma_bar s))``
  at a scattering event, ``exp(-sigma_t s) / exp(-sigma_bar s)`` for a flight that passes; for a
  grey medium these are ``albedo`` and 1.
* Henyey-Greenstein phase function of asymmetry ``g`` in (-1, 1):
  ``p(cos) = (1 - g^2) / (4 pi (1 + g^2 - 2 g cos)^(3/2))`` 1/sr, ``cos`` the cosine between the
  direction the light travelled and the direction it leaves in (g > 0: forward scattering); its
  mean cosine is g and it integrates to 1 over the sphere.

This module imports nothing from `radiosity`. Units: metres, 1/m, 1/sr.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .optics.colour import LUMINOUS
from .optics.frame import frame_from_normal

#: below this |g| the Henyey-Greenstein sampling uses the isotropic formula (its exact limit)
ISOTROPIC_G = 1e-4


def _rgb(v) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    return np.full(3, float(a)) if a.ndim == 0 else a.reshape(3).copy()


def box_span(origins, dirs, lo, hi, t) -> tuple[np.ndarray, np.ndarray]:
    """(t0 (n,), t1 (n,)) metres: the part [t0, t1] of each segment [0, t] (origins (n, 3) m,
    unit dirs (n, 3), t (n,) m, inf allowed) inside the axis-aligned box [lo, hi] (slab test);
    t1 <= t0 where the segment misses the box."""
    o = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
    d = np.asarray(dirs, dtype=np.float64).reshape(-1, 3)
    t = np.broadcast_to(np.asarray(t, dtype=np.float64), (len(o),))
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        a = (lo[None] - o) * inv
        b = (hi[None] - o) * inv
    near = np.where(np.isnan(a), -np.inf, np.minimum(a, b))
    far = np.where(np.isnan(b), np.inf, np.maximum(a, b))
    # a direction component of 0 with the origin outside that slab: never inside
    outside = (d == 0) & ((o < lo[None]) | (o > hi[None]))
    t0 = np.maximum(near.max(axis=1), 0.0)
    t1 = np.minimum(far.min(axis=1), t)
    return t0, np.where(outside.any(axis=1), t0, t1)


def miss_distance(origins, dirs, t, lo, hi) -> np.ndarray:
    """(n,) metres: t, with each miss (inf) replaced by where the ray leaves the box [lo, hi]
    (the scene's bounds: an unbounded medium ends there), 0 for a miss from outside it."""
    t = np.asarray(t, dtype=np.float64).copy()
    miss = ~np.isfinite(t)
    if np.any(miss):
        t0, t1 = box_span(np.asarray(origins)[miss], np.asarray(dirs)[miss], lo, hi, np.inf)
        t[miss] = np.where(t1 > t0, t1, 0.0)
    return t


@dataclass(frozen=True)
class Medium:
    """A homogeneous medium (see the module docstring).

    sigma_a, sigma_s : (3,) float64 per metre (scalars broadcast), >= 0
    g : float in (-1, 1), the Henyey-Greenstein asymmetry
    box : None (everywhere) or (lo (3,), hi (3,)) metres, the axis-aligned box it fills
    """

    sigma_a: np.ndarray
    sigma_s: np.ndarray
    g: float = 0.0
    box: tuple | None = field(default=None)

    def __post_init__(self):
        a, s = _rgb(self.sigma_a), _rgb(self.sigma_s)
        if np.any(a < 0) or np.any(s < 0) or not np.all(np.isfinite(a + s)):
            raise ValueError("sigma_a and sigma_s must be finite and >= 0")
        if not -1.0 < float(self.g) < 1.0:
            raise ValueError(f"g must be in (-1, 1), got {self.g}")
        object.__setattr__(self, "sigma_a", a)
        object.__setattr__(self, "sigma_s", s)
        object.__setattr__(self, "g", float(self.g))
        if self.box is not None:
            lo, hi = (np.asarray(v, dtype=np.float64).reshape(3) for v in self.box)
            if not np.all(lo < hi):
                raise ValueError("box min must be below box max on every axis")
            object.__setattr__(self, "box", (lo, hi))

    # -----------------------------------------------------------------------------------------
    # coefficients

    @property
    def sigma_t(self) -> np.ndarray:
        """(3,) extinction per metre."""
        return self.sigma_a + self.sigma_s

    @property
    def albedo(self) -> np.ndarray:
        """(3,) single-scattering albedo sigma_s / sigma_t (0 where sigma_t = 0)."""
        st = self.sigma_t
        return np.where(st > 0, self.sigma_s / np.where(st > 0, st, 1.0), 0.0)

    @property
    def sigma_bar(self) -> float:
        """Per metre: the scalar coefficient free flights are sampled with (luminous sigma_t;
        the largest channel where that is 0)."""
        y = float(self.sigma_t @ LUMINOUS)
        return y if y > 0 else float(self.sigma_t.max())

    @property
    def scatters(self) -> bool:
        return bool(np.any(self.sigma_s > 0))

    # -----------------------------------------------------------------------------------------
    # geometry: the part of a segment inside the box

    def span(self, origins, dirs, t) -> tuple[np.ndarray, np.ndarray]:
        """(t0 (n,), t1 (n,)) metres: the part [t0, t1] of each segment [0, t] (origins (n, 3),
        unit dirs (n, 3), t (n,), inf allowed) inside the box; t1 <= t0 where the segment misses
        it. Without a box: (0, t)."""
        o = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
        t = np.broadcast_to(np.asarray(t, dtype=np.float64), (len(o),))
        if self.box is None:
            return np.zeros(len(o)), t.copy()
        return box_span(o, dirs, self.box[0], self.box[1], t)

    def inside_length(self, origins, dirs, t) -> np.ndarray:
        """(n,) metres of each segment [0, t] inside the box."""
        t0, t1 = self.span(origins, dirs, t)
        return np.maximum(t1 - t0, 0.0)

    # -----------------------------------------------------------------------------------------
    # the laws

    def transmittance(self, origins, dirs, t) -> np.ndarray:
        """(n, 3) Beer-Lambert transmittance exp(-sigma_t s) of the segments [0, t] (origins
        (n, 3) m, unit dirs (n, 3), t (n,) m), s the length inside the box."""
        s = self.inside_length(origins, dirs, t)
        with np.errstate(invalid="ignore"):
            tau = s[:, None] * self.sigma_t[None, :]
        return np.exp(-np.where(np.isnan(tau), 0.0, tau))

    def sample_flight(self, origins, dirs, t_max, rng: np.random.Generator):
        """A free flight along each segment [0, t_max] (t_max (n,) m, inf allowed).

        Returns t (n,) metres (the scattering point, or t_max where the flight passes),
        scattered (n,) bool, and the weight (n, 3) of the sample (see the module docstring:
        ``albedo`` at a grey scattering event, 1 for a grey flight that passes)."""
        o = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
        t_max = np.broadcast_to(np.asarray(t_max, dtype=np.float64), (len(o),)).copy()
        t0, t1 = self.span(o, dirs, t_max)
        length = np.maximum(t1 - t0, 0.0)
        sb = self.sigma_bar
        s = -np.log1p(-rng.random(len(o))) / sb if sb > 0 else np.full(len(o), np.inf)
        scattered = s < length
        t = np.where(scattered, t0 + s, t_max)
        flown = np.where(scattered, s, length)  # length travelled inside the medium
        with np.errstate(invalid="ignore", over="ignore"):
            tau = flown[:, None] * (self.sigma_t[None, :] - sb)  # inf * 0 (grey, unbounded): 0
            ratio = np.exp(-np.where(np.isnan(tau), 0.0, tau))
        ratio = np.where(np.isfinite(ratio), ratio, 0.0)
        scatter_w = self.sigma_s / sb if sb > 0 else np.zeros(3)
        weight = np.where(scattered[:, None], ratio * scatter_w[None, :], ratio)
        return t, scattered, weight

    def sample_distance(self, origins, dirs, t_max, rng: np.random.Generator):
        """Free flights (`sample_flight` without its weight): (t (n,) m, scattered (n,) bool);
        exact for a grey medium, where the weight is ``albedo`` at a scattering event."""
        t, scattered, _ = self.sample_flight(origins, dirs, t_max, rng)
        return t, scattered

    def phase(self, cos) -> np.ndarray:
        """Henyey-Greenstein p(cos), 1/sr (cos between travel directions before and after)."""
        c = np.asarray(cos, dtype=np.float64)
        g = self.g
        return (1.0 - g * g) / (4.0 * math.pi * (1.0 + g * g - 2.0 * g * c) ** 1.5)

    def sample_phase(self, dirs, rng: np.random.Generator) -> np.ndarray:
        """(n, 3) unit directions scattered from the travel directions dirs (n, 3), drawn from
        the Henyey-Greenstein phase function (pdf = `phase` of their cosine)."""
        d = np.ascontiguousarray(dirs, dtype=np.float64).reshape(-1, 3)
        return self.phase_directions(d, rng.random((len(d), 2)))

    def phase_directions(self, dirs, u) -> np.ndarray:
        """(n, 3) HG-distributed directions about dirs (n, 3) from uniform u (n, 2) in [0, 1)."""
        d = np.ascontiguousarray(dirs, dtype=np.float64).reshape(-1, 3)
        u = np.asarray(u, dtype=np.float64).reshape(-1, 2)
        g = self.g
        if abs(g) < ISOTROPIC_G:
            cos = 1.0 - 2.0 * u[:, 0]
        else:
            sq = (1.0 - g * g) / (1.0 - g + 2.0 * g * u[:, 0])
            cos = (1.0 + g * g - sq * sq) / (2.0 * g)
        cos = np.clip(cos, -1.0, 1.0)
        sin = np.sqrt(np.maximum(0.0, 1.0 - cos * cos))
        phi = 2.0 * math.pi * u[:, 1]
        t, b = frame_from_normal(d)
        out = (sin * np.cos(phi))[:, None] * t + (sin * np.sin(phi))[:, None] * b + cos[:, None] * d
        return out / np.linalg.norm(out, axis=1, keepdims=True)

    def describe(self) -> dict:
        """A plain record for summaries: coefficients per metre, g, box (metres or None)."""
        return {"sigma_a": self.sigma_a.tolist(), "sigma_s": self.sigma_s.tolist(), "g": self.g,
                "box": None if self.box is None else [self.box[0].tolist(), self.box[1].tolist()]}
