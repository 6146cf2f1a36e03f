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
`raytrace.photons.PhotonSettings` the renderer takes; `check_photon_memory` refuses, before
any photon is traced, maps that this machine cannot hold.

Memory of the maps (`photon_memory`): a photon is stored at each diffuse surface (or, in a
medium, each scattering event) it reaches, and survives each event with probability at most
q = the largest luminous survival of the scene's materials (Y(rho) + Y(specular) +
Y(transmittance), at most 1) and the medium's luminous albedo, so it is stored at most
min(1 / (1 - q), the tracer's event limit) times on average. A stored photon takes
`BYTES_PER_STORED` bytes, a photon in flight `BYTES_PER_EMITTED`.
"""

from __future__ import annotations

from radiosity.scene.settings import PHOTON_PRESETS, PRESETS

#: TOML key -> PhotonSettings field, for the integer keys
COUNT_KEYS = {"global": "global_photons", "caustic": "caustic_photons", "volume": "volume_photons"}
#: no more photons than this per map (a map of 10^8 photons needs ~10 GB)
MAX_PHOTONS = 50_000_000
#: bytes per stored photon: its record (position, direction, power, normal: 4 x 24 bytes;
#: source and bounces: 16; two flags), the kd-tree's copy of its position and index (32), and
#: the peak of the concatenation of the per-bounce arrays (twice the record)
BYTES_PER_STORED = 300
#: bytes per photon in flight (origins, directions, powers, hit records, random numbers)
BYTES_PER_EMITTED = 250


def read_photons(top, scale: float) -> dict | None:
    """The explicit keys of ``[photons]`` (a `radiosity.scene.table.Table` ``top``), lengths in
    metres (``scale`` metres per length unit), or None without the table. InputError (file, key,
    what is wrong) for anything else."""
    from radiosity.scene.table import Table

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


def photon_memory(counts, survival: float, max_events: int) -> tuple[int, float]:
    """(bytes, stored photons per emitted photon) of maps of ``counts`` (iterable of int)
    emitted photons in all, with ``survival`` the largest per-event survival probability (see
    the module docstring) and ``max_events`` the tracer's limit on events per photon."""
    n = int(sum(int(c) for c in counts))
    q = min(max(float(survival), 0.0), 1.0)
    per = float(max_events) if q >= 1.0 else min(float(max_events), 1.0 / (1.0 - q))
    return int(n * (BYTES_PER_EMITTED + BYTES_PER_STORED * per)), per


def check_photon_memory(scene, counts: dict, *, medium=None, memory: int | None = None) -> int:
    """Refuse photon maps that cannot fit: InputError naming the scene file, the ``photons``
    key, the bytes needed and the most photons that fit, where `photon_memory` of ``counts``
    ({map name: emitted photons}) exceeds ``memory`` bytes (default: the memory available, times
    `raytrace.memory.MEMORY_FRACTION`). The survival comes from ``scene.materials``;
    medium : the render's `raytrace.medium.Medium` or None. Returns the bytes estimated."""
    import numpy as np

    from radiosity.scene.errors import InputError
    from raytrace.memory import MEMORY_FRACTION, available_memory
    from raytrace.optics.bsdf import effective_reflectance
    from raytrace.optics.colour import luminance
    from raytrace.photons.tracing import MAX_BOUNCES

    total = sum(int(c) for c in counts.values())
    if total <= 0:
        return 0
    mats = scene.materials
    diffuse = np.array([m.reflectance for m in mats], dtype=np.float64).reshape(-1, 3)
    spec = np.array([m.specular for m in mats], dtype=np.float64).reshape(-1, 3)
    trans = np.array([m.transmittance for m in mats], dtype=np.float64).reshape(-1, 3)
    rough = np.array([m.roughness for m in mats], dtype=np.float64).reshape(-1)
    rho = effective_reflectance(diffuse, spec, rough, trans)
    surv = luminance(rho) + luminance(spec) + luminance(trans)
    q = float(np.max(surv)) if len(surv) else 0.0
    if medium is not None:
        q = max(q, float(luminance(medium.albedo)))
    need, per = photon_memory(counts.values(), q, MAX_BOUNCES)
    avail = int(MEMORY_FRACTION * (available_memory() if memory is None else int(memory)))
    if need > avail:
        fit = max(0, int(avail / (BYTES_PER_EMITTED + BYTES_PER_STORED * per)))
        asked = ", ".join(f"{name} {int(c):,}" for name, c in counts.items() if int(c))
        raise InputError(scene.path, "photons",
                         f"{asked} photons would need about {need / 1e9:.1f} GB for the photon maps "
                         f"(up to {per:.0f} stored per photon), more than the {avail / 1e9:.1f} GB "
                         f"this machine can give them; use at most about {fit:,} photons in all")
    return need
