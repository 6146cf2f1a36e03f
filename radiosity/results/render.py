"""Render a solved scene's views: the thin adapter from Scene + Solution to `raytrace.integrator`.

`render_views` is what ``radiosity render SCENE -o OUT [--view NAME] [--samples N]
[--exposure X] [--direct solution|rays] [--indirect solution|gather|photons]`` runs: for each ``[[views]]`` entry (or the one named)
it writes ``OUT/NAME.exr`` (float32 linear RGB, luminance in cd/m2 as Y) and ``OUT/NAME.png``
(tone-mapped), both atomically.

What the arrays hold (see `raytrace.integrator`)
---------------------------------------------------------------
* Geometry: every element of the solution as one (triangle) or two (quadrilateral, corners
  (0, 1, 2) and (0, 2, 3)) triangles, so a hit names its element and the element's corners.
* Self-emission ``Le = E / pi`` per element; the diffuse radiance ``(B - E) / pi`` per element and
  interpolated to the vertices (`Solution.vertex_values`: a least-squares plane per vertex,
  vertices shared within a planar polygon, hidden elements left out).
* ``direct="rays"`` (sharper shadows than the mesh): the renderer recomputes the direct
  irradiance at every diffuse hit by shadow rays to the emitting elements and the luminaires, so
  the solution must supply only the indirect part. The solution does not store the direct
  irradiance of its emitting surfaces separately (their light travels through the form
  factors), and its stored ``direct`` (the luminaires' first shot) may include light by way of
  mirrors (image sources), which shadow rays do not follow. So H_direct -- the straight direct
  irradiance from the emitting elements and the luminaires, exactly what the shadow rays add
  back -- is recomputed per element as the area average of the render's own estimator
  (`raytrace.lights.triangle_direct_irradiance`), and the diffuse radiance handed to the
  renderer becomes ``max(B - E - rho H_direct, 0) / pi``. The light added back at a hit,
  ``rho / pi * E_direct(x)``, is the subtracted term evaluated at the point instead of averaged
  over the element: over an element the two agree, so the direct light is counted once (the
  tests render both modes and compare). Light that reaches a surface through a clear pane is
  now the shadow rays' (`raytrace.panes`: they pass thin smooth panes by the slab
  transmittance, in the estimate of H_direct as in the render); light by way of a mirror, a
  rough pane or a glass solid stays in the solution's part. The sun (a ``[sun]`` above the
  horizon, `radiosity.daylight.sun.sun_source`) is a source of the shadow rays too
  (`raytrace.sun.SunLight`: its disc, sharp shadows), so H_direct holds its straight and
  through-pane light, which the solution carries in its first shot and ``Solution.caustic``.
* Materials: ``reflectance`` (the diffuse part, read from the solution), ``specular``,
  ``transmittance``, ``ior``, ``roughness`` per material. A transmitting surface that closes a
  solid (a ``box``, a closed ``mesh``: `radiosity.scene.geometry.closed_surfaces`) is glass
  with refraction; any other (a ``polygon``, an open mesh) is a thin pane, as
  `radiosity.transport.specular` models panes.
  The solve treats specular and transmitted light as absorbed (see `pipeline`), so a mirror's B is
  its diffuse part only and the renderer adds the specular paths on top. A glossy part rougher
  than `raytrace.optics.bsdf.GLOSSY_FOLD_ROUGHNESS` is folded into the solve's reflectance
  (rho + a s, a the lobe's albedo under diffuse light, so B holds it); ``diffuse_share`` =
  rho / (rho + a s) tells the renderer to show only
  the diffuse part of that B on camera paths, the lobe it draws carrying the rest. In
  ``direct="rays"`` the subtracted rho H_direct uses the solve's (folded) reflectance, so the
  share scales the indirect part consistently.
* Motion: a surface's ``motion`` (metres per unit shutter time) displaces its elements by
  ``motion * time`` over the view's shutter; the solution is the one at time 0.
* ``--indirect gather|photons`` (the two-pass modes of `raytrace.integrator`): the arrays are
  the ``direct="solution"`` ones (the whole diffuse radiance (B - E) / pi), the photon maps are
  built once per scene from the ``[photons]`` table and the preset
  (`radiosity.scene.photons.photon_settings`) and shared by its views. At the first diffuse
  hit of a camera path the renderer computes the direct light (shadow rays), the caustics (the
  caustic map) and the indirect light (the final gather: the solution, or the global map, where
  the gather rays land); it never reads the solution at that hit, so the solution's own
  caustics there (``Solution.caustic``, Wallace image sources) are not used, and the caustic map
  is the only carrier of light that reached that point from a source by way of specular surfaces
  only. Where the gather rays land the solution's (B - E) / pi (or the global map) is read
  whole: it carries the caustics that were reflected diffusely once more. The emitters' light
  at that hit is shared by the shadow rays and the gather rays that meet an emitter (multiple
  importance sampling, `raytrace.lights.direct_irradiance`), each weighted, so a gather ray
  adds an emitter's E / pi times its weight and never the whole. So every light path is
  counted once. ``--direct rays`` combines its shadow rays with one cosine ray per hit the
  same way (and so does H_direct, the same estimator).
* Daylight (a ``[sky]`` or ``[sun]``): a path that leaves the scene sees the sky above the
  horizon and the ground below it (`radiosity.daylight.sky_light.scene_environment` tabulates
  the sky into a `raytrace.environment.Environment`), so the sky shows through windows; the
  sky's light on surfaces is in the solution (its first shot), and so is the sun's in
  ``direct="solution"``; ``--direct rays`` and ``--indirect gather|photons`` trace the sun's
  shadow rays (``RenderScene.sun``) instead. The sun's disc is not drawn.
* A ``[medium]`` (`radiosity.scene.medium`): the render attenuates every ray segment and adds
  the light scattered into it (`raytrace.volume`: single scattering by shadow rays, the sun's
  included -- sun shafts through clear panes -- and multiple scattering from a volume photon
  map built once per scene and shared by the views); the solution the surfaces show was solved
  without it.
* Luminaires (photometric or bare point sources) are point lights of the ``direct="rays"`` pass,
  with the frames and scales of `radiosity.transport.luminaires.make_sources`. In ``direct="solution"`` their
  light is what the solution holds (point sources are not visible to camera or mirror rays).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from radiosity.scene.errors import InputError
from radiosity.scene.geometry import closed_surfaces

DIRECT_MODES = ("solution", "rays")
INDIRECT_MODES = ("solution", "gather", "photons")
#: stratified points per element triangle, and light samples per point, for H_direct
DIRECT_POINTS = 16
DIRECT_LIGHT_SAMPLES = 16


def element_triangles(solution):
    """Elements as triangles. Returns (triangles (nt, 3, 3) m, element (nt,) int64,
    half (nt,) int8: 0 = corners (0, 1, 2), 1 = corners (0, 2, 3) of a quadrilateral)."""
    corners = solution.elem_corners
    quad = np.flatnonzero(corners[:, 3] >= 0)
    idx = np.concatenate([corners[:, [0, 1, 2]], corners[quad][:, [0, 2, 3]]])
    elem = np.concatenate([np.arange(len(corners)), quad]).astype(np.int64)
    half = np.concatenate([np.zeros(len(corners), np.int8), np.ones(len(quad), np.int8)])
    return solution.vertices[idx], elem, half


def point_lights(scene) -> tuple:
    """The scene's luminaires for the render's shadow rays: the `raytrace.emitters.PointEmitter`s
    of `radiosity.transport.luminaires.make_sources` themselves (frames, photometry, dimming x
    colour), the very objects the solve's first shot and the sensor grids evaluate."""
    if not scene.luminaires:
        return ()
    from radiosity.transport.luminaires import make_sources

    return tuple(make_sources(scene))


