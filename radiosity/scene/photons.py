"""The ``[photons]`` table of a scene: photon counts and how the render reads the maps.

```toml
[photons]
global = 200000        # photons for the global map (render --indirect photons)
caustic = 100000       # photons for the caustic map (aimed at specular objects)
volume = 100000        # photons for the volume map (a [medium])
k = 50                 # nearest photons per estimate
gather = 8             # final-gather rays per first diffuse hit
max_radius = 0.1       # largest search radius, in the scene's length unit (default: 5 % of the
                       # scene's diagonal)
shadow_photons = true  # skip shadow rays where the shadow photons agree (default false)
```

Every key is optional; the rest come from the solve preset (`radiosity.scene.settings.PHOTON_PRESETS`).
`read_photons` validates the table when the scene is loaded (`load_scene` stores the explicit
keys in ``Scene.photons``); `photon_settings` resolves them against a preset into the
`raytrace.photons.PhotonSettings` the renderer takes.
"""

from __future__ import annotations

from radiosity.scene.settings import PHOTON_PRESETS, PRESETS

#: TOML key -> PhotonSettings field, for the integer keys
COUNT_KEYS = {"global": "global_photons", "caustic": "caustic_photons", "volume": "volume_photons"}
#: no more photons than this per map (a map of 10^8 photons needs ~10 GB)
MAX_PHOTONS = 50_000_000


def read_photons(top, scale: float) -> dict | None:
    """The explicit keys of ``[photons]`` (a `radiosity.scene.load.Table` ``top``), lengths in
    metres (``scale`` metres per length unit), or None without the table. InputError (file, key,
    what is wrong) for anything else."""
    from radiosity.scene.load import Table

    raw = top.raw("photons")
    if raw is None:
        return None
    t = Table(top.file, "photons", raw)
    out: dict = {}
    for key, field in COUNT_KEYS.items():
        if t.has(key):
            out[field] = t.number(key, integer=True, minimum=0, maximum=MAX_PHOTONS)
    if t.has("k"):
        out["k"] = t.number("k", integer=True, minimum=1, maximum=10_000)
    if t.has("gather"):
        out["gather"] = t.number("gather", integer=True, minimum=1, maximum=4096)
    if t.has("max_radius"):
        r = t.number("max_radius")
        if not r > 0:
            raise t.error("max_radius", f"{r:g} must be positive")
        out["max_radius"] = r * scale
    if t.has("shadow_photons"):
        v = t.raw("shadow_photons")
        if not isinstance(v, bool):
            raise t.error("shadow_photons", f"expected true or false, got {type(v).__name__} {v!r}")
        out["shadow_photons"] = v
    t.finish()
    return out


def photon_settings(scene, preset: str | None = None, *, seed: int = 0):
    """The `raytrace.photons.PhotonSettings` of a scene: the preset's (``preset``, else the
    scene's ``[solve] preset``, else balanced) overridden by its ``[photons]`` keys."""
    from raytrace.photons import PhotonSettings

    name = preset or (scene.solve or {}).get("preset") or "balanced"
    if name not in PRESETS:
        name = "balanced"
    values = dict(PHOTON_PRESETS[name])
    values.update(scene.photons or {})
    return PhotonSettings(seed=seed, **values)
