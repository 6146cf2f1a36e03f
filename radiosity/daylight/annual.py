"""Annual climate-based metrics: hourly Perez skies from a weather file through daylight
coefficients, per grid point daylight autonomy, useful daylight illuminance and direct-sun
hours, and per grid IES LM-83's spatial daylight autonomy and annual sunlight exposure.

Per occupied hour (8:00-18:00 local standard time, `OCCUPIED`):
- the sky's patch luminances: the hour's Perez sky (`radiosity.daylight.perez`, normalised to
  the file's diffuse horizontal illuminance) averaged over each patch
  (`SkyPatches.samples`); the ground's luminance rho_g (E_dh + E_dn sin(altitude)) / pi;
- the sun: direct part by a shadow ray from each point toward it (through panes with their
  Fresnel transmittance), E_dn cos(incidence); interreflected part by its nearest patches
  (`SkyPatches.nearest`), each given luminance w E_dn / Omega_p, through the indirect
  coefficients only;
- E (h, k) = sky @ (direct + indirect)^T + sun_patches @ indirect^T + sun direct.

Metrics (percent): DA = share of occupied hours with E >= `threshold` (300 lux);
UDI bins: fell short E < 100, useful 100 <= E <= 3000 (the 100-3000 lux range of UDI-a in
current practice; Nabil and Mardaljevic's original bound was 2000), exceeded E > 3000;
sun hours = occupied hours with direct sun > 1000 lux. sDA(300, 50 %) = share of points with
DA >= 50 %; ASE(1000, 250 h) = share of points with more than 250 sun hours. No blind
operation is modelled (LM-83's dynamic shading is not applied to sDA).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from raytrace.atomic import atomic_write

OCCUPIED = (8.0, 18.0)
DA_THRESHOLD = 300.0
SDA_FRACTION = 50.0  # percent of occupied hours
UDI_LOW, UDI_HIGH = 100.0, 3000.0
SUN_THRESHOLD = 1000.0  # lux of direct sun (ASE)
ASE_HOURS = 250
#: cells per side of each patch's luminance average
PATCH_SAMPLES = 3
#: sun patches shared among this many nearest patches
SUN_PATCHES = 3


def patch_luminances(sky, patches, frame, *, ground_luminance=0.0, samples=PATCH_SAMPLES) -> np.ndarray:
    """(n + 1,) cd/m2: any sky object's ``luminance(dirs (m, 3) scene frame)`` averaged over each
    patch (the patches' equal-solid-angle cells), then the ground's luminance: the vector a
    single sky's hour multiplies the daylight coefficients with."""
    cells = patches.samples(samples)
    L = sky.luminance(cells.reshape(-1, 3) @ frame.T).reshape(patches.n, -1).mean(axis=1)
    return np.append(L, ground_luminance)


def hourly_sky(weather, patches, hours, *, ground_reflectance=0.2, samples=PATCH_SAMPLES,
               from_irradiance: bool = False):
    """Per selected hour: (sky (h, n + 1) cd/m2 patch and ground luminances, sun (h, 3) local
    unit vectors toward the sun, sun_lux (h,) direct normal illuminance where the sun is up,
    sun_patches (h, n + 1) cd/m2, the sun spread over its nearest patches).

    from_irradiance: take the illuminances from the file's irradiance by Perez's efficacy
    models (as Radiance's gendaymtx does) instead of the file's illuminance fields."""
    from radiosity.daylight import perez

    sun_all = weather.sun()[hours]
    dni, dhi = weather.dni[hours], weather.dhi[hours]
    dni_lux, dhi_lux = weather.dni_lux[hours], weather.dhi_lux[hours]
    doy = weather.day_of_year[hours]
    if from_irradiance:
        Z = perez.zenith_of(sun_all)
        eff_d, eff_b = perez.luminous_efficacy(perez.clearness(dni, dhi, Z), perez.brightness(dhi, Z, doy), Z)
        dni_lux, dhi_lux = dni * eff_b, dhi * eff_d
    h = len(sun_all)
    n = patches.n
    sky = np.zeros((h, n + 1))
    cells = patches.samples(samples).reshape(-1, 3)  # (n * s^2, 3)
    per = samples * samples
    group = np.repeat(np.arange(n), per)
    lit = np.nonzero(dhi_lux > 0)[0]
    if len(lit):
        coef, _, _ = perez.sky_parameters(sun_all[lit], dni[lit], dhi[lit], doy[lit])
        norm = perez.normalisation(coef, sun_all[lit])
        mean = perez.grouped_luminance(coef, cells, sun_all[lit], np.full(len(cells), 1.0 / per), group, n)
        sky[lit, :n] = mean * (dhi_lux[lit] / norm)[:, None]
    up = sun_all[:, 2] > 0
    sun_lux = np.where(up, dni_lux, 0.0)
    sky[:, n] = ground_reflectance * (dhi_lux + sun_lux * np.clip(sun_all[:, 2], 0, None)) / math.pi
    sun_patches = np.zeros((h, n + 1))
    if up.any():
        near, w = patches.nearest(sun_all[up], SUN_PATCHES)
        rows = np.repeat(np.nonzero(up)[0], SUN_PATCHES)
        np.add.at(sun_patches, (rows, near.ravel()),
                  (w * sun_lux[up][:, None] / patches.solid_angle[near]).ravel())
    return sky, sun_all, sun_lux, sun_patches


def sun_direct(points, normals, rays, frame, sun_local, sun_lux) -> np.ndarray:
    """(h, k) lux of direct sun at the points: E_dn cos(incidence) times the shadow ray's
    transmittance (panes pass their Fresnel share), for suns (h, 3) in the local frame."""
    from radiosity.daylight.coefficients import sky_transmittance

    h, k = len(sun_local), len(points)
    out = np.zeros((h, k))
    up = np.nonzero(sun_lux > 0)[0]
    if k == 0 or len(up) == 0:
        return out
    sun = sun_local[up] @ frame.T  # scene frame (h', 3)
    cos = sun @ normals.T  # (h', k)
    step = max(1, (1 << 20) // k)
    for s in range(0, len(up), step):
        c = cos[s:s + step]
        hh, pp = np.nonzero(c > 0)
        if len(hh) == 0:
            continue
        o = points[pp] + rays.offset * normals[pp]
        d = sun[s + hh]
        T = sky_transmittance(rays, o, d)
        block = np.zeros_like(c)
        block[hh, pp] = T * c[hh, pp]
        out[up[s:s + step]] = block * sun_lux[up[s:s + step]][:, None]
    return out


def metrics(E, sun, *, threshold=DA_THRESHOLD) -> dict:
    """Per point metrics from occupied-hour illuminance E (h, k) lux and direct sun (h, k) lux:
    DA, UDI_fell_short, UDI_useful, UDI_exceeded (percent of hours), sun_hours (hours with
    direct sun > 1000 lux), each (k,); and per grid sDA, ASE (percent of points), DA_avg."""
    h = max(E.shape[0], 1)
    da = 100.0 * (E >= threshold).sum(axis=0) / h
    short = 100.0 * (E < UDI_LOW).sum(axis=0) / h
    over = 100.0 * (E > UDI_HIGH).sum(axis=0) / h
    useful = 100.0 - short - over
    sun_hours = (sun > SUN_THRESHOLD).sum(axis=0)
    k = max(E.shape[1], 1)
    return {"DA": da, "UDI_fell_short": short, "UDI_useful": useful, "UDI_exceeded": over,
            "sun_hours": sun_hours,
            "sDA": 100.0 * float((da >= SDA_FRACTION).sum()) / k,
            "ASE": 100.0 * float((sun_hours > ASE_HOURS).sum()) / k,
            "DA_avg": float(da.mean()) if E.shape[1] else 0.0}


def annual(scene, weather, *, mf=1, settings=None, threshold=DA_THRESHOLD, element_rays=256,
           point_rays=1024, log=None, use_cache=True, from_irradiance: bool = False, portals: bool = True,
           seed: int = 0):
    """Hourly illuminance and metrics of every grid. Returns (coefficients, per grid dicts of
    `metrics` plus points, the summary dict). from_irradiance: see `hourly_sky`; portals, seed:
    see `radiosity.daylight.coefficients.daylight_coefficients`."""
    from radiosity.daylight.coefficients import daylight_coefficients
    from radiosity.daylight.patches import reinhart

    say = log or (lambda msg: None)
    t = {}
    t0 = time.perf_counter()
    patches = reinhart(mf)
    dc = daylight_coefficients(scene, patches, settings, element_rays=element_rays,
                               point_rays=point_rays, log=log, use_cache=use_cache, portals=portals,
                               seed=seed)
    t["coefficients"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    hours = np.nonzero(weather.occupied(*OCCUPIED))[0]
    rho_g = float(getattr(scene.site, "ground_reflectance", 0.2) or 0.2) if scene.site is not None else 0.2
    sky, sun_local, sun_lux, sun_patches = hourly_sky(weather, patches, hours, ground_reflectance=rho_g,
                                                      from_irradiance=from_irradiance)
    t["sky_matrix"] = time.perf_counter() - t0
    say(f"sky matrix: {len(hours)} occupied hours x {patches.n + 1} patches")
    t0 = time.perf_counter()
    rays = dc.rays
    grids = []
    for g, name in enumerate(dc.names):
        E = dc.illuminance(g, sky, sun_patches)
        sun = sun_direct(dc.points[g], dc.normals[g], rays, dc.frame, sun_local, sun_lux)
        m = metrics(E + sun, sun, threshold=threshold)
        m.update(name=name, points=dc.points[g])
        grids.append(m)
    t["hourly"] = time.perf_counter() - t0
    summary = {"occupied_hours": int(len(hours)), "ground_reflectance": rho_g,
               "illuminance_from": "irradiance (Perez efficacy)" if from_irradiance else "weather file",
               "coefficients": dc.stats, "timings": t}
    return dc, grids, summary


def write_annual(out_dir, scene, weather, grids, summary, *, threshold=DA_THRESHOLD) -> dict:
    """OUT/annual/NAME.csv per grid and OUT/report.json; returns the report."""
    out = Path(out_dir)
    (out / "annual").mkdir(parents=True, exist_ok=True)
    report = {"scene": str(scene.path), "name": scene.name,
              "weather": {"file": str(weather.path), "site": weather.name, "latitude": weather.latitude,
                          "longitude": weather.longitude, "timezone": weather.timezone},
              "occupied": {"from": OCCUPIED[0], "to": OCCUPIED[1], "hours": summary["occupied_hours"]},
              "thresholds": {"DA_lux": threshold, "sDA_percent_of_hours": SDA_FRACTION,
                             "UDI_lux": [UDI_LOW, UDI_HIGH], "ASE_lux": SUN_THRESHOLD,
                             "ASE_hours": ASE_HOURS},
              "notes": "sDA and ASE without blind operation; UDI useful bin 100-3000 lux",
              "grids": {}}
    for g in grids:
        p = g["points"]
        lines = ["x,y,z,DA,UDI_fell_short,UDI_useful,UDI_exceeded,sun_hours"]
        lines += [f"{x[0]:.6f},{x[1]:.6f},{x[2]:.6f},{a:.4g},{b:.4g},{c:.4g},{d:.4g},{int(e)}"
                  for x, a, b, c, d, e in zip(p, g["DA"], g["UDI_fell_short"], g["UDI_useful"],
                                              g["UDI_exceeded"], g["sun_hours"])]
        atomic_write(out / "annual" / f"{g['name']}.csv", lambda tmp, t="\n".join(lines) + "\n": Path(tmp).write_text(t))
        report["grids"][g["name"]] = {
            "sDA": g["sDA"], "ASE": g["ASE"], "DA_avg": g["DA_avg"],
            "UDI_fell_short_avg": float(np.mean(g["UDI_fell_short"])) if len(p) else 0.0,
            "UDI_useful_avg": float(np.mean(g["UDI_useful"])) if len(p) else 0.0,
            "UDI_exceeded_avg": float(np.mean(g["UDI_exceeded"])) if len(p) else 0.0,
            "points": int(len(p))}
    report["method"] = {"daylight_coefficients": summary["coefficients"],
                        "ground_reflectance": summary["ground_reflectance"],
                        "illuminance_from": summary["illuminance_from"]}
    report["stages"] = {"ran": ["meshing", "form_factors", "sky_rays", "solve", "grid_coefficients",
                                "sky_matrix", "sun_shadow_rays", "metrics"],
                        "skipped": {"blinds": "no blind operation is modelled"}}
    report["timings"] = summary["timings"]
    atomic_write(out / "report.json", lambda tmp: Path(tmp).write_text(json.dumps(report, indent=2)))
    return report
