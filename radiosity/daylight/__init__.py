"""Daylight: the sun's position at the site (`site`, pvlib), sky luminance models (`sky`,
`perez`), the sun (`sun`), the scene's daylight as the data transport takes (`sky_light`,
`stage`), and the annual path: sky patches (`patches`), weather files (`weather`), daylight
coefficients (`coefficients`) and the climate-based metrics (`annual`).

The scene tables ``[site]``, ``[sky]`` and ``[sun]`` are read by
`radiosity.scene.daylight_tables` (load_scene stores them on the Scene); the models here take
them: `sky.sky_model`, `sun.scene_sun`, `sky_light.scene_daylight`. The light itself (the sky
through the openings, the sun's shadow rays, the envelope's portals) is transport's
(`radiosity.transport.sky`, `radiosity.transport.portals`), which takes the sky as data and
never imports this package.
"""
