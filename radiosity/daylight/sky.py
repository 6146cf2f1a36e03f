"""Sky luminance distributions: the CIE standard general sky, the traditional overcast sky, the
uniform sky; and the ground below the horizon.

The ``[sky]`` table (read by `radiosity.scene.daylight_tables.read_sky` into a `SkyTable`;
`sky_model` makes the `Sky` of it)::

    [sky]
    model = "cie"                 # "cie" | "overcast" | "uniform" | "perez"
    type = 12                     # 1..15 with "cie" (ISO 15469:2004 / CIE S 011/E:2003)
    horizontal_illuminance = 10000  # lux, the unobstructed sky's diffuse horizontal illuminance

CIE general sky (ISO 15469 / CIE S 011), relative luminance of a sky element at zenith angle Z
and angular distance chi from the sun (at zenith angle Zs)::

    L / L_z = f(chi) phi(Z) / (f(Zs) phi(0))
    phi(Z)  = 1 + a exp(b / cos Z)              (phi = 1 at the horizon)
    f(chi)  = 1 + c (exp(d chi) - exp(d pi / 2)) + e cos^2 chi

with the five parameters a..e of each of the 15 types
(`radiosity.scene.daylight_tables.CIE_PARAMETERS`). The traditional CIE
overcast sky (Moon and Spencer 1942) is L(Z) = L_z (1 + 2 cos Z) / 3; the uniform sky is constant.
Every sky is scaled so that its unobstructed horizontal illuminance, the integral of L cos Z over
the upper hemisphere, is ``horizontal_illuminance`` (closed form for the overcast and uniform
skies: E_h = 7 pi L_z / 9 and pi L; by Gauss-Legendre quadrature for the CIE skies).

The ground below the horizon is a Lambertian plane of reflectance ``ground_reflectance``
(`[site]`) lit by the unobstructed sky and sun: L_g = rho_g (E_h,sky + E_h,sun) / pi, seen by any
ray that leaves the scene downward (a scene that models its own ground intercepts those rays).

Directions are unit vectors in the scene frame; luminance in cd/m2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from radiosity.scene.daylight_tables import CIE_PARAMETERS
from raytrace.optics.frame import up_frame

#: Gauss-Legendre nodes in cos Z and uniform nodes in azimuth of the CIE sky's normalisation
#: (the relative error of E_h is below 1e-9 for every type and sun position)
NORMALISE_NODES = (96, 360)


def cie_relative(params, cos_z, cos_chi, cos_zs) -> np.ndarray:
    """L / L_z of the CIE general sky (module doc): cos_z, cos_chi (n,) of the sky elements,
    cos_zs the sun's zenith cosine. Zero at and below the horizon (cos Z <= 0)."""
    a, b, c, d, e = params
    cos_z = np.asarray(cos_z, dtype=np.float64)
    up = cos_z > 0
    with np.errstate(over="ignore", divide="ignore"):
        phi = np.where(up, 1.0 + a * np.exp(b / np.where(up, cos_z, 1.0)), 0.0)
    phi0 = 1.0 + a * np.exp(b)
    chi = np.arccos(np.clip(cos_chi, -1.0, 1.0))
    f = 1.0 + c * (np.exp(d * chi) - np.exp(d * np.pi / 2)) + e * np.asarray(cos_chi) ** 2
    zs = np.arccos(np.clip(cos_zs, -1.0, 1.0))
    fs = 1.0 + c * (np.exp(d * zs) - np.exp(d * np.pi / 2)) + e * cos_zs ** 2
    return np.where(up, f * phi / (fs * phi0), 0.0)


