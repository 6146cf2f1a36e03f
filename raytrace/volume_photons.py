"""The volume photon map (Jensen and Christensen 1998): photons from every emitter, free flights in
a participating medium, stored where they scatter; the in-scattered radiance from the k nearest.

Tracing (`trace_volume_photons`)
--------------------------------
* Photons leave the emitters through the one emitter interface (`raytrace.emitters`:
  ``Emitter.sample``): the emitting triangles as one `AreaEmitter`, every point luminaire as its
  `PointEmitter`, the count per source in proportion to its luminous flux, each photon carrying
  ``weight / draws`` lm (the sample's weights have mean ``flux()``, so the photons of a source
  carry its flux; samples that carry nothing, a spotlight's outside its beam, are drawn again
  until ``count`` photons carry light, and all draws count).
* Along each ray to the next surface, `raytrace.medium.Medium.sample_flight` draws a free flight.
  At a scattering event the photon's power becomes ``power * weight`` (the scattered flux;
  ``albedo`` for a grey medium) and the photon is stored there with its travel direction -- unless
  it comes straight from its source: that first event is the *single* scattering the render
  computes by shadow rays (`raytrace.volume`), so the map holds only multiple scattering and light
  that reached the medium by way of a surface. Russian roulette on the luminous albedo decides
  survival, so a surviving photon keeps its luminous power (photons stay equal); the new
  direction is drawn from the Henyey-Greenstein phase function.
* At a surface (the front of an opaque one, either side of a transmitting one), the material's
  BSDF (`raytrace.optics.bsdf`): a diffuse bounce (cosine-weighted) with probability Y(rho), the
  specular / glossy / dielectric events of `raytrace.scatter.scatter_specular` with probability
  min(1 - Y(rho), Y(s) + Y(tau)), absorption otherwise; the power is multiplied by the event's
  weight over its probability (for a diffuse bounce ``rho / Y(rho)``: luminous power kept).

The estimate (`VolumePhotonMap.in_scattered`)
---------------------------------------------
``S(x, w) = sum_p p(w_p . w) Phi_p / (4/3 pi r^3)`` over the k nearest photons within
``max_radius`` (r the k-th distance, or ``max_radius`` where fewer are found), a balanced kd-tree
(scipy's cKDTree). S is ``sigma_s L_i(x, w)``, the in-scattered radiance per unit length
(cd/m3): Jensen's ``L_i = S / sigma_s``, so the render integrates ``T S dt`` along its rays.
Near a wall the sphere reaches out of the medium and S is biased low (the boundary bias of
density estimation, within r of a surface).

Units: metres, lm, cd/m3. This module imports nothing from `radiosity`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .lights import Lights
from .medium import Medium, miss_distance
from .optics.bsdf import lambert_sample_array
from .optics.colour import luminance
from .scatter import scatter_specular
from .scene_arrays import RenderScene
from .tracer import RAY_OFFSET, Tracer

#: nearest photons per estimate
DEFAULT_K = 50
#: the largest estimate radius, times the scene's bounding-box diagonal
DEFAULT_RADIUS = 0.1
#: events (surface bounces and scatterings) after which a photon path is cut off
MAX_EVENTS = 256
#: emission stops drawing for a source after this many draws per photon asked of it (a source
#: whose samples nearly all weigh 0)
EMISSION_DRAWS = 64
#: lookups per cKDTree query (memory: QUERY_CHUNK * k distances)
QUERY_CHUNK = 1 << 16


@dataclass
class VolumePhotonMap:
    """Stored photons (np of them) and their kd-tree.

    positions : (np, 3) float64 m; directions : (np, 3) unit, the travel direction arriving;
    power : (np, 3) float64 lm (the scattered flux); medium : the `Medium` (its phase function);
    k : int; max_radius : float m; emitted : int, photons shot; stats : dict
    """

    positions: np.ndarray
    directions: np.ndarray
    power: np.ndarray
    medium: Medium
    k: int = DEFAULT_K
    max_radius: float = 1.0
    emitted: int = 0
    stats: dict | None = None

    def __post_init__(self):
        from scipy.spatial import cKDTree

        self.tree = cKDTree(self.positions) if len(self.positions) else None

    def __len__(self) -> int:
        return len(self.positions)

    def in_scattered(self, points, view_dirs) -> np.ndarray:
        """(m, 3) cd/m3: S = sigma_s L_i at points (m, 3) m toward the viewer of rays travelling
        along view_dirs (m, 3) unit (the light leaves along -view_dirs); see the module doc."""
        x = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        v = np.asarray(view_dirs, dtype=np.float64).reshape(-1, 3)
        out = np.zeros((len(x), 3))
        if self.tree is None or not len(x):
            return out
        k = min(int(self.k), len(self.positions))
        for a in range(0, len(x), QUERY_CHUNK):
            s = slice(a, min(a + QUERY_CHUNK, len(x)))
            dist, idx = self.tree.query(x[s], k=k, distance_upper_bound=self.max_radius, workers=-1)
            dist = dist.reshape(len(dist), -1)
            idx = idx.reshape(len(idx), -1)
            found = np.isfinite(dist)
            r = np.where(found[:, -1], dist[:, -1], self.max_radius)
            safe = np.where(found, idx, 0)
            cos = -np.einsum("mkj,mj->mk", self.directions[safe], v[s])  # travel . (-view)
            w = np.where(found, self.medium.phase(cos), 0.0)
            flux = np.einsum("mk,mkc->mc", w, self.power[safe])
            out[s] = flux / (4.0 / 3.0 * math.pi * np.maximum(r, 1e-12) ** 3)[:, None]
        return out


def _sources(lights: Lights):
    """[(emitter, luminous flux lm, uniform dimensions)] of the scene's emitters."""
    out = []
    if lights.tri.size:
        out.append((lights.area_emitter, float(luminance(lights.area_emitter.flux())), 5))
    for p in lights.points:
        out.append((p, float(luminance(p.flux())), 2))
    return [s for s in out if s[1] > 0]