def scene_arrays(scene, solution, *, direct: str = "solution", seed: int = 0):
    """The `raytrace.scene_arrays.RenderScene` of a solved scene (see the module docstring).

    direct : "solution" (the diffuse radiance is (B - E) / pi) or "rays" (it is the indirect part
        max(B - E - rho H_direct, 0) / pi; the renderer adds the direct part by shadow rays)
    """
    from radiosity.daylight.sky_light import scene_environment
    from raytrace.optics.bsdf import diffuse_share
    from raytrace.scene_arrays import RenderScene

    if direct not in DIRECT_MODES:
        raise InputError(None, "--direct", f"'{direct}' is not one of {', '.join(DIRECT_MODES)}")
    mats = scene.materials
    if len(solution.material_id) and int(solution.material_id.max()) >= len(mats):
        raise InputError(scene.path, "materials", "the solution does not belong to this scene "
                         "(it names more materials than the scene has); solve it again")
    tri, elem, half = element_triangles(solution)
    sid = solution.surface_id[elem]
    kinds = np.array([s.kind for s in scene.surfaces])
    if len(sid) and int(sid.max()) >= len(kinds):
        raise InputError(scene.path, "surfaces", "the solution does not belong to this scene "
                         "(it names more surfaces than the scene has); solve it again")
    motion_s = np.array([np.zeros(3) if s.motion is None else np.asarray(s.motion, float)
                         for s in scene.surfaces]).reshape(-1, 3)
    hidden = np.asarray(solution.hidden, dtype=bool)
    E = np.where(hidden[:, None], 0.0, np.asarray(solution.emittance, dtype=np.float64))
    B = np.asarray(solution.radiosity, dtype=np.float64)
    diffuse_e = np.maximum(B - E, 0.0)
    common = dict(
        triangles=tri, material=solution.material_id[elem], corners=solution.elem_corners[elem],
        half=half, emitted=E[elem] / np.pi,
        diffuse=np.array([m.reflectance for m in mats]), specular=np.array([m.specular for m in mats]),
        transmittance=np.array([m.transmittance for m in mats]),
        ior=np.array([m.ior for m in mats]), roughness=np.array([m.roughness for m in mats]),
        thin=(~closed_surfaces(scene)[sid] if any(np.any(m.transmittance > 0) for m in mats)
              else np.zeros(len(sid), bool)),
        motion=motion_s[sid], point_lights=point_lights(scene),
        sun=render_sun(scene), environment=scene_environment(scene),  # the sky through the windows
        diffuse_share=diffuse_share(np.array([m.reflectance for m in mats]), np.array([m.specular for m in mats]),
                                    np.array([m.roughness for m in mats]),
                                    np.array([m.transmittance for m in mats])))
    if direct == "rays":
        H = direct_irradiance(solution, RenderScene(
            vertex_radiance=np.zeros((len(solution.vertices), 3)),
            element_radiance=np.zeros((len(tri), 3)), **common), elem, seed=seed)
        diffuse_e = np.maximum(B - E - solution.reflectance * H, 0.0)
    vertex = solution.vertex_values(diffuse_e) / np.pi
    return RenderScene(vertex_radiance=vertex, element_radiance=diffuse_e[elem] / np.pi, **common)


