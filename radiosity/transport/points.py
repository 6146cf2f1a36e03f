"""Light at points: one `PointLight` per solution, set up once, whose methods serve the plane
grids, the vertical grids, the cylindrical illuminance E_z, the spectral channels, the task
areas' zones and the eyes of the glare ratings alike.

Illuminance at a sensor point = direct + caustic + indirect:
- direct: luminaires by shadow rays (exact point-source law I cos / d^2, the
  `raytrace.emitters.PointEmitter` the solve and the renderer evaluate), emitting surfaces by
  stratified shadow rays to points on their `raytrace.emitters.AreaEmitter` (soft shadows);
  the daylight through open gaps;
- caustic: the luminaires' (and the sun's) light by way of planar mirrors and panes, from the
  beams of `radiosity.transport.beams` (`caustic_at_points`: the image source's law inside each
  beam); the emitters' images in mirrors; the daylight through panes; the illumination maps'
  light through glass solids and faceted mirrors on plane grids (`maps`, each grid a receiver
  crossed by the maps' rays, `radiosity.transport.sensor_maps.grid_caustic`);
- indirect: gathered from the solution with stratified cosine-weighted rays from the point,
  each reading the reflected radiosity (B - E) of the element it hits: H = mean(B - E), through
  mirrors and panes by ray trees (`gather_indirect`);
- daylight (handed in as data: a `radiosity.transport.sky.Daylight`): the sky through the
  scene's openings sampled over their solid angles from the point, the rest of the hemisphere
  by stratified cosine-weighted rays, the sun by a shadow ray (`radiosity.transport.sky`).
  `daylight_lux` is the daylight alone at a point: its direct part plus the gather of the
  daylight's own solve (`radiosity.results.solution.Solution.daylight_radiosity`; the same
  rays as the gather of the whole solution), what the daylight factor divides.

The cylindrical illuminance (EN 12464-1), E_z = (1/pi) integral L sin(theta) dOmega (theta from
the vertical): a luminaire's straight light exactly, I sin(gamma) / (pi d^2) by its shadow
segment toward a vertical plane facing it; every other part (emitting surfaces, daylight,
caustics, the gather) as the mean of the vertical illuminance over `CYLINDER_AZIMUTHS`
directions (that mean is E_z; the discrete mean of a point-like source's cosine lobe is within
1.3 % of it at 16 directions, extended sources' much closer; the gather's rays split over the
directions). The spectral scene's channels at points weigh each part by its own spectrum
(`radiosity.transport.spectral`; the gather reads the spectral solution): melanopic EDI.

Points (k, 3) m, unit normals (k, 3); light (k, 3) lux RGB, or (k,) lux white (the daylight's
parts, luminaires' before their scale).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from radiosity.scene import tolerances
from raytrace.optics.colour import LUMINOUS

#: the vertical directions the cylindrical illuminance averages over (parts other than the
#: luminaires' straight light, which is exact)
CYLINDER_AZIMUTHS = 16
#: the fewest gather rays per direction of a cylindrical point
MIN_CYLINDER_RAYS = 64


class SceneRays:
    """An Embree intersector over a solution's (or a mesh's) elements, mapping hits back to
    elements; with mirrors or panes in the scene (``spec``: per-element kinds), shadow rays pass
    through panes and gathers follow mirrors and panes.

    sol : anything with the elements' ``vertices`` (nv, 3) m, ``elem_corners`` (ne, 4),
    ``normal`` (ne, 3) and ``centroid`` (ne, 3) (a `Solution`; `of_mesh` for a Mesh), kept as
    ``vertices``, ``elem_corners``, ``normals``, ``centroids``."""

    def __init__(self, sol, spec=None):
        self._setup(sol.vertices, sol.elem_corners, sol.normal, sol.centroid, spec)

    @classmethod
    def of_mesh(cls, mesh, spec=None) -> "SceneRays":
        """The SceneRays of a `radiosity.mesh.build.Mesh`'s elements (``spec`` per element)."""
        rays = cls.__new__(cls)
        rays._setup(mesh.vertices, mesh.elem_corners, mesh.elem_normal, mesh.elem_centroid, spec)
        return rays

    def _setup(self, vertices, corners, normals, centroids, spec):
        from raytrace.intersect import Intersector

        quad = corners[:, 3] >= 0
        tris = np.concatenate([corners[:, :3], corners[quad][:, [0, 2, 3]]])
        self.tri_elem = np.concatenate([np.arange(len(corners)), np.nonzero(quad)[0]])
        self.engine = Intersector(vertices[tris])
        self.diagonal = float(np.linalg.norm(np.ptp(vertices, axis=0)))
        self.offset = tolerances.SURFACE_OFFSET * self.diagonal
        self.spec = spec if spec is not None and spec.any else None
        self.vertices, self.elem_corners, self.normals, self.centroids = vertices, corners, normals, centroids

    def visibility(self):
        """A shadow-ray visibility through panes (None when the scene has none)."""
        from functools import partial

        from radiosity.scene.materials import PANE
        from radiosity.transport.specular import transmission

        if self.spec is None or not np.any(self.spec.kind == PANE):
            return None
        return partial(transmission, self.engine, self.tri_elem, self.normals, self.spec,
                       offset=self.offset)


