"""The sun of the ``[sun]`` table (`radiosity.scene.daylight_tables.SunTable`): where it stands and
how bright it is, as data for transport.

The sun stands where ``[site]`` puts it (``time`` through pvlib, or ``sun_direction``); no
``[sun]`` table, no sun. It is a source at infinity whose direct light transport casts by shadow
rays (`radiosity.transport.sky.sun_irradiance`) and, through panes and by way of mirrors, by
beams (`sun_source`: a `radiosity.transport.beams.DirectionalSource`). The sun's 0.53 degree
disc is not resolved (a point source at infinity: penumbrae are sharp).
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


def scene_sun(scene) -> Sun | None:
    """The `Sun` of a scene's ``[sun]`` (`radiosity.scene.daylight_tables.SunTable`) at the
    position its ``[site]`` gives (`radiosity.daylight.site.sun_position`), or None without a
    ``[sun]``. A sun below the horizon is returned as it stands (it casts nothing)."""
    table = getattr(scene, "sun", None)
    if table is None:
        return None
    from radiosity.daylight.site import sun_position

    return Sun(direction=np.asarray(sun_position(scene.site), dtype=np.float64),
               direct_normal_illuminance=float(table.direct_normal_illuminance))


def sun_source(scene):
    """The scene's ``[sun]`` as a beam source (`radiosity.transport.beams.DirectionalSource`:
    its light through panes and by way of mirrors is the beams'), or None: no sun, or below the
    horizon."""
    sun = scene_sun(scene)
    if sun is None:
        return None
    from radiosity.transport.beams import DirectionalSource

    toward = np.asarray(sun.direction, dtype=np.float64)
    if float(toward @ np.asarray(scene.up, dtype=np.float64)) <= 0 or sun.direct_normal_illuminance <= 0:
        return None
    return DirectionalSource(direction=-toward, normal_illuminance=float(sun.direct_normal_illuminance))