def render_sun(scene):
    """The scene's ``[sun]`` as the render's `raytrace.sun.SunLight` (travel = -direction, the
    direct-normal illuminance on every channel), or None: no sun, or below the horizon
    (`radiosity.daylight.sun.sun_source` decides, as for the beams)."""
    from radiosity.daylight.sun import sun_source
    from raytrace.sun import SunLight

    src = sun_source(scene)
    if src is None:
        return None
    return SunLight(travel=src.direction, illuminance=src.normal_illuminance * src.color)


def direct_irradiance(solution, arrays, elem, *, seed: int = 0) -> np.ndarray:
    """(ne, 3) lux: the straight direct irradiance from the emitting elements and the point
    luminaires of ``arrays``, averaged over each element (stratified points on its triangles,
    area-weighted), by the render's own shadow-ray estimator."""
    from raytrace.lights import triangle_direct_irradiance

    tri = arrays.triangles
    H_tri = triangle_direct_irradiance(arrays, points=DIRECT_POINTS,
                                       light_samples=DIRECT_LIGHT_SAMPLES, seed=seed)
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    ne = len(solution.area)
    H = np.zeros((ne, 3))
    for c in range(3):
        H[:, c] = np.bincount(elem, weights=H_tri[:, c] * area, minlength=ne)
    H /= np.maximum(np.bincount(elem, weights=area, minlength=ne), 1e-300)[:, None]
    H[np.asarray(solution.hidden, bool)] = 0.0
    return H


def volume_settings(scene, preset: str | None = None):
    """The `raytrace.volume.VolumeSettings` of a scene with a ``[medium]`` (None without one): the
    volume photon count, k and max_radius are ``[photons] volume``, ``k`` and ``max_radius``
    where the scene gives them, else the photon preset's (`radiosity.scene.photons
    .photon_settings`: ``preset``, else the solve preset; no max_radius: the volume map's own
    default)."""
    if scene.medium is None:
        return None
    from radiosity.scene.photons import photon_settings
    from raytrace.volume import VolumeSettings

    ps = photon_settings(scene, preset)
    return VolumeSettings(photons=int(ps.volume_photons), k=int(ps.k), max_radius=ps.max_radius)


