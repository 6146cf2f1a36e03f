"""The volume photon map (Jensen and Christensen 1998) of the render's medium: photons from every
source, free flights in a participating medium, stored where they scatter; the in-scattered
radiance from the k nearest.

`trace_volume_photons` is a thin wrapper over the one photon tracer,
`raytrace.photons.tracing.trace` with ``mode="volume"`` (its module docstring has the laws):

* the sources are the tracer's: the emitting triangles and the point luminaires (by their
  photometry), the sun through its portal and the sky from its disc where the scene has them,
  photons allocated by luminous flux so every photon leaves with the same luminous power;
* along each ray to the next surface (or, on a miss, to where it leaves ``bounds``: an
  unbounded medium ends there) `raytrace.medium.Medium.sample_flight` draws a free flight; at a
  scattering event the photon's power becomes ``power * weight`` (the scattered flux, per
  channel: exact for a coloured medium) and it is stored there with its travel direction --
  unless its path is still *straight* (from its source through clear panes at most, the pane
  rule of `raytrace.panes`): that event is the single scattering the render computes by shadow
  rays (`raytrace.volume`), so the map holds multiple scattering and light that reached the
  medium by way of a surface. Russian roulette on the luminous ratio decides survival (photons
  stay equal); the new direction comes from the Henyey-Greenstein phase function;
* at a surface the material's BSDF, as for the global map (the solve's reflectance; specular
  events by `raytrace.scatter.scatter_specular`).

The estimate is `VolumePhotonMap.in_scattered` (`raytrace.photons.maps`): ``S(x, w) = sum_p
p(w_p . w) Phi_p / (4/3 pi r^3)`` over the k nearest photons within ``max_radius``, S = sigma_s
L_i in cd/m3 (the render integrates ``T S dt``); near a wall the sphere reaches out of the
medium and S is biased low (density estimation's boundary bias, within r of a surface).

Units: metres, lm, cd/m3. This module imports nothing from `radiosity`.
"""

from __future__ import annotations

import time

import numpy as np

from .medium import Medium
from .photons.maps import VolumePhotonMap
from .photons.tracing import MAX_BOUNCES, PhotonScene, trace
from .scene_arrays import RenderScene
from .tracer import Tracer

#: nearest photons per estimate
DEFAULT_K = 50
#: the largest estimate radius, times the scene's bounding-box diagonal
DEFAULT_RADIUS = 0.1
#: events (surface bounces and scatterings) after which a photon path is cut off
MAX_EVENTS = 256
#: the tracer's seed stream for volume photons (a fixed second word keeps them apart from
#: other traces with the same seed)
SEED_STREAM = 0x70686F74

__all__ = ["DEFAULT_K", "DEFAULT_RADIUS", "MAX_EVENTS", "VolumePhotonMap", "trace_volume_photons"]


def _static_intersector(tracer: Tracer | None, scene: RenderScene):
    """The tracer's intersector where it holds all the triangles in one static group (reused:
    no second BVH), else None."""
    groups = getattr(tracer, "groups", None)
    if groups is None or len(groups) != 1:
        return None
    motion, ids, isect = groups[0]
    if np.any(motion) or len(ids) != len(scene.triangles) or not np.array_equal(ids, np.arange(len(ids))):
        return None
    return isect


def trace_volume_photons(scene: RenderScene, medium: Medium, photons: int, *, seed: int = 0,
                         k: int = DEFAULT_K, max_radius: float | None = None,
                         tracer: Tracer | None = None, offset: float | None = None,
                         max_events: int = MAX_EVENTS, bounds=None) -> VolumePhotonMap:
    """Shoot ``photons`` photons from the scene's sources through ``medium`` and store them at
    their non-straight scattering events (see the module docstring). max_radius : m (None:
    `DEFAULT_RADIUS` times the scene diagonal); tracer : the render's `Tracer` (its BVH is reused
    for a static scene; photons see the scene at time 0); offset : m, ray origins lifted off
    surfaces (None: `RAY_OFFSET` times the diagonal); bounds : (lo (3,), hi (3,)) m, where a
    photon that misses every surface leaves an unbounded medium (None: the triangles' bounding
    box). Returns a `VolumePhotonMap` (empty where nothing emits or scatters)."""
    t_start = time.perf_counter()
    radius = float(max_radius) if max_radius is not None else DEFAULT_RADIUS * scene.diagonal
    if not medium.scatters or photons < 1:
        return VolumePhotonMap(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), medium, int(k), radius, 0,
                               {"stored": 0, "emitted": 0})
    ps = PhotonScene(scene, intersector=_static_intersector(tracer, scene), offset=offset, bounds=bounds)
    seed_seq = int(np.random.SeedSequence([int(seed), SEED_STREAM]).generate_state(1)[0])
    res = trace(ps, int(photons), mode="volume", seed=seed_seq, medium=medium,
                max_bounces=int(max_events) if max_events else MAX_BOUNCES)
    v = res.volume
    t_traced = time.perf_counter()
    vmap = VolumePhotonMap(v.position, v.direction, v.power, medium, int(k), radius, int(photons))
    vmap.stats = {"stored": int(len(v)), "emitted": int(photons), "launched": res.stats["launched"],
                  "ray_events": res.stats["rays"], "trace_seconds": t_traced - t_start,
                  "tree_seconds": time.perf_counter() - t_traced}
    return vmap
