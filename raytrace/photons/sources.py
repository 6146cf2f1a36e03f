"""Photon sources at infinity: the sun through a `raytrace.sun.SunPortal`, the sky and the ground
of a `raytrace.environment.Environment` from a disc (`SkyPhotons`).

Both sit beside the scene's luminaires in `raytrace.photons.tracing.PhotonScene.sources`, after
the `Lights` sources (the emitting triangles and the point luminaires), and share their interface:
``flux() -> (3,) lm`` and ``sample(u (n, 5)) -> (origins (n, 3) m, travel directions (n, 3),
weights (n, 3) lm)`` with mean weight ``flux()``, so the tracer allocates photons to them by
luminous flux like every other source and every photon leaves with the same luminous power.

The sun (`sun_portals`): its photons leave from the open cells of a `SunPortal` square, the cells
whose probe rays first meet the front of a surface or either side of a transmitting triangle (the
panes' corners open their cells too); the source's flux is the portal's, the sun's light through
those cells. The caustic map has its own portal whose open cells are those whose first hit
scatters specularly (mirror, glossy, pane or glass): the sun's projection map.

The sky (`SkyPhotons`): a direction w toward the sky (or the ground below the horizon) is drawn
by luminance (`Environment.sample`, pdf ~ L(w)), the photon starts on the disc of radius R (the
scene's bounding sphere) perpendicular to w, a distance R from the scene's centre toward w, and
travels along -w; its weight ``L(w) pi R^2 / pdf(w)`` has mean ``pi R^2 int L dw`` (the light of
the whole environment through the disc) and is nearly constant (L over the mean of its table
cell). Every ray that meets the bounding sphere crosses the disc, so the estimate is unbiased;
the price is efficiency: a photon meets the scene with probability (the scene's area projected
along w) / (pi R^2) -- about 1/4 averaged over directions for a flat floor, 1/4 to 1/2 for a box
-- and enters a closed room only through its windows: on the daylit office (8.6 m2 of glazing,
R = 3.9 m) 5 % of the sky's photons land inside, against 74 % of the sun's through its portal
(`benchmarks/photon_sources.py`). The
ground is in (its constant luminance over the lower hemisphere), so an outdoor floor lit from
below is lit on its back (absorbed) and a room's window also lets the ground's light in.

Units: metres, cd/m2, lm. This module imports nothing from `radiosity`.
"""

from __future__ import annotations

import math

import numpy as np

from ..environment import Environment
from ..optics.colour import luminance
from ..optics.frame import frame_from_normal
from ..sun import SunLight, SunPortal


def sun_portals(sun: SunLight, ps, caustic: bool):
    """The `SunPortal` of the sun's photons in a `PhotonScene` ``ps``: for the global and volume
    maps (``caustic`` False) the cells that see a front face or a transmitting triangle first
    (the transmitting triangles mark their cells), for the caustic map the cells whose first hit
    scatters specularly (those triangles mark their cells)."""
    mat = ps.scene.material
    trans = ps.scene.transmittance[mat].max(axis=1) > 0

    def intersect(o, d):
        h = ps.isect.intersect(o, d)
        return h.triangle, h.backface

    if not caustic:
        return SunPortal(sun, ps.scene.triangles, intersect, transmitting=trans, mark=trans)
    spec = ps.scatters[mat]
    return SunPortal(sun, ps.scene.triangles, intersect, accept=lambda t, back: spec[t], mark=spec)


class SkyPhotons:
    """Photons of an `Environment` (sky and ground) from a disc (see the module docstring).

    environment : `Environment`; centre : (3,) m and radius : m, the scene's bounding sphere.
    """

    def __init__(self, environment: Environment, centre, radius: float):
        self.environment = environment
        self.centre = np.asarray(centre, dtype=np.float64).reshape(3)
        self.radius = float(radius)
        self.disc_area = math.pi * self.radius ** 2

    def flux(self) -> np.ndarray:
        """(3,) lm: the environment's light through the disc, pi R^2 int L dw (a colourless
        environment: the same on every channel)."""
        return np.full(3, self.environment.flux(self.disc_area))

    def luminous_flux(self) -> float:
        return float(luminance(self.flux()))

    def sample(self, u) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """From u (n, 5) in [0, 1): u[:, :3] the direction (`Environment.sample`), u[:, 3:5] the
        point on the disc. Returns (origins (n, 3) m, travel directions (n, 3) = -w,
        weights (n, 3) lm, mean `flux`)."""
        u = np.asarray(u, dtype=np.float64).reshape(-1, 5)
        w, pdf = self.environment.sample(u[:, :3])
        L = self.environment.luminance(w)
        weight = np.where(pdf > 0, L * self.disc_area / np.maximum(pdf, 1e-300), 0.0)
        e1, e2 = frame_from_normal(np.ascontiguousarray(w))
        r = self.radius * np.sqrt(u[:, 3])
        phi = 2 * math.pi * u[:, 4]
        o = (self.centre[None, :] + self.radius * w + (r * np.cos(phi))[:, None] * e1
             + (r * np.sin(phi))[:, None] * e2)
        return o, -w, np.repeat(weight[:, None], 3, axis=1)