def check_render_photons(scene, indirect: str = "solution", preset: str | None = None, *, seed: int = 0):
    """The photon settings of a render (`raytrace.photons.PhotonSettings` or None for
    ``--indirect solution``, `raytrace.volume.VolumeSettings` or None without a medium), after
    refusing maps that cannot fit in memory (`radiosity.scene.photons.check_photon_memory`:
    InputError, exit code 2). The CLI calls it before solving, `render_views` before tracing."""
    from radiosity.scene.photons import check_photon_memory, photon_settings

    psettings, vsettings = None, volume_settings(scene, preset)
    counts = {}
    if indirect != "solution":
        psettings = photon_settings(scene, preset, seed=seed)
        counts["caustic"] = psettings.caustic_photons
        if indirect == "photons" or psettings.shadow_photons:
            counts["global"] = psettings.global_photons
    if vsettings is not None and vsettings.multiple and scene.medium.scatters:
        counts["volume"] = vsettings.photons
    check_photon_memory(scene, counts, medium=scene.medium)
    return psettings, vsettings


def medium_line(record: dict) -> str:
    """One log line saying what the render modelled of the medium (`VolumeMarch.describe`)."""
    vp = record.get("volume_photons") or {}
    ms = f"multiple scattering from {vp.get('stored', 0)} volume photons" if vp else "no multiple scattering"
    sun = "; the sun's too: sun shafts" if record.get("sun") else ""
    return (f"medium: sigma_a {record['sigma_a']}, sigma_s {record['sigma_s']} per m, g {record['g']:g}"
            f"{'' if record['box'] is None else ', in a box'}: transmittance, single scattering "
            f"(shadow rays{sun}), {ms} (the radiosity solve does not model the medium)")


def camera_from_view(scene, view, index: int = 0):
    """The `raytrace.camera.Camera` of a `scene.View`."""
    from raytrace.camera import Camera

    try:
        return Camera(eye=view.eye, look_at=view.look_at, up=view.up, fov=view.fov,
                      resolution=view.resolution, aperture=view.aperture,
                      focus_distance=view.focus_distance,
                      shutter_open=getattr(view, "shutter_open", 0.0),
                      shutter_close=getattr(view, "shutter_close", 1.0),
                      shutter_function=getattr(view, "shutter_function", "box"))
    except ValueError as exc:
        raise InputError(scene.path, f"views[{index}]", str(exc)) from None


def select_views(scene, view: str | None = None) -> list:
    """[(index, View)] to render: all, or the one named ``view``."""
    if not scene.views:
        raise InputError(scene.path, "views", "the scene has no [[views]] to render")
    chosen = list(enumerate(scene.views))
    if view is not None:
        chosen = [(i, v) for i, v in chosen if v.name == view]
        if not chosen:
            names = ", ".join(v.name for v in scene.views)
            raise InputError(scene.path, "views", f"no view named '{view}' (the scene has: {names})")
    for i, v in chosen:
        if not v.name or any(ch in v.name for ch in "/\\") or v.name in (".", ".."):
            raise InputError(scene.path, f"views[{i}].name", f"'{v.name}' cannot be a file name")
    return chosen


def render_views(scene, solution, out_dir, *, view: str | None = None, samples: int | None = None,
                 exposure: float | None = None, direct: str = "solution", interpolate: bool = True,
                 max_depth: int | None = None, seed: int = 0, progress: bool = False,
                 log=None, indirect: str = "solution", preset: str | None = None) -> list[Path]:
    """Render the scene's views and write ``OUT/NAME.exr`` and ``OUT/NAME.png`` for each.

    Parameters
    ----------
    scene : Scene; solution : Solution of that scene
    out_dir : folder for the images (created)
    exposure : PNG exposure, display units per cd/m2 (None: automatic); the EXR is unaffected
    the others : as `rendered_views`

    Returns
    -------
    list of Path: [NAME.exr, NAME.png] per rendered view, in view order
    """
    from raytrace.image import write_images

    paths: list[Path] = []
    for name, image in rendered_views(scene, solution, view=view, samples=samples, direct=direct,
                                      interpolate=interpolate, max_depth=max_depth, seed=seed,
                                      progress=progress, log=log, indirect=indirect, preset=preset,
                                      exposure=exposure):
        paths += write_images(out_dir, name, image, exposure=exposure)
    return paths


