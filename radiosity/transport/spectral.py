"""The spectral solve: the radiosity system on ``[solve] spectral_bands`` bands, the form factors
shared with the RGB solve.

Each band carries two channels (`raytrace.optics.spectral.band_weights`): its share of the
luminous value and its melanopic EDI, lux. The system is linear in the light and a reflection
multiplies each channel by the band's reflectance weighted by that channel's action spectrum
(`raytrace.optics.spectral.band_reflectance`), so the solve is the RGB solve's own stage on
2 x bands channels (`spectral_solve` through `radiosity.transport.system.solve`, the same seam,
one patch matrix for all of them): (I - rho_c K) B_c = E_c.

The first shot, per element, in channels: every luminaire's straight light (its own spectrum:
`radiosity.scene.spectra.luminaire_spectrum`) and its caustic polygons, the sun's caustic
polygons and the sky's and the sun's light (the daylight spectrum), the illumination maps' light
(the luminaires' flux-weighted mean spectrum), the emitting surfaces' direct light and
emittance (their RGB colour on D65, `radiosity.scene.spectra.rgb_light`).

Arrays: (ne, C) float64 lux (irradiance) or lm/m2 (radiosity), C = 2 x bands, luminous channels
first; `raytrace.optics.spectral.channel_totals` sums them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from raytrace.optics import spectral as optics
from raytrace.optics.colour import LUMINOUS


@dataclass
class SpectralSolution:
    """bands; radiosity, irradiance, emittance : (ne, 2 bands) per element; seconds; sweeps."""

    bands: int
    radiosity: np.ndarray
    irradiance: np.ndarray
    emittance: np.ndarray
    record: dict = field(default_factory=dict)

    @property
    def channels(self) -> int:
        return 2 * self.bands


def source_weights(scene, sources, bands: int) -> np.ndarray:
    """(n_sources, C) the channels of one lux of each luminaire's light (its spectrum filtered
    by its colour), in the order of ``scene.luminaires`` / `make_sources`."""
    from radiosity.scene.spectra import luminaire_spectrum

    by_name = {l.name: l for l in scene.luminaires}
    return np.array([optics.band_weights(luminaire_spectrum(by_name[s.name]), bands) for s in sources]).reshape(
        len(sources), 2 * bands)


def luminous_scale(sources) -> np.ndarray:
    """(n_sources,) the luminous value of each source's scale (dimming x colour x MF x tint)."""
    return np.array([float(np.asarray(s.scale) @ LUMINOUS) for s in sources])