@dataclass(frozen=True)
class Sky:
    """A sky over the scene (and the ground under it).

    model : "cie" | "overcast" | "uniform" | "perez"; cie_type : 1..15 (model "cie")
    perez : the `radiosity.daylight.perez.PerezSky` whose distribution a "perez" sky takes
    horizontal_illuminance : lux, the unobstructed diffuse horizontal illuminance
    up : (3,) unit vector, the scene's up; sun : (3,) unit vector toward the sun or None
    ground_luminance : cd/m2 of the ground below the horizon (`with_ground`)
    """

    model: str
    horizontal_illuminance: float
    up: np.ndarray
    cie_type: int | None = None
    sun: np.ndarray | None = None
    ground_luminance: float = 0.0
    perez: object = None

    def relative(self, dirs) -> np.ndarray:
        """(n,) L / L_z for unit directions (n, 3), scene frame; 0 below the horizon."""
        dirs = np.atleast_2d(np.asarray(dirs, dtype=np.float64))
        cz = dirs @ self.up
        if self.model == "perez":
            return self.perez.luminance(dirs) / float(self.perez.luminance(self.up[None])[0])
        if self.model == "uniform":
            return np.where(cz > 0, 1.0, 0.0)
        if self.model == "overcast":
            return np.where(cz > 0, (1.0 + 2.0 * cz) / 3.0, 0.0)
        sun = self.sun if self.sun is not None else self.up  # types without a sun term
        return cie_relative(CIE_PARAMETERS[self.cie_type], cz, dirs @ sun, float(sun @ self.up))

    @property
    def zenith_luminance(self) -> float:
        """L_z, cd/m2, such that the sky's horizontal illuminance is ``horizontal_illuminance``."""
        return self.horizontal_illuminance / self.relative_horizontal()

    def relative_horizontal(self) -> float:
        """The integral of (L / L_z) cos Z over the upper hemisphere (sr): pi (uniform),
        7 pi / 9 (overcast), by quadrature for a CIE sky."""
        if self.model == "uniform":
            return np.pi
        if self.model == "overcast":
            return 7.0 * np.pi / 9.0
        nm, na = NORMALISE_NODES
        x, w = np.polynomial.legendre.leggauss(nm)
        mu, wmu = 0.5 * (x + 1.0), 0.5 * w  # cos Z in (0, 1)
        phi = (np.arange(na) + 0.5) * 2 * np.pi / na
        e1, e2 = up_frame(self.up)[:2]
        s = np.sqrt(1.0 - mu ** 2)
        dirs = (mu[:, None, None] * self.up + s[:, None, None] * (np.cos(phi)[None, :, None] * e1
                                                              + np.sin(phi)[None, :, None] * e2))
        rel = self.relative(dirs.reshape(-1, 3)).reshape(nm, na)
        return float((rel * mu[:, None] * wmu[:, None]).sum() * 2 * np.pi / na)

    def luminance(self, dirs) -> np.ndarray:
        """(n,) cd/m2 of the sky toward unit directions (n, 3), scene frame; 0 below the horizon."""
        return self.zenith_luminance * self.relative(dirs)

    def environment(self, dirs) -> np.ndarray:
        """(n,) cd/m2 seen along rays that leave the scene: the sky above the horizon, the
        ground (``ground_luminance``) below it."""
        dirs = np.atleast_2d(np.asarray(dirs, dtype=np.float64))
        return np.where(dirs @ self.up > 0, self.luminance(dirs), self.ground_luminance)

    def with_ground(self, ground_reflectance: float, sun_horizontal: float = 0.0) -> "Sky":
        """This sky with the ground lit by it and by a sun of horizontal illuminance
        ``sun_horizontal`` (lux): L_g = rho_g (E_h + E_sun,h) / pi."""
        from dataclasses import replace

        lg = ground_reflectance * (self.horizontal_illuminance + sun_horizontal) / np.pi
        return replace(self, ground_luminance=float(lg))


def sky_model(table, site, up=(0.0, 0.0, 1.0), direct_normal_illuminance: float = 0.0) -> Sky:
    """The `Sky` of a ``[sky]`` table (`radiosity.scene.daylight_tables.SkyTable`) over ``site``
    (`radiosity.scene.daylight_tables.Site`, or None: no sun position, the scene's ``up``), the
    sun where the site puts it (`radiosity.daylight.site.sun_position`). ``model = "perez"`` is
    Perez's all-weather sky (radiosity.daylight.perez) from ``direct_normal_illuminance`` (lux,
    the ``[sun]``'s; 0 without one: an overcast Perez sky) and ``horizontal_illuminance`` as the
    diffuse horizontal illuminance, at the sun's position. A sky that depends on the sun needs
    it above the horizon: else a one-line InputError naming the scene file and the key."""
    from radiosity.daylight.site import sun_position
    from radiosity.scene.errors import InputError
    from radiosity.scene.daylight_tables import Site, needs_sun

    site = site if site is not None else Site(up=np.asarray(up, dtype=np.float64))
    model, kind, e_h = table.model, table.cie_type, table.horizontal_illuminance
    sun = sun_position(site)
    if model == "perez":
        if sun is None or sun @ site.up <= 0:
            raise InputError(table.file, "sky.model", "the Perez sky needs the sun above the horizon: "
                             "give [site] time or sun_direction")
        from radiosity.daylight.perez import PerezSky

        day = site.time.timetuple().tm_yday if site.time is not None else 172
        perez = PerezSky(direct_normal_illuminance, e_h, sun, site.up, day_of_year=day)
        return Sky(model=model, horizontal_illuminance=e_h, up=np.asarray(site.up, dtype=np.float64),
                   sun=sun, perez=perez)
    if needs_sun(model, kind):
        if sun is None:
            raise InputError(table.file, "sky.type", f"CIE sky type {kind} depends on the sun's "
                             "position: give [site] time or sun_direction")
        if sun @ site.up <= 0:
            raise InputError(table.file, "sky.type", f"CIE sky type {kind} needs the sun above the "
                             "horizon (the [site] time or sun_direction puts it below)")
    return Sky(model=model, horizontal_illuminance=e_h, up=np.asarray(site.up, dtype=np.float64),
               cie_type=kind, sun=sun)
