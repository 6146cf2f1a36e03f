"""Photon maps (Jensen 1996): tracing (`tracing`), projection maps (`projection`), kd-trees and
queries (`maps`), density estimates (`estimate`). `build_maps` makes the maps a render needs.

What each map holds and who reads it (`raytrace.integrator`, ``indirect="gather"|"photons"``):

* caustic map: photons at diffuse surfaces after specular-only paths (aimed by projection
  maps); read at the first diffuse hit of a camera path, where that hit's diffuse light is
  computed by the renderer instead of read from the radiosity solution;
* global map (``photons`` mode): every diffuse hit of photons traced through all bounces,
  direct ones included, because it is read where the final-gather rays land, and there the
  whole diffuse radiance (direct, caustic and indirect) is wanted;
* shadow map: the global trace's direct (straight) photons and its shadow photons of the
  `Lights` sources (not the sun's or the sky's: ``n_sources`` counts the `Lights` sources), to
  skip shadow rays where every neighbour of a source agrees (``shadow_photons``);
* volume map: a `VolumePhotonMap` of the photons scattered in a participating medium after
  their first straight flight (``medium``; see `tracing`), the map `raytrace.volume` reads too
  (`raytrace.volume_photons.trace_volume_photons`).

Sources: the luminaires, and the sun (``RenderScene.sun``) and the sky
(``RenderScene.environment``) where the scene has them (`raytrace.photons.sources`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .maps import PhotonMap, ShadowMap, VolumePhotonMap
from .projection import ProjectionMap
from .tracing import PhotonHits, PhotonScene, ShadowPhotons, TraceResult, trace

#: default maximum search radius, times the scene's bounding-box diagonal
MAX_RADIUS_FRACTION = 0.05


@dataclass(frozen=True)
class PhotonSettings:
    """How many photons, and how they are read.

    global_photons, caustic_photons, volume_photons : photons emitted for each map (0: none)
    k : nearest photons per estimate; max_radius : metres, or None (`MAX_RADIUS_FRACTION` times
    the scene diagonal); gather : final-gather rays per first diffuse hit (a jittered grid);
    shadow_photons : skip shadow rays where the shadow map agrees; precomputed : the final
    gather reads the global map's precomputed estimates (`PhotonMap.lookup`: faster, biased
    about +1 % toward bright regions on the Cornell box) instead of full k-nearest estimates;
    seed : int
    """

    global_photons: int = 100_000
    caustic_photons: int = 50_000
    volume_photons: int = 0
    k: int = 50
    max_radius: float | None = None
    gather: int = 16
    shadow_photons: bool = False
    precomputed: bool = False
    seed: int = 0

    def __post_init__(self):
        for name in ("global_photons", "caustic_photons", "volume_photons"):
            if int(getattr(self, name)) < 0:
                raise ValueError(f"{name} must be >= 0")
        if int(self.k) < 1 or int(self.gather) < 1:
            raise ValueError("k and gather must be >= 1")
        if self.max_radius is not None and not self.max_radius > 0:
            raise ValueError("max_radius must be positive")


@dataclass
class PhotonMaps:
    """The maps of one scene (None where not built) and the trace statistics."""

    global_map: PhotonMap | None = None
    caustic_map: PhotonMap | None = None
    volume_map: VolumePhotonMap | None = None
    shadow_map: ShadowMap | None = None
    #: the `Lights` sources (the shadow map's: area group, point lights); the sun and sky follow
    n_sources: int = 0
    stats: dict = field(default_factory=dict)


def build_maps(scene, settings: PhotonSettings | None = None, *, need_global: bool = True,
               need_caustic: bool = True, medium=None, threads=None) -> PhotonMaps:
    """Trace and store the photon maps of a `raytrace.scene_arrays.RenderScene`.

    need_global : trace the global map (the ``photons`` render mode; also the shadow map when
    ``settings.shadow_photons``); need_caustic : the caustic map, traced only where the scene
    has a specular material; medium : optional participating medium (see `tracing`).
    """
    import time

    s = settings or PhotonSettings()
    t0 = time.perf_counter()
    ps = PhotonScene(scene, threads=threads)
    radius = s.max_radius if s.max_radius is not None else MAX_RADIUS_FRACTION * scene.diagonal
    out = PhotonMaps(n_sources=ps.n_lights)
    stats = {}
    if (need_global or s.shadow_photons) and s.global_photons:
        res = trace(ps, s.global_photons, mode="global", seed=s.seed, medium=medium,
                    shadows=s.shadow_photons)
        stats["global"] = res.stats
        if need_global:
            out.global_map = PhotonMap(res.hits, k=s.k, max_radius=radius)
        if s.shadow_photons:
            lit = res.hits.direct & (res.hits.source < ps.n_lights)  # the sun's and sky's: not here
            out.shadow_map = ShadowMap(res.hits.subset(lit), res.shadows, k=s.k, max_radius=radius)
    if need_caustic and s.caustic_photons and bool(ps.scatters.any()):
        t1 = time.perf_counter()
        proj = ProjectionMap(ps)
        stats["projection_seconds"] = time.perf_counter() - t1
        res = trace(ps, s.caustic_photons, mode="caustic", seed=s.seed + 1, projection=proj)
        stats["caustic"] = res.stats
        out.caustic_map = PhotonMap(res.hits, k=s.k, max_radius=radius)
    if medium is not None and s.volume_photons:
        res = trace(ps, s.volume_photons, mode="volume", seed=s.seed + 2, medium=medium)
        stats["volume"] = res.stats
        v = res.volume
        out.volume_map = VolumePhotonMap(v.position, v.direction, v.power, medium, s.k, radius, int(s.volume_photons),
                                         dict(res.stats, stored=len(v)))
    stats["seconds"] = time.perf_counter() - t0
    out.stats = stats
    return out


__all__ = ["PhotonHits", "PhotonMap", "VolumePhotonMap", "PhotonMaps", "PhotonScene", "PhotonSettings", "ProjectionMap",
           "ShadowMap", "ShadowPhotons", "TraceResult", "build_maps", "trace"]
