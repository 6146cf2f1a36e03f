"""The daylight's part in the solve: the scene's models made into the data transport takes.

`scene_light` is what `radiosity.pipeline.solve_scene` calls first, before any work: the sky
and sun of the scene's ``[sky]``, ``[sun]`` and ``[site]`` (`radiosity.daylight.sky_light
.scene_daylight`, refusing a sky that needs the sun above the horizon at a night-time ``[site]``
time), and the sun as a beam source for the caustic beams (`radiosity.daylight.sun.sun_source`).
The transport stages take both as data (`radiosity.transport.sky`,
`radiosity.transport.caustic_stage`).
"""

from __future__ import annotations


def scene_light(scene):
    """(`radiosity.transport.sky.Daylight` or None, the sun's
    `radiosity.transport.beams.DirectionalSource` or None: no [sun], or below the horizon)."""
    from radiosity.daylight.sky_light import scene_daylight
    from radiosity.daylight.sun import sun_source

    daylight = scene_daylight(scene)
    return daylight, sun_source(scene)