def rendered_views(scene, solution, *, view: str | None = None, samples: int | None = None,
                   direct: str = "solution", interpolate: bool = True, max_depth: int | None = None,
                   seed: int = 0, progress: bool = False, log=None, indirect: str = "solution",
                   preset: str | None = None, exposure: float | None = None):
    """Render the scene's views one by one: yields ``(view name, image)``, the image (h, w, 3)
    float32 linear RGB whose luminous value Y is the luminance in cd/m2 (what ``OUT/NAME.exr``
    holds). Every option is checked, and photon maps that cannot fit refused, before the first
    view is traced.

    Parameters
    ----------
    scene : Scene; solution : Solution of that scene
    view : the ``[[views]]`` name to render (None: all)
    samples : samples per pixel (None: each view's ``samples``, default 16)
    direct : "solution" (all diffuse light from the solution) or "rays" (direct light by shadow
        rays, the solution's indirect part; see the module docstring on double counting)
    interpolate : smooth (vertex-interpolated) radiosity, else each element's constant value
    max_depth : specular path depth (None: `raytrace.integrator.DEFAULT_MAX_DEPTH`)
    indirect : "solution" (the diffuse light read from the solution at the first hit), "gather"
        or "photons" (two-pass: see the module docstring); preset : the photon preset (None:
        the scene's solve preset)
    seed : random seed; progress : a progress bar; log : callable(str) for one line per view
    exposure : the PNG exposure the caller writes the images with (display units per cd/m2, None:
        automatic), checked here with the other options; the images are linear
    """
    from raytrace.integrator import DEFAULT_MAX_DEPTH, RenderSettings, render

    if direct not in DIRECT_MODES:
        raise InputError(None, "--direct", f"'{direct}' is not one of {', '.join(DIRECT_MODES)}")
    if samples is not None and (isinstance(samples, bool) or int(samples) != samples or samples < 1):
        raise InputError(None, "--samples", f"must be a positive integer, got {samples}")
    if exposure is not None and not (np.isfinite(exposure) and exposure > 0):
        raise InputError(None, "--exposure", f"must be a positive number, got {exposure}")
    if indirect not in INDIRECT_MODES:
        raise InputError(None, "--indirect", f"'{indirect}' is not one of {', '.join(INDIRECT_MODES)}")
    if indirect != "solution" and direct != "solution":
        raise InputError(None, "--direct", f"'{direct}' applies to --indirect solution only "
                         f"(--indirect {indirect} traces the direct light itself)")
    chosen = select_views(scene, view)
    cameras = [(v, camera_from_view(scene, v, i)) for i, v in chosen]
    if solution.maps is not None:  # the illumination maps' detail, at about texel size
        from radiosity.results.map_display import display_solution

        solution = display_solution(solution)
    psettings, vsettings = check_render_photons(scene, indirect, preset, seed=seed)  # before any work
    maps = None
    arrays = scene_arrays(scene, solution, direct=direct, seed=seed)
    if indirect != "solution":
        from raytrace.photons import build_maps

        maps = build_maps(arrays, psettings, need_global=indirect == "photons")
        if log:
            st = maps.stats
            parts = [f"{name} {st[name]['stored']} photons stored of {st[name]['emitted']}"
                     for name in ("global", "caustic") if name in st]
            log(f"photon maps: {', '.join(parts) or 'none needed'} in {st['seconds']:.1f} s")
    vmap = None
    if scene.medium is not None:  # the volume photon map: once per scene, shared by the views
        from raytrace.volume import build_volume_map

        vmap = build_volume_map(arrays, scene.medium, vsettings, seed=seed)
    for v, cam in cameras:
        settings = RenderSettings(samples=int(samples or v.samples), direct=direct,
                                  interpolate=interpolate, seed=seed, progress=progress,
                                  max_depth=DEFAULT_MAX_DEPTH if max_depth is None else int(max_depth),
                                  indirect=indirect, photons=psettings,
                                  medium=scene.medium, volume=vsettings)
        result = render(arrays, cam, settings, photon_maps=maps, volume_map=vmap)
        if log:
            st = result.stats
            log(f"rendered {v.name}: {cam.width} x {cam.height}, {settings.samples} samples, "
                f"{st['rays']['total'] / 1e6:.1f} M rays in {st['seconds']:.1f} s "
                f"({st['mrays_per_s']:.1f} M rays/s)")
            if "medium" in st:
                log(medium_line(st["medium"]))
        yield v.name, result.image
