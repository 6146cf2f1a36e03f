"""The sun: the ``[sun]`` table and its direct light by shadow rays.

    [sun]
    direct_normal_illuminance = 80000   # lux, on a plane facing the sun

The sun stands where ``[site]`` puts it (``time`` through pvlib, or ``sun_direction``); no
``[sun]`` table, no sun. It is a source at infinity: a point's irradiance is
E_dn max(0, n . s) times what the shadow ray toward s lets through (1 in the open, the panes'
Fresnel slab transmittance through glass, 0 behind anything opaque). The sun's 0.53 degree disc
is not resolved (a point source at infinity: penumbrae are sharp).

`sun_irradiance` is the one function that casts the sun's direct light, on elements and on grid
points alike, so the beam tracer of the caustics issue can replace its through-pane part with
sharp-edged caustic polygons.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Sun:
    """direction : (3,) unit vector toward the sun, scene frame; direct_normal_illuminance : lux."""

    direction: np.ndarray
    direct_normal_illuminance: float

    def horizontal(self, up) -> float:
        """Unobstructed horizontal illuminance (lux): E_dn sin(altitude), 0 below the horizon."""
        return self.direct_normal_illuminance * max(0.0, float(self.direction @ up))


def read_sun(table, site):
    """A ``[sun]`` table into a `Sun` at the position ``site`` gives (a sun below the horizon
    casts nothing; the summary says so). One-line InputErrors naming the file and the key."""
    e_dn = table.number("direct_normal_illuminance", minimum=0.0) if table.has(
        "direct_normal_illuminance") else None
    if e_dn is None:
        raise table.error("direct_normal_illuminance", "is required (lux)")
    table.finish()
    sun = site.sun() if site is not None else None
    if sun is None:
        raise table.error(None, "the sun needs a position: give [site] time or sun_direction")
    return Sun(direction=np.asarray(sun, dtype=np.float64), direct_normal_illuminance=e_dn)


def sun_irradiance(points, normals, sun: Sun, openings, up) -> tuple[np.ndarray, np.ndarray]:
    """The sun's direct irradiance (m,) lux at points (m, 3) m with unit normals (m, 3):
    (through open gaps, through panes). ``openings``: `radiosity.daylight.sky_light.Openings`
    (the scene's shadow rays). Zero with the sun below the horizon."""
    m = len(points)
    open_, panes = np.zeros(m), np.zeros(m)
    s = np.asarray(sun.direction, dtype=np.float64)
    if m == 0 or float(s @ up) <= 0:
        return open_, panes
    cos = normals @ s
    lit = np.nonzero(cos > 0)[0]
    if len(lit) == 0:
        return open_, panes
    origins = points[lit] + openings.offset * normals[lit]
    free, through = openings.passing(origins, np.tile(s, (len(lit), 1)))
    e = sun.direct_normal_illuminance * cos[lit]
    open_[lit] = e * free
    panes[lit] = e * through
    return open_, panes
