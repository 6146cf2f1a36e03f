"""The sky's and the sun's light into the scene: their first shot on elements and at points.

The sky comes in as data from its caller (transport never imports the sky models): a luminance
function, or a table of sky patches.
- `radiosity.daylight.sky_light.scene_daylight` makes a `Daylight` from the scene's ``[sky]``,
  ``[sun]`` and ``[site]``: the sky (any object whose ``environment(dirs)`` gives the
  luminance, cd/m2, of unit directions (m, 3): the sky above the horizon, the lit ground below),
  the sun (``direction`` (3,) toward it, ``direct_normal_illuminance`` lux, or None), the
  scene's up and the unobstructed horizontal illuminance.
- The annual path's daylight coefficients hand in a `PatchSky` (the column of each direction:
  a sky patch or the ground): the same estimators then give lux per cd/m2 of each patch.

Light enters through openings: gaps between the room's polygons (rays leave the scene there)
and panes (``transmittance`` with ``ior``: a ray passes with the Fresnel slab transmittance of
`raytrace.optics.fresnel.slab` at its angle, through `radiosity.transport.specular.transmission`).
A ray that meets an opaque surface (or a mirror) first brings no daylight: whatever that
surface sends on is the radiosity solve's business.

The sky at a point x with unit normal n (irradiance, lux)::

    E_sky(x) = integral over the hemisphere of L(w) V(x, w) cos theta dw

with L the sky's ``environment`` and V the light a ray lets through (1 open, T_slab through
panes, 0 blocked). The hemisphere is split in two (`radiosity.transport.portals`): the
directions through the scene's openings (its portals: panes and gaps), sampled over each
opening's solid angle from x by Arvo's spherical triangles on a jittered grid, weight
Omega / (N c) cos theta; and all other directions, by stratified cosine-distributed rays
(Malley's method, `raytrace.sampling.cosine_hemisphere`) that skip the portals' directions,
weight pi / N. Each direction is counted once; inside a closed room the second part sees
nothing, so the sky component carries only the (small) noise of sampling the openings
themselves. On elements the second part first casts a pilot of few rays and the full count
only where the pilot sees the sky, else (by Russian roulette, to stay unbiased) with
probability `ELEMENT_ROULETTE`.
Light through open gaps is "direct"; light through panes is "caustic" (DESIGN: from a source by
way of specular surfaces only), so illuminance = direct + caustic + indirect holds.

The sun (`sun_irradiance`): one shadow ray per point toward it, E_dn max(0, n . s) times what
the ray lets through (1 in the open, the panes' slab transmittance through glass, 0 behind
anything opaque); a point source at infinity (sharp penumbrae). It is the one function that
casts the sun's direct light, on elements and on grid points alike, so the beam tracer can
replace its through-pane part with sharp-edged caustic polygons.

`element_first_shot` is the solve's daylight stage: the elements' first shot and the summary's
record of what ran.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: hemisphere rays (the directions outside the portals) per element sample point where the
#: pilot sees the sky (2 x 2 points per element)
ELEMENT_SKY_RAYS = 64
#: rays over the portals per element sample point (4 x 4 strata)
ELEMENT_PORTAL_RAYS = 16
#: hemisphere pilot rays per element sample point (4 x 4 strata)
ELEMENT_PILOT_RAYS = 16
#: where the pilot sees no sky, the full hemisphere count still runs with this probability
#: (weighted by its inverse: the estimate stays unbiased where an opening was not found)
ELEMENT_ROULETTE = 0.125
#: hemisphere rays per grid point (64 x 64 strata) for the directions outside the portals: the
#: whole sky component at a point outside the room, none of it inside a closed one
GRID_SKY_RAYS = 4096
#: at least this many rays over the portals per grid point (32 x 32 strata; the preset's rays
#: per element where more: 2048 at fine, 8192 at reference): the sky component of a point
#: beside a glazed facade opening to 0.33 % at the 95th percentile (0.15 % at 4096), of the
#: daylit office's work plane to 0.5 % (0.18 %); benchmarks/daylight.py, benchmarks/sky_sampling.py
GRID_PORTAL_RAYS = 1024
#: rays per block of the estimator (memory: about 100 bytes a ray)
RAY_BLOCK = 1 << 20


@dataclass
class Openings:
    """The scene's shadow rays toward the outside.

    engine : raytrace.intersect.Intersector; tri_owner : (nt,) the patch or element of each
    triangle; owner_normal : (n, 3) unit normals; spec : radiosity.scene.materials
    .SpecularPatches per owner, or None (no panes); offset : metres, ray origins off surfaces;
    portals : radiosity.transport.portals.Portals, the openings sampled by solid angle (None:
    the whole hemisphere by cosine-weighted rays)
    """

    engine: object
    tri_owner: np.ndarray
    owner_normal: np.ndarray
    spec: object
    offset: float
    portals: object = None

    def passing(self, origins, dirs) -> tuple[np.ndarray, np.ndarray]:
        """Rays (m, 3) origins, (m, 3) unit directions toward the outside: (free (m,), 1.0 where
        the ray leaves the scene without meeting anything, else 0; through (m,), the panes'
        transmittance product where the first thing met is a pane and only panes follow)."""
        from radiosity.scene.materials import PANE
        from radiosity.transport.specular import transmission
        from raytrace.optics import fresnel

        hits = self.engine.intersect(origins, dirs)
        free = (~hits.hit).astype(np.float64)
        through = np.zeros(len(origins))
        if self.spec is None or not np.any(self.spec.kind == PANE):
            return free, through
        owner = np.where(hits.hit, self.tri_owner[np.maximum(hits.triangle, 0)], 0)
        first_pane = np.nonzero(hits.hit & (self.spec.kind[owner] == PANE))[0]
        if len(first_pane):
            # the first pane's slab transmittance here (its hit is known), the rest of the way
            # by the shadow-ray rule of radiosity.transport.specular.transmission
            own, d = owner[first_pane], dirs[first_pane]
            cos = np.abs(np.einsum("ij,ij->i", d, self.owner_normal[own]))
            t_first = fresnel.slab(cos, self.spec.ior[own], self.spec.transmittance[own])[1]
            past = origins[first_pane] + (hits.t[first_pane] + self.offset)[:, None] * d
            through[first_pane] = t_first * transmission(self.engine, self.tri_owner, self.owner_normal,
                                                         self.spec, past, d, np.inf, self.offset)
        return free, through


def mesh_openings(mesh, spec, scene=None, envelope=None) -> Openings:
    """Openings over a `radiosity.mesh.build.Mesh` (``spec``: per patch, or None), with the
    portals of ``scene`` (None: none, the hemisphere's rays only); ``envelope``: the scene's
    `radiosity.mesh.envelope.Envelope` where the caller has it (None: built here). A refined
    mesh has the same patches, so its openings are those of the mesh it was refined from."""
    from radiosity.scene import tolerances
    from radiosity.transport.portals import scene_portals
    from raytrace.intersect import Intersector

    triangles, tri_patch = mesh.patch_triangles()
    engine = Intersector(triangles)
    return Openings(engine, tri_patch, mesh.patch_normal,
                    spec if spec is not None and spec.any else None,
                    tolerances.SURFACE_OFFSET * mesh.diagonal,
                    scene_portals(scene, engine, envelope) if scene is not None else None)


@dataclass(frozen=True)
class PatchSky:
    """A table of sky patches handed in as data, in place of a luminance function: ``columns``
    maps unit directions (m, 3), scene frame, to their column (m,) int64 (a sky patch, or the
    ground's), ``n`` the columns. The estimators then tally each sample's weight in its column
    instead of weighing it by a luminance: per point (n,) lux per cd/m2 of each column, the
    daylight coefficients' first shot (`radiosity.daylight.coefficients`)."""

    columns: object
    n: int

    def tally(self, point, weight, dirs, free, through, b) -> tuple[np.ndarray, np.ndarray]:
        """(open (b, n), panes (b, n)): the samples' weights (s,) times what each ray lets
        through (free, through (s,)), summed per point (s,) < b and column."""
        idx = point * self.n + self.columns(dirs)
        return (np.bincount(idx, weight * free, minlength=b * self.n).reshape(b, self.n),
                np.bincount(idx, weight * through, minlength=b * self.n).reshape(b, self.n))


def _zeros(sky, m: int) -> np.ndarray:
    """The estimators' accumulator of m points: (m,) lux, or (m, n) for a `PatchSky`."""
    return np.zeros((m, sky.n)) if isinstance(sky, PatchSky) else np.zeros(m)


def sky_irradiance(points, normals, sky, openings: Openings, n_rays: int, *, portal_rays: int = 0,
                   pilot_rays: int = 0, roulette: float = 1.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The sky's (and the ground's) irradiance at points (m, 3) m with unit normals (m, 3):
    returns (through open gaps (m,) lux, through panes (m,) lux); for a `PatchSky`, per column
    (m, n) lux per cd/m2 of each patch (the daylight coefficients' first shot).

    portal_rays : rays a point over the openings' solid angle (rounded down to a square), where
        ``openings`` has portals; 0: none, and the hemisphere's rays cover every direction
    n_rays : stratified cosine-weighted rays a point for the other directions (rounded down to
        a square)
    pilot_rays : 0, or a first pass of this many hemisphere rays; the ``n_rays`` pass then runs
        where the pilot saw the sky, and elsewhere with probability ``roulette`` (weight 1 /
        roulette), so the estimate stays unbiased
    """
    m = len(points)
    open_, panes = _zeros(sky, m), _zeros(sky, m)
    if m == 0:
        return open_, panes
    points = np.asarray(points, dtype=np.float64)
    normals = np.asarray(normals, dtype=np.float64)
    origins = points + openings.offset * normals
    portals = openings.portals if portal_rays > 0 and openings.portals is not None and openings.portals.any else None
    rng = np.random.default_rng(seed)
    if portals is None:
        o, p = _complement(origins, normals, sky, openings, None, n_rays, pilot_rays, roulette, rng)
        return o, p
    # inside a closed shell the sky comes through the shell's own openings alone, and every
    # other direction is blocked: only those openings are sampled, no hemisphere rays
    shell = portals.enclosing(origins)
    for i in np.unique(shell):
        at = np.nonzero(shell == i)[0]
        ports = portals if i < 0 else portals.subset(portals.shells[i][1])
        o, p = _portal_part(origins[at], normals[at], sky, openings, ports, portal_rays, rng)
        open_[at] += o
        panes[at] += p
    rest = np.nonzero(shell < 0)[0]
    if len(rest):
        o, p = _complement(origins[rest], normals[rest], sky, openings, portals, n_rays, pilot_rays,
                           roulette, rng)
        open_[rest] += o
        panes[rest] += p
    return open_, panes


def _complement(origins, normals, sky, openings, portals, n_rays, pilot_rays, roulette, rng):
    """The directions outside the portals, with or without the pilot: (open (m,), panes (m,))."""
    m = len(origins)
    if pilot_rays <= 0:
        o, p, _ = _hemisphere_part(origins, normals, sky, openings, portals, n_rays, rng)
        return o, p
    o, p, seen = _hemisphere_part(origins, normals, sky, openings, portals, pilot_rays, rng)
    # pooled by ray count: (1 - f) pilot + f G, with G the full pass where the pilot saw the sky,
    # the full pass / roulette where it won the roulette (the pilot reads 0 there), else 0: E[G]
    # is the hemisphere's part whether or not the pilot saw it, so the mean stays right
    n_p, n_f = math.isqrt(int(pilot_rays)) ** 2, max(1, math.isqrt(int(n_rays))) ** 2
    f = n_f / (n_p + n_f)
    lucky = ~seen & (rng.random(m) < roulette)
    again = np.nonzero(seen | lucky)[0]
    o, p = (1.0 - f) * o, (1.0 - f) * p
    if len(again):
        o2, p2, _ = _hemisphere_part(origins[again], normals[again], sky, openings, portals, n_rays, rng)
        scale = np.where(lucky[again], f / roulette, f).reshape((-1,) + (1,) * (o2.ndim - 1))
        o[again] += scale * o2
        p[again] += scale * p2
    return o, p


def _portal_part(origins, normals, sky, openings, portals, n_rays, rng):
    """The directions through the portals: (open (m,), panes (m,)) lux."""
    from radiosity.transport.portals import portal_samples

    m = len(origins)
    side = max(1, math.isqrt(int(n_rays)))
    n = side * side
    cells = np.arange(n)
    open_, panes = _zeros(sky, m), _zeros(sky, m)
    per = max(1, RAY_BLOCK // n)
    for s in range(0, m, per):
        o, nn = origins[s:s + per], normals[s:s + per]
        b = len(o)
        u = np.empty((b, n, 2))
        u[..., 0] = ((cells % side)[None] + rng.random((b, n))) / side
        u[..., 1] = ((cells // side)[None] + rng.random((b, n))) / side
        dirs, weight = portal_samples(o, nn, portals, u)
        live = np.nonzero(weight.ravel() > 0)[0]
        if not len(live):
            continue
        d = dirs.reshape(-1, 3)[live]
        free, through = openings.passing(np.repeat(o, n, axis=0)[live], d)
        point = live // n
        if isinstance(sky, PatchSky):
            open_[s:s + per], panes[s:s + per] = sky.tally(point, weight.ravel()[live], d, free, through, b)
            continue
        L = np.zeros(len(live))
        lit = (free + through) > 0
        L[lit] = sky.environment(d[lit])
        w = weight.ravel()[live] * L
        open_[s:s + per] = np.bincount(point, w * free, minlength=b)
        panes[s:s + per] = np.bincount(point, w * through, minlength=b)
    return open_, panes


def _hemisphere_part(origins, normals, sky, openings, portals, n_rays, rng):
    """Stratified cosine-weighted rays outside the portals: (open (m,), panes (m,) lux, saw
    (m,) bool: some ray let light through)."""
    from raytrace.sampling import cosine_hemisphere, frame_from_normal

    m = len(origins)
    open_, panes = _zeros(sky, m), _zeros(sky, m)
    saw = np.zeros(m, dtype=bool)
    side = max(1, math.isqrt(int(n_rays)))
    n = side * side
    cells = np.arange(n)
    per = max(1, RAY_BLOCK // n)
    for s in range(0, m, per):
        o, nn = origins[s:s + per], normals[s:s + per]
        b = len(o)
        u1 = ((cells % side)[None] + rng.random((b, n))) / side
        u2 = ((cells // side)[None] + rng.random((b, n))) / side
        local = cosine_hemisphere(u1.ravel(), u2.ravel()).reshape(b, n, 3)
        t, bt = frame_from_normal(nn)
        dirs = (local[..., 0:1] * t[:, None] + local[..., 1:2] * bt[:, None]
                + local[..., 2:3] * nn[:, None])
        dirs /= np.linalg.norm(dirs, axis=2)[..., None]
        if portals is not None:
            from radiosity.transport.portals import in_portals

            live = np.nonzero(~in_portals(o, nn, dirs, portals).ravel())[0]
        else:
            live = np.arange(b * n)
        if not len(live):
            continue
        d = dirs.reshape(-1, 3)[live]
        free, through = openings.passing(np.repeat(o, n, axis=0)[live], d)
        seen = free + through
        lit = seen > 0
        point = live // n
        saw[s:s + per] = np.bincount(point, lit, minlength=b) > 0
        if isinstance(sky, PatchSky):
            o_, p_ = sky.tally(point, np.ones(len(live)), d, free, through, b)
            open_[s:s + per], panes[s:s + per] = np.pi / n * o_, np.pi / n * p_
            continue
        L = np.zeros(len(live))
        L[lit] = sky.environment(d[lit])
        open_[s:s + per] = np.pi / n * np.bincount(point, L * free, minlength=b)
        panes[s:s + per] = np.pi / n * np.bincount(point, L * through, minlength=b)
    return open_, panes, saw


@dataclass(frozen=True)
class Daylight:
    """A scene's daylight, handed in as data (module doc): the sky (with its ground lit; its
    ``environment(dirs)`` the luminance, cd/m2), the sun (``direction`` (3,), unit toward it,
    ``direct_normal_illuminance`` lux; or None), the scene's up (3,) and the unobstructed
    horizontal illuminance E_h = E_h,sky + E_dn sin(altitude) (lux) that daylight factors
    divide by."""

    sky: object
    sun: object
    up: np.ndarray
    unobstructed: float

    def irradiance(self, points, normals, openings: Openings, n_rays: int, *, portal_rays: int = 0,
                   pilot_rays: int = 0, roulette: float = 1.0, seed: int = 0,
                   sun_panes: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Sky plus sun at points: (through open gaps (m,) lux, through panes (m,) lux); the
        ray counts as `sky_irradiance` takes them. sun_panes False: the sun's light through
        panes is left out (the beam tracer casts it, with sharp edges:
        radiosity.daylight.sun.sun_source)."""
        open_, panes = sky_irradiance(points, normals, self.sky, openings, n_rays, portal_rays=portal_rays,
                                      pilot_rays=pilot_rays, roulette=roulette, seed=seed)
        if self.sun is not None:
            so, sp = sun_irradiance(points, normals, self.sun, openings, self.up)
            open_, panes = open_ + so, panes + (sp if sun_panes else 0.0)
        return open_, panes


def element_daylight(mesh, daylight: Daylight, spec, hidden, scene=None, *, openings: Openings | None = None,
                     per_side: int = 2, rays_per_point: int | None = None, portal_rays: int | None = None,
                     pilot_rays: int | None = None, seed: int = 0, sun_panes: bool = True):
    """The daylight first shot on the elements: (through open gaps (ne,) lux, through panes
    (ne,) lux), each the mean over per_side^2 sample points of an element (points under a
    solid standing on the element left out, as `radiosity.transport.luminaires.element_direct`
    does); zero on hidden elements and on panes (what reaches a pane passes through it and is
    counted where it lands). ``spec``: per patch, or None. ``scene``: whose openings are
    sampled as portals (None: the hemisphere's rays only); ``openings``: the `mesh_openings`
    of mesh, spec and scene, where the caller has them already. Ray counts per sample point
    (None: the module's ELEMENT_* counts, read at the call)."""
    from radiosity.transport.luminaires import element_points, uncovered_weights
    from radiosity.scene.materials import PANE

    openings = openings if openings is not None else mesh_openings(mesh, spec, scene)
    pts, k = element_points(mesh, per_side)
    normals = np.repeat(mesh.elem_normal, k, axis=0)
    weights = uncovered_weights(pts, normals, openings.engine, openings.offset, k)
    open_, panes = daylight.irradiance(
        pts, normals, openings, ELEMENT_SKY_RAYS if rays_per_point is None else rays_per_point,
        portal_rays=ELEMENT_PORTAL_RAYS if portal_rays is None else portal_rays,
        pilot_rays=ELEMENT_PILOT_RAYS if pilot_rays is None else pilot_rays,
        roulette=ELEMENT_ROULETTE, seed=seed, sun_panes=sun_panes)
    skip = np.asarray(hidden, dtype=bool).copy()
    if openings.spec is not None:
        skip |= openings.spec.kind[mesh.elem_patch] == PANE
    out = []
    for h in (open_, panes):
        h = (h * weights).reshape(-1, k).sum(axis=1)
        out.append(np.where(skip, 0.0, h))
    return out[0], out[1]


def sun_irradiance(points, normals, sun, openings, up) -> tuple[np.ndarray, np.ndarray]:
    """The sun's direct irradiance (m,) lux at points (m, 3) m with unit normals (m, 3):
    (through open gaps, through panes). sun : ``direction`` (3,) unit toward it and
    ``direct_normal_illuminance`` lux (`Daylight.sun`); ``openings``: `Openings` (the scene's
    shadow rays). Zero with the sun below the horizon."""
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


def element_first_shot(scene, mesh, daylight: Daylight, spec, hidden, *, openings: Openings | None = None,
                       seed: int = 0, sun_panes: bool = True):
    """The solve's daylight stage on the elements: (open (ne,) lux, panes (ne,) lux, the
    `Openings` it cast through, info dict).

    daylight : the scene's `Daylight`; spec : per patch, or None; hidden : (ne,) bool;
    openings : `mesh_openings` (mesh, spec, scene) where the caller has them (None: made here)
    info : {"ran": [...], "skipped": {stage: reason}, "E_h_unobstructed": lux, "sky": {...,
    "openings": {"panes": n, "gaps": n, "gap_area_m2": m2}, "rays_per_element": {...}},
    "sun": {...}, "entering_lm": luminous flux landing on the elements}
    """
    openings = openings if openings is not None else mesh_openings(mesh, spec, scene)
    open_, panes = element_daylight(mesh, daylight, spec, hidden, scene, openings=openings, seed=seed,
                                    sun_panes=sun_panes)
    ran, skipped = [], {}
    if scene.sky is not None:
        ran.append("sky_light")
    else:
        skipped["sky_light"] = "no [sky] in the scene"
    sun = daylight.sun
    if sun is None:
        skipped["sun_light"] = "no [sun] in the scene"
    elif float(sun.direction @ daylight.up) <= 0:
        skipped["sun_light"] = "the sun is below the horizon at the [site] time"
    else:
        ran.append("sun_light")
    sky = daylight.sky
    info = {
        "ran": ran, "skipped": skipped,
        "E_h_unobstructed": daylight.unobstructed,
        "sky": {"model": sky.model, "type": sky.cie_type,
                "horizontal_illuminance": sky.horizontal_illuminance,
                "zenith_luminance": sky.zenith_luminance if sky.horizontal_illuminance > 0 else 0.0,
                "ground_luminance": sky.ground_luminance,
                "openings": _openings_record(openings.portals),
                "rays_per_element": {  # per element: 2 x 2 sample points
                    "portals": 4 * int(np.sqrt(ELEMENT_PORTAL_RAYS)) ** 2,
                    "hemisphere_pilot": 4 * int(np.sqrt(ELEMENT_PILOT_RAYS)) ** 2,
                    "hemisphere": 4 * int(np.sqrt(ELEMENT_SKY_RAYS)) ** 2}},
        "sun": None if sun is None else {"direction": sun.direction.tolist(),
                                         "direct_normal_illuminance": sun.direct_normal_illuminance,
                                         "altitude_deg": float(np.degrees(np.arcsin(np.clip(
                                             sun.direction @ daylight.up, -1, 1))))},
        "entering_lm": float((mesh.elem_area * (open_ + panes)).sum()),
    }
    return open_, panes, openings, info


def refined_first_shot(mesh, scene, daylight: Daylight, spec, hidden, openings: Openings, *,
                       sun_panes: bool = True) -> np.ndarray:
    """The daylight first shot of a refinement round's new elements, (ne, 3) lux: open + panes
    (the solve needs the total; `element_first_shot` on the final mesh splits it), seed 1."""
    o, p = element_daylight(mesh, daylight, spec, hidden, scene, openings=openings, seed=1, sun_panes=sun_panes)
    return np.repeat((o + p)[:, None], 3, axis=1)


def _openings_record(portals) -> dict:
    """What the sky is sampled through (radiosity.transport.portals): the panes and the gaps
    found in the envelope, and the gaps' area (m2)."""
    from radiosity.transport.portals import GAP, PANE

    gaps = np.nonzero(portals.kind == GAP)[0]
    tri = portals.triangles[np.isin(portals.opening, gaps)]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
    return {"panes": int(np.sum(portals.kind == PANE)), "gaps": int(len(gaps)), "gap_area_m2": float(area)}