def trace_volume_photons(scene: RenderScene, medium: Medium, photons: int, *, seed: int = 0,
                         k: int = DEFAULT_K, max_radius: float | None = None,
                         tracer: Tracer | None = None, offset: float | None = None,
                         max_events: int = MAX_EVENTS, bounds=None) -> VolumePhotonMap:
    """Shoot ``photons`` photons from the scene's emitters through ``medium`` and store them at
    their scattering events (see the module docstring). max_radius : m (None: `DEFAULT_RADIUS`
    times the scene diagonal); offset : m, ray origins lifted off surfaces (None: `RAY_OFFSET`
    times the diagonal); bounds : (lo (3,), hi (3,)) m, where a photon that misses every surface
    leaves an unbounded medium (None: the triangles' bounding box). Returns a `VolumePhotonMap` (empty where nothing emits or scatters)."""
    t_start = time.perf_counter()
    rng = np.random.default_rng([seed, 0x70686F74])
    diag = scene.diagonal
    radius = float(max_radius) if max_radius is not None else DEFAULT_RADIUS * diag
    off = RAY_OFFSET * diag if offset is None else float(offset)
    lights = Lights(scene)
    sources = _sources(lights)
    empty = VolumePhotonMap(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), medium, k, radius, 0,
                            {"stored": 0, "emitted": 0})
    if not sources or not medium.scatters or photons < 1:
        return empty
    tracer = tracer or Tracer(scene.triangles)
    if bounds is None:
        pts = scene.triangles.reshape(-1, 3)
        bounds = (pts.min(axis=0), pts.max(axis=0))
    total = sum(f for _, f, _ in sources)
    o_l, d_l, p_l = [], [], []
    shot = 0
    for emitter, flux, dims in sources:
        count = max(1, int(round(photons * flux / total)))
        # draw until `count` photons carry light (a spotlight's samples outside its beam weigh 0),
        # each carrying weight / draws: still the source's flux on average
        kept_o, kept_d, kept_w, draws, kept = [], [], [], 0, 0
        while kept < count and draws < EMISSION_DRAWS * count:
            o, d, w = emitter.sample(rng.random((count, dims)))
            draws += count
            nz = luminance(w) > 0
            kept_o.append(o[nz])
            kept_d.append(d[nz])
            kept_w.append(w[nz])
            kept += int(nz.sum())
        o_l += kept_o
        d_l += kept_d
        p_l += [w / draws for w in kept_w]
        shot += draws
    o = np.concatenate(o_l)
    d = np.concatenate(d_l)
    power = np.concatenate(p_l)
    live = luminance(power) > 0
    o, d, power = o[live], d[live], power[live]
    # emitting surfaces: lift the origins off the emitter, along the emitted direction
    o = o + off * d
    bounced = np.zeros(len(o), dtype=bool)
    cross = np.cross(scene.triangles[:, 1] - scene.triangles[:, 0], scene.triangles[:, 2] - scene.triangles[:, 0])
    normal = cross / np.maximum(np.linalg.norm(cross, axis=1), 1e-300)[:, None]
    rho_y = luminance(scene.diffuse)
    spec_y = luminance(scene.specular)
    trans_y = luminance(scene.transmittance)
    pos_s, dir_s, pow_s = [], [], []
    events = 0
    for _ in range(max_events):
        if not len(o):
            break
        tri, t, back = tracer.intersect(o, d)
        tt = miss_distance(o, d, np.where(tri >= 0, t, np.inf), *bounds)
        ts, scat, w = medium.sample_flight(o, d, tt, rng)
        events += len(o)
        # scattering events in the medium
        sc = np.flatnonzero(scat)
        x = o[sc] + ts[sc, None] * d[sc]
        before = power[sc]
        after = before * w[sc]
        keep = bounced[sc]
        pos_s.append(x[keep])
        dir_s.append(d[sc][keep])
        pow_s.append(after[keep])
        q = np.clip(luminance(after) / np.maximum(luminance(before), 1e-300), 0.0, 1.0)
        surv = rng.random(sc.size) < q
        o_m = x[surv]
        d_m = medium.sample_phase(d[sc][surv], rng)
        p_m = after[surv] / q[surv, None]
        # surface events
        sf = np.flatnonzero(~scat & (tri >= 0))
        p_surf = power[sf] * w[sf]
        ts_ = tri[sf]
        mat = scene.material[ts_]
        hit = o[sf] + t[sf, None] * d[sf]
        nrm = normal[ts_]
        bk = back[sf]
        pd = np.where(bk, 0.0, rho_y[mat])
        ps = np.minimum(1.0 - pd, np.where(bk, 0.0, spec_y[mat]) + trans_y[mat])
        u = rng.random(sf.size)
        dif = np.flatnonzero(u < pd)
        spc = np.flatnonzero((u >= pd) & (u < pd + ps))
        d_d = lambert_sample_array(nrm[dif], rng.random((dif.size, 2)))
        p_d = p_surf[dif] * scene.diffuse[mat[dif]] / pd[dif, None]
        o_d = hit[dif] + off * nrm[dif]
        nd = np.empty((spc.size, 3))
        mult = np.empty((spc.size, 3))
        alive = np.empty(spc.size, dtype=np.bool_)
        ms = mat[spc]
        if spc.size:
            scatter_specular(np.ascontiguousarray(d[sf][spc]), np.ascontiguousarray(nrm[spc]), bk[spc],
                             np.ascontiguousarray(scene.specular[ms]),
                             np.ascontiguousarray(scene.transmittance[ms]), scene.ior[ms],
                             scene.roughness[ms], scene.thin[ts_[spc]], rng.random((spc.size, 2)),
                             rng.random(spc.size), nd, mult, alive)
        side = np.sign(np.einsum("ij,ij->i", nd, nrm[spc]))
        o_s = (hit[spc] + (off * side)[:, None] * nrm[spc])[alive]
        p_sp = (p_surf[spc] * mult / ps[spc, None])[alive]
        d_sp = nd[alive]
        o = np.concatenate([o_m, o_d, o_s])
        d = np.concatenate([d_m, d_d, d_sp])
        power = np.concatenate([p_m, p_d, p_sp])
        bounced = np.ones(len(o), dtype=bool)
        ok = luminance(power) > 0
        o, d, power, bounced = o[ok], d[ok], power[ok], bounced[ok]
    positions = np.concatenate(pos_s) if pos_s else np.zeros((0, 3))
    t_traced = time.perf_counter()
    vmap = VolumePhotonMap(positions, np.concatenate(dir_s) if dir_s else np.zeros((0, 3)),
                           np.concatenate(pow_s) if pow_s else np.zeros((0, 3)), medium, int(k), radius,
                           shot)
    vmap.stats = {"stored": int(len(positions)), "emitted": int(shot), "ray_events": int(events),
                  "trace_seconds": t_traced - t_start, "tree_seconds": time.perf_counter() - t_traced}
    return vmap
