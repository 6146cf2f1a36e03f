"""The scene's daylight as the data transport takes: `scene_daylight` composes the sky model
(`radiosity.daylight.sky`), the sun (`radiosity.daylight.sun`) and the site into a
`radiosity.transport.sky.Daylight` (the sky's luminance function, the sun, the unobstructed
horizontal illuminance), which the solve's first shot and the light at points use
(`radiosity.transport.sky`, `radiosity.transport.points`); `scene_environment` tabulates the same
sky for the render pass.
"""

from __future__ import annotations

import numpy as np

from radiosity.transport.sky import Daylight


def scene_daylight(scene) -> Daylight | None:
    """The `Daylight` of a scene with a ``[sky]`` (or a ``[sun]``), else None: the models of its
    tables (`radiosity.scene.daylight_tables`). InputError where its sky needs the sun above the
    horizon and the ``[site]`` puts it below (`radiosity.daylight.sky.sky_model`)."""
    if scene.sky is None and scene.sun is None:
        return None
    from radiosity.daylight.sky import Sky, sky_model
    from radiosity.daylight.sun import scene_sun
    from radiosity.scene.daylight_tables import Site

    site = scene.site if scene.site is not None else Site(up=np.asarray(scene.up, dtype=np.float64))
    up = np.asarray(scene.up, dtype=np.float64)
    sun = scene_sun(scene)
    sun_h = sun.horizontal(up) if sun is not None else 0.0
    if scene.sky is not None:
        sky = sky_model(scene.sky, site, up, sun.direct_normal_illuminance if sun is not None else 0.0)
    else:  # a sun without a sky: a black sky, the ground lit by the sun
        sky = Sky(model="uniform", horizontal_illuminance=0.0, up=up)
    sky = sky.with_ground(site.ground_reflectance, sun_h)
    return Daylight(sky=sky, sun=sun, up=up,
                    unobstructed=float(sky.horizontal_illuminance + sun_h))


def scene_environment(scene):
    """The render pass's `raytrace.environment.Environment` (the sky tabulated, the ground) of a
    scene with a ``[sky]`` or ``[sun]``, else None."""
    daylight = scene_daylight(scene)
    if daylight is None:
        return None
    from raytrace.environment import Environment

    return Environment.tabulate(daylight.sky.luminance, daylight.up, daylight.sky.ground_luminance)