def mixture_weights(weights: np.ndarray, flux: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """(C,) the channels of one lux of a flux-weighted mix of lights ((n, C) weights, (n,) lm),
    ``fallback`` (C,) where there is none."""
    total = float(np.sum(flux))
    if len(weights) == 0 or not total > 0:
        return fallback
    return (flux[:, None] * weights).sum(axis=0) / total


def emitter_weights(materials, bands: int) -> np.ndarray:
    """(n_materials, C) the channels of one lux of each material's emitted light (its emittance's
    RGB colour on D65); zeros for materials that do not emit."""
    from radiosity.scene.spectra import rgb_light

    out = np.zeros((len(materials), 2 * bands))
    for i, m in enumerate(materials):
        if np.any(np.asarray(m.emittance) > 0):
            out[i] = optics.band_weights(rgb_light(m.emittance), bands)
    return out


def material_channels(materials, bands: int) -> tuple[np.ndarray, np.ndarray]:
    """(rho (nm, C), emittance (nm, C) lm/m2) of the materials in channels: the diffuse
    reflectance (the material rule's effective value, scaled from its RGB luminous value where
    glossy parts are folded in) and the emitted exitance."""
    from radiosity.scene.spectra import material_reflectance
    from raytrace.optics.bsdf import effective_reflectance

    rho = np.zeros((len(materials), 2 * bands))
    emit = np.zeros_like(rho)
    w = emitter_weights(materials, bands)
    for i, m in enumerate(materials):
        spectrum = material_reflectance(m)
        eff = np.asarray(effective_reflectance(m.reflectance, m.specular, m.roughness, m.transmittance))
        base = float(np.asarray(m.reflectance) @ LUMINOUS)
        # the glossy part the material rule folds into the diffuse, as a grey factor on the spectrum
        fold = float(eff @ LUMINOUS) / base if base > 0 else 0.0
        rho[i] = np.clip(optics.band_reflectance(spectrum, bands) * fold, 0.0, 1.0 - 1e-9)
        if base == 0 and float(eff @ LUMINOUS) > 0:
            rho[i] = float(eff @ LUMINOUS)
        emit[i] = float(np.asarray(m.emittance) @ LUMINOUS) * w[i]
    return rho, emit


def rgb_to_channels(rgb: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """(k, C) light given in RGB (k, 3) lux, of one spectrum (``weights`` (C,) per lux)."""
    return (np.asarray(rgb) @ LUMINOUS)[:, None] * weights[None, :]


def first_shot(scene, bands: int, sources, straight, beams, beam_sources, daylight, maps_rgb,
               emit_direct_rgb, n_elements: int):
    """(direct (ne, C), emit_direct (ne, C) or None): the first shot in channels.

    straight : list of (ne,) white lux per luminaire source (before its scale)
    beams : (n_beam_sources, ne) white lux of the caustic polygons per beam source, or None
    beam_sources : the beams' sources (the luminaires' then the sun's)
    daylight : (ne,) lux of the sky and the sun (through gaps and panes), or None
    maps_rgb : (ne, 3) lux by way of the illumination maps, or None
    emit_direct_rgb : (ne, 3) lux of the emitting surfaces by shadow rays, or None
    """
    setup = scene.spectral
    C = 2 * bands
    direct = np.zeros((n_elements, C))
    w_src = source_weights(scene, sources, bands)
    y_src = luminous_scale(sources)
    w_day = optics.band_weights(setup.daylight, bands)
    for h, w, y in zip(straight, w_src, y_src):
        direct += np.asarray(h)[:, None] * (y * w)[None, :]
    if beams is not None:
        names = {s.name: k for k, s in enumerate(sources)}
        for h, src in zip(beams, beam_sources):
            k = names.get(getattr(src, "name", None))
            w = w_src[k] if k is not None else w_day  # the sun's beams: daylight
            y = y_src[k] if k is not None else float(np.asarray(src.scale) @ LUMINOUS)
            direct += np.asarray(h)[:, None] * (y * w)[None, :]
    if daylight is not None:
        direct += np.asarray(daylight)[:, None] * w_day[None, :]
    flux = np.array([s.lumens for s in sources]) * y_src if sources else np.zeros(0)
    if maps_rgb is not None:
        direct += rgb_to_channels(maps_rgb, mixture_weights(w_src, flux, optics.band_weights(optics.D65, bands)))
    emit_direct = None
    if emit_direct_rgb is not None:
        w_emit = emitter_weights(scene.materials, bands)
        lm = np.array([float(np.asarray(m.emittance) @ LUMINOUS) for m in scene.materials])
        emit_direct = rgb_to_channels(emit_direct_rgb, mixture_weights(w_emit, lm, optics.band_weights(optics.D65, bands)))
    return direct, emit_direct


def spectral_solve(scene, mesh, ff, spec, settings, plan, shot, *, refined: bool, emit_direct=None,
                   use_cache: bool = True, cache_folder=None) -> SpectralSolution:
    """The spectral solve on the final mesh: the first shot's parts (``shot.parts`` of
    `radiosity.transport.first_shot.cast`, or, where the adaptive rounds ``refined`` the mesh,
    cast again on it) weighed by their spectra (`first_shot`), solved by
    `radiosity.transport.system.solve` on 2 x bands channels. ``plan``: the
    `radiosity.transport.first_shot.LightPlan`; emit_direct (ne, 3) lux RGB or None."""
    import time

    from radiosity.transport import first_shot as fs
    from radiosity.transport import system

    t0 = time.perf_counter()
    bands = scene.spectral.bands
    parts = shot.parts
    if refined:  # the parts again on the refined mesh
        parts = {}
        if plan.sources:
            parts["straight"] = fs.luminaire_direct(mesh, plan.sources, ff.hidden, spec=spec, use_cache=use_cache,
                                                    cache_folder=cache_folder)[0]
        if plan.daylight is not None:
            from radiosity.transport.sky import element_first_shot

            dl_open, dl_panes, _, _ = element_first_shot(scene, mesh, plan.daylight, spec, ff.hidden,
                                                         openings=shot.openings, sun_panes=plan.sun_panes)
            parts["daylight"] = dl_open + dl_panes
        if shot.maps is not None:  # the refined elements' means of the same maps
            parts["maps"] = np.where(ff.hidden[:, None], 0.0, shot.maps.maps.element_irradiance(mesh))
    beams = parts.get("beams")
    if plan.trace is not None and beams is None:
        from radiosity.transport.caustic_output import element_caustic

        beams = element_caustic(mesh, plan.trace, ff.hidden)
    direct, emit_direct_c = first_shot(scene, bands, plan.sources, parts.get("straight", []), beams,
                                       plan.beam_sources, parts.get("daylight"), parts.get("maps"), emit_direct,
                                       mesh.n_elements)
    rho_c, emit_c = material_channels(scene.materials, bands)
    H, B, record = system.solve(mesh, ff, system.Shot(direct=direct, emit_direct=emit_direct_c),
                                system.Materials(rho=rho_c, emittance=emit_c, spec=spec), settings)
    record = {"bands": bands, "channels": 2 * bands, "band_edges_nm": [float(x) for x in optics.band_edges(bands)],
              "sweeps": record["sweeps"], "seconds": time.perf_counter() - t0,
              "daylight_cct": scene.spectral.daylight_cct}
    return SpectralSolution(bands=bands, radiosity=B, irradiance=H, emittance=emit_c[mesh.elem_material],
                            record=record)