def gather_indirect(points, normals, sol, rays: SceneRays, n_rays: int, *, seed=0,
                    specular_depth: int = 4, specular_threshold: float = 1e-3,
                    imaged: bool = False):
    """Indirect irradiance (k, c) lux at points (c = 3 RGB channels, or those of ``sol``'s
    radiosity: a spectral solution's, several stacked): mean reflected radiosity (B - E) over
    stratified cosine-weighted rays, followed through mirrors and panes by ray trees of at most
    ``specular_depth`` specular bounces, branches below ``specular_threshold`` of a primary
    ray's weight dropped (the ``[solve]`` settings of the same names). ``sol``: anything with
    ``radiosity`` and ``emittance`` (ne, c). ``imaged``: the emitters seen in mirrors are in the
    caustic part (image emitters, `radiosity.transport.image_emitters`), so reflected paths read
    B - E as well."""
    from raytrace.sampling import cosine_hemisphere, frame_from_normal

    k = len(points)
    reflected = np.clip(sol.radiosity - sol.emittance, 0.0, None)
    out = np.zeros((k, reflected.shape[1]))  # 3 (RGB), or a spectral solution's channels
    if k == 0:
        return out
    side = max(1, int(math.isqrt(n_rays)))
    n = side * side
    per = max(1, (1 << 20) // n)
    rng = np.random.default_rng(seed)
    cells = np.arange(n)
    for s in range(0, k, per):
        p = points[s:s + per]
        nn = normals[s:s + per]
        m = len(p)
        u1 = ((cells % side)[None] + rng.random((m, n))) / side
        u2 = ((cells // side)[None] + rng.random((m, n))) / side
        local = cosine_hemisphere(u1.ravel(), u2.ravel()).reshape(m, n, 3)
        t, b = frame_from_normal(nn)
        dirs = local[..., 0:1] * t[:, None] + local[..., 1:2] * b[:, None] + local[..., 2:3] * nn[:, None]
        origins = np.repeat(p + rays.offset * nn, n, axis=0)
        if rays.spec is not None:
            # through mirrors and panes: each branch reads what it lands on, weighted
            from radiosity.formfactors.ray_trees import trace_tree

            owner = np.repeat(np.arange(m), n)
            r, e, w, _, mirrored = trace_tree(rays.engine, rays.tri_elem, rays.normals, rays.spec,
                                              origins, dirs.reshape(-1, 3), owner, 1.0 / n,
                                              rays.offset, specular_depth, specular_threshold, deposit="radiance",
                                              reflections=True)
            # an emitter seen in a mirror is not in the direct part (straight shadow rays, also
            # through panes), so a reflected path reads its whole radiosity
            seen = np.where(mirrored[:, None] & (not imaged), sol.radiosity[e], reflected[e])
            acc = np.zeros((m, reflected.shape[1]))
            np.add.at(acc, r, w[:, None] * seen)
            out[s:s + per] = acc
            continue
        hits = rays.engine.intersect(origins, dirs.reshape(-1, 3))
        elem = np.where(hits.hit & ~hits.backface, rays.tri_elem[np.maximum(hits.triangle, 0)], -1)
        val = np.where((elem >= 0)[:, None], reflected[np.maximum(elem, 0)], 0.0)
        out[s:s + per] = val.reshape(m, n, -1).mean(axis=1)
    return out


def specular_bounds(summary, settings) -> tuple[int, float]:
    """(specular_depth, specular_threshold) from ``settings``, else the solution's ``summary``
    (its "settings"), else the Settings defaults."""
    from radiosity.scene.settings import Settings

    if settings is not None:
        return int(settings.specular_depth), float(settings.specular_threshold)
    solved = (summary or {}).get("settings") or {}
    fields = Settings.__dataclass_fields__
    return (int(solved.get("specular_depth", fields["specular_depth"].default)),
            float(solved.get("specular_threshold", fields["specular_threshold"].default)))


@dataclass
class Parts:
    """The light at k points, its parts kept apart.

    straight : (n_sources, k) lux, each luminaire's straight light before its scale
    beams : (n_beam_sources, k) lux by way of mirrors and panes (the beams), before each scale
    day_open, day_panes : (k,) lux of the sky and the sun through gaps and through panes
    emitters : (k, 3) lux, the emitting surfaces straight; emitters_caustic (k, 3) by way of
        mirrors and panes; maps (k, 3): the illumination maps' light
    indirect : (k, 3) lux RGB gather; indirect_channels (k, C) the spectral gather or None;
        indirect_daylight (k, 3) lux the gather of the daylight alone, or None (not asked, or
        the solution has no daylight solve where it needs one)
    left_out : names of parts not evaluated at these points (and why)
    """

    straight: np.ndarray
    beams: np.ndarray | None
    day_open: np.ndarray
    day_panes: np.ndarray
    emitters: np.ndarray
    emitters_caustic: np.ndarray
    maps: np.ndarray
    indirect: np.ndarray
    indirect_channels: np.ndarray | None = None
    indirect_daylight: np.ndarray | None = None
    left_out: list = field(default_factory=list)


class _Channels:
    """A stand-in solution for the gather: channels as ``radiosity`` and ``emittance`` (what
    `gather_indirect` reads)."""

    def __init__(self, radiosity, emittance):
        self.radiosity, self.emittance = radiosity, emittance


class PointLight:
    """Everything the light at the points of one solution needs, set up once: the intersector
    over its elements, the luminaires' sources, the caustic beams, the emitting surfaces'
    samples and their images in mirrors, the daylight's openings, the illumination maps' objects.

    scene, sol : the scene and its `radiosity.results.solution.Solution`
    daylight : the scene's `radiosity.transport.sky.Daylight` (data: the sky's luminance
        function, the sun) or None; sun : the sun as a beam source
        (`radiosity.transport.beams.DirectionalSource`) or None (no sun, or below the horizon)
    settings : Settings whose specular_depth and specular_threshold bound the ray trees (None:
        the solution's); dim : the what-if dimming; n_rays : gather rays a point;
    sky_rays : hemisphere rays a point for the sky outside the openings (None: n_rays, at
        least `radiosity.transport.sky.GRID_SKY_RAYS`);
    envelope : the scene's `radiosity.mesh.envelope.Envelope` (None: built when first needed)
    """

    def __init__(self, scene, sol, *, daylight=None, sun=None, settings=None, dim=None, n_rays: int = 1024,
                 sky_rays: int | None = None, envelope=None):
        from radiosity.scene.materials import has_specular, specular_patches
        from radiosity.transport import illumination_maps as imaps
        from radiosity.transport import sky
        from radiosity.transport.beams import plan_beams
        from radiosity.transport.emitting_surfaces import imaged_emitters
        from radiosity.transport.luminaires import element_emitter, make_sources, stratified_emitter_points

        self.scene, self.sol, self.dim, self.n_rays = scene, sol, dim, int(n_rays)
        self.settings = settings
        self.depth, self.threshold = specular_bounds(sol.summary, settings)
        spec = specular_patches(scene.materials, sol.material_id) if has_specular(scene.materials) else None
        self.rays = SceneRays(sol, spec)
        self.visibility = self.rays.visibility()
        self.sources = make_sources(scene, dim=dim)
        # glass solids and faceted mirrors are the illumination maps' (the beams see occluders there)
        self.objects = imaps.map_objects(scene) if spec is not None and self.sources else []
        self.sun = sun  # the sun through panes and by way of mirrors is the beams' too
        self.beam_sources = self.sources + ([sun] if sun is not None else [])
        self.trace, _ = plan_beams(scene, self.beam_sources, self.depth, self.threshold,
                                   absorbing={o.surface for o in self.objects})
        area, elem = element_emitter(sol.vertices, sol.elem_corners, sol.emittance, sol.hidden)
        self.samples = stratified_emitter_points(area, elem, sol.surface_id[elem])
        self.images = imaged_emitters(scene, sol.summary, self.depth, self.threshold) if spec is not None else None
        self._envelope = envelope
        self.daylight = daylight  # sky and sun: open gaps -> direct, panes -> caustic
        self.openings = None
        if daylight is not None:  # the sky through the openings by their solid angles
            from radiosity.transport.portals import scene_portals

            r = self.rays
            self.openings = sky.Openings(r.engine, r.tri_elem, r.normals, r.spec, r.offset,
                                         scene_portals(scene, r.engine, self.envelope))
        self._sky_rays, self._sky_least, self._portal_least = sky_rays, sky.GRID_SKY_RAYS, sky.GRID_PORTAL_RAYS
        self._gather = self._gather_source()

    @property
    def envelope(self):
        """The scene's `radiosity.mesh.envelope.Envelope` (solids, gaps), built once."""
        if self._envelope is None:
            from radiosity.mesh.envelope import scene_envelope

            self._envelope = scene_envelope(self.scene)
        return self._envelope

    @property
    def unobstructed(self) -> float | None:
        """E_h of the unobstructed sky and sun (lux) where the scene has a [sky], else None."""
        return self.daylight.unobstructed if self.daylight is not None and self.scene.sky is not None else None

    def _gather_source(self):
        """What the gather reads: the solution, with the daylight's own radiosity stacked beside
        it where the daylight factor needs it (one set of rays for both)."""
        sol = self.sol
        self._daylight_gather = "none"
        if self.unobstructed is None:
            return sol
        other = bool(self.sources) or bool(np.any(sol.emittance > 0))
        if not other:
            self._daylight_gather = "whole"  # all the light is the daylight
            return sol
        if getattr(sol, "daylight_radiosity", None) is None:
            return sol  # a solution without the daylight's solve: no daylight factor
        self._daylight_gather = "stacked"
        return _Channels(np.concatenate([sol.radiosity, sol.daylight_radiosity], axis=1),
                         np.concatenate([sol.emittance, np.zeros_like(sol.emittance)], axis=1))

    # -----------------------------------------------------------------------------------------

    def _rays_for(self, n_rays, sky_rays, portal_rays):
        """(sky rays, portal rays) a point for ``n_rays`` gather rays (module constants as read
        when this light was set up; explicit counts win)."""
        sky_n = sky_rays or self._sky_rays or max(n_rays, self._sky_least)
        if portal_rays is None:
            portal_rays = max(int(n_rays), int(self._portal_least)) if self._portal_least > 0 else 0
        return sky_n, int(portal_rays)

    def _others(self, pts, normals, n_rays: int, seed: int, *, channels: bool, sky_rays=None,
                portal_rays=None) -> Parts:
        """Every part but the luminaires' straight light and the maps, at points with normals
        (k, 3)."""
        from radiosity.transport.beams import caustic_at_points
        from radiosity.transport.luminaires import area_irradiance

        r = self.rays
        k = len(pts)
        emitters = area_irradiance(pts, normals, self.samples, r.engine, r.offset,
                                   visibility=None if self.images is not None else self.visibility)
        emit_caustic = np.zeros_like(emitters)
        if self.images is not None:  # the emitters by way of mirrors and panes, as the solve cast them
            if self.visibility is not None:
                emit_caustic += area_irradiance(pts, normals, self.samples, r.engine, r.offset,
                                                visibility=self.visibility) - emitters
            emit_caustic += self.images.light(pts, normals, r.engine, r.offset, r.diagonal, self.visibility)
        beams = caustic_at_points(self.trace, pts, normals, r.engine, r.offset) if self.trace is not None else None
        d_open, d_panes = np.zeros(k), np.zeros(k)
        if self.daylight is not None:
            sky_n, portal_n = self._rays_for(n_rays, sky_rays, portal_rays)
            d_open, d_panes = self.daylight.irradiance(pts, normals, self.openings, sky_n, portal_rays=portal_n,
                                                       seed=seed,
                                                       sun_panes=not (self.trace is not None and self.sun is not None))
        gathered = gather_indirect(pts, normals, self._gather, r, n_rays, seed=seed, specular_depth=self.depth,
                                   specular_threshold=self.threshold, imaged=self.images is not None)
        indirect, day = gathered[:, :3], None
        if self._daylight_gather == "stacked":
            day = gathered[:, 3:]
        elif self._daylight_gather == "whole":
            day = indirect
        spectral = None
        if channels and self.sol.spectral is not None:
            spectral = self._gather_channels(pts, normals, n_rays, seed)
        return Parts(straight=np.zeros((len(self.sources), k)), beams=beams, day_open=np.asarray(d_open),
                     day_panes=np.asarray(d_panes), emitters=emitters, emitters_caustic=emit_caustic,
                     maps=np.zeros((k, 3)), indirect=np.ascontiguousarray(indirect), indirect_channels=spectral,
                     indirect_daylight=None if day is None else np.ascontiguousarray(day))

    def _gather_channels(self, pts, normals, n_rays, seed):
        """(k, C) the gather of the spectral solution's reflected radiosity, by the RGB gather's
        own rays (same seed: the same directions)."""
        sp = self.sol.spectral
        return gather_indirect(pts, normals, _Channels(sp.radiosity, sp.emittance), self.rays, n_rays, seed=seed,
                               specular_depth=self.depth, specular_threshold=self.threshold,
                               imaged=self.images is not None)

    # -----------------------------------------------------------------------------------------

    def plane(self, pts, normals, *, channels: bool = False, n_rays: int | None = None,
              sky_rays: int | None = None, portal_rays: int | None = None) -> Parts:
        """The parts at points (k, 3) with unit normals (k, 3) (the maps' light apart: `maps`).
        n_rays : gather rays a point (None: this light's); sky_rays, portal_rays : the sky's rays
        a point outside and through the openings (None: from n_rays, `_rays_for`)."""
        from radiosity.transport.luminaires import point_irradiance

        parts = self._others(pts, normals, self.n_rays if n_rays is None else int(n_rays), 0, channels=channels,
                             sky_rays=sky_rays, portal_rays=portal_rays)
        for i, src in enumerate(self.sources):
            parts.straight[i] = point_irradiance(src, pts, normals, self.rays.engine, self.rays.offset)
        return parts

    def cylindrical(self, pts, *, channels: bool = False) -> Parts:
        """The parts of the cylindrical illuminance E_z at points (k, 3) (the scene's up is the
        cylinder's axis): module doc."""
        from radiosity.scene.tasks import plan_axes
        from radiosity.transport.luminaires import point_irradiance

        up = np.asarray(self.scene.up, dtype=np.float64)
        e1, e2 = plan_axes(up)
        k = len(pts)
        n_dir = CYLINDER_AZIMUTHS
        rays = max(MIN_CYLINDER_RAYS, self.n_rays // n_dir)
        total = None
        for j in range(n_dir):
            phi = 2 * math.pi * (j + 0.5) / n_dir
            n = np.tile(math.cos(phi) * e1 + math.sin(phi) * e2, (k, 1))
            p = self._others(pts, n, rays, j, channels=channels, sky_rays=self._sky_rays or max(
                self.n_rays, self._sky_least), portal_rays=self._rays_for(self.n_rays, None, None)[1])
            total = p if total is None else _add(total, p)
        parts = _scale(total, 1.0 / n_dir)
        if self.objects:
            parts.left_out.append("illumination maps (glass solids, faceted mirrors): evaluated on plane grids only")
        for i, src in enumerate(self.sources):
            # toward the source, horizontally: the vertical plane that faces it takes I sin(gamma) / d^2
            h = np.asarray(src.position)[None, :] - pts
            h = h - (h @ up)[:, None] * up[None, :]
            length = np.linalg.norm(h, axis=1)
            facing = np.where(length[:, None] > 0, h / np.maximum(length, 1e-300)[:, None], e1[None, :])
            parts.straight[i] = point_irradiance(src, pts, facing, self.rays.engine, self.rays.offset) / math.pi
        return parts

    def maps(self, grids: list) -> list:
        """(k, 3) lux per grid (``grids``: (points (k, 3), axes (origin, u, v), shape (nu, nv))
        of each, all crossed by one set of the maps' rays): the illumination maps' light
        (`radiosity.transport.sensor_maps.grid_caustic`); zeros without map objects."""
        if not self.objects:
            return [np.zeros((len(g[0]), 3)) for g in grids]
        from radiosity.scene.settings import Settings
        from radiosity.transport import illumination_maps as imaps

        s = self.settings
        texel = (s.map_texel if s is not None else float((self.sol.summary or {}).get("settings", {}).get(
            "map_texel", Settings.__dataclass_fields__["map_texel"].default)))
        from radiosity.transport.sensor_maps import grid_caustic

        return grid_caustic(self.scene, grids, texel, self.depth, dim=self.dim)

    # -----------------------------------------------------------------------------------------

    def rgb(self, parts: Parts) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(direct, caustic, indirect), (k, 3) lux each: illuminance = direct + caustic +
        indirect (module doc)."""
        direct = parts.emitters.copy()
        caustic = parts.emitters_caustic.copy()
        for i, src in enumerate(self.sources):
            # straight: a pane shadows like any surface; its light is in the beams
            direct += parts.straight[i][:, None] * src.color
            if parts.beams is not None:
                caustic += parts.beams[i][:, None] * src.color
        if parts.beams is not None and self.sun is not None:
            caustic += parts.beams[len(self.sources)][:, None]  # the sun's beams (white)
        if self.daylight is not None:
            direct += parts.day_open[:, None]
            caustic += parts.day_panes[:, None]  # the sky and the sun through panes (white)
        if self.objects:
            caustic = caustic + parts.maps
        return direct, caustic, parts.indirect

    @property
    def all_daylight(self) -> bool:
        """Whether all the scene's light is the daylight (a [sky], no luminaire, no emitting
        surface): the daylight alone at a point is then its illuminance."""
        return self._daylight_gather == "whole"

    def daylight_lux(self, parts: Parts) -> np.ndarray | None:
        """(k,) lux of the daylight alone at the points: its direct part (the sky and the sun
        through gaps and panes, the sun's beams) plus the gather of the daylight's own solve.
        None where the scene has no [sky], or its solution has no daylight solve and needs one."""
        if parts.indirect_daylight is None:
            return None
        day = (parts.day_open + parts.day_panes)[:, None] + parts.indirect_daylight
        if parts.beams is not None and self.sun is not None:
            day = day + parts.beams[len(self.sources)][:, None] * self.sun.scale[None, :]
        return day @ LUMINOUS

    def channels(self, parts: Parts) -> np.ndarray:
        """(k, C) the light in the spectral solve's channels (luminous then melanopic per band)."""
        from radiosity.transport import spectral as sp
        from raytrace.optics import spectral as optics

        bands = self.sol.spectral.bands
        w_src = sp.source_weights(self.scene, self.sources, bands)
        y_src = sp.luminous_scale(self.sources)
        w_day = optics.band_weights(self.scene.spectral.daylight, bands)
        out = np.zeros((parts.indirect.shape[0], 2 * bands))
        for i in range(len(self.sources)):
            out += parts.straight[i][:, None] * (y_src[i] * w_src[i])[None, :]
            if parts.beams is not None:
                out += parts.beams[i][:, None] * (y_src[i] * w_src[i])[None, :]
        if parts.beams is not None and self.sun is not None:
            out += parts.beams[len(self.sources)][:, None] * (float(self.sun.scale @ LUMINOUS) * w_day)[None, :]
        out += (parts.day_open + parts.day_panes)[:, None] * w_day[None, :]
        d65 = optics.band_weights(optics.D65, bands)
        flux = np.array([s.lumens for s in self.sources]) * y_src if self.sources else np.zeros(0)
        out += sp.rgb_to_channels(parts.maps, sp.mixture_weights(w_src, flux, d65))
        lm = np.array([float(np.asarray(m.emittance) @ LUMINOUS) for m in self.scene.materials])
        w_emit = sp.mixture_weights(sp.emitter_weights(self.scene.materials, bands), lm, d65)
        out += sp.rgb_to_channels(parts.emitters + parts.emitters_caustic, w_emit)
        if parts.indirect_channels is not None:
            out += parts.indirect_channels
        return out


def _add(a: Parts, b: Parts) -> Parts:
    def plus(x, y):
        return None if x is None or y is None else x + y

    return Parts(straight=a.straight + b.straight, beams=plus(a.beams, b.beams), day_open=a.day_open + b.day_open,
                 day_panes=a.day_panes + b.day_panes, emitters=a.emitters + b.emitters,
                 emitters_caustic=a.emitters_caustic + b.emitters_caustic, maps=a.maps + b.maps,
                 indirect=a.indirect + b.indirect, indirect_channels=plus(a.indirect_channels, b.indirect_channels),
                 indirect_daylight=plus(a.indirect_daylight, b.indirect_daylight),
                 left_out=sorted(set(a.left_out) | set(b.left_out)))


def _scale(a: Parts, f: float) -> Parts:
    def times(x):
        return None if x is None else x * f

    return Parts(straight=a.straight * f, beams=times(a.beams), day_open=a.day_open * f, day_panes=a.day_panes * f,
                 emitters=a.emitters * f, emitters_caustic=a.emitters_caustic * f, maps=a.maps * f,
                 indirect=a.indirect * f, indirect_channels=times(a.indirect_channels),
                 indirect_daylight=times(a.indirect_daylight), left_out=a.left_out)
