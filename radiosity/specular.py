"""Specular transfer: which patches are mirrors or panes, Fresnel's law for a pane, and the
rescaled radiosity system that extended form factors need.

Extended form factors (Sillion and Puech 1989; Wallace, Cohen and Greenberg 1987 for planar
mirrors) count, for a receiver e and a patch q, the energy leaving e that reaches q's diffuse
surface directly or by way of mirrors and panes, each specular bounce weighting the path. At a
mirror of specular reflectance s, the energy arriving splits: s goes on along the reflected ray,
(1 - s) is *received* by the mirror's diffuse surface (reflected there with rho_d, absorbed with
the rest). So F_ext[e, mirror] holds (1 - s) times the geometric factor and a closed room's rows
still sum to 1. The mirror's unknown is then B' = B_d / (1 - s), with reflectance
rho' = rho_d / (1 - s) and emittance E / (1 - s); every other patch is unchanged.

A pane (``transmittance`` tau, the internal transmittance of the glass, 1 = clear; ``ior`` n)
reflects and transmits by Fresnel's law for a slab with multiple internal reflections:
T = tau_p (1 - R)^2 / (1 - tau_p^2 R^2), R_slab = R + tau_p^2 R (1 - R)^2 / (1 - tau_p^2 R^2),
R the unpolarised single-interface reflectance and tau_p = tau^(1 / cos theta_t) along the
refracted path; at normal incidence and tau = 1, T = 2n / (n^2 + 1). A pane has no diffuse part;
what it absorbs leaves the system.

Specular weights are luminous (Y) scalars: a coloured mirror's tint is carried by the
ray-tracing pass, not by the extended form factors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LUMINOUS = np.array([0.2126, 0.7152, 0.0722])

DIFFUSE, MIRROR, PANE = 0, 1, 2


@dataclass(frozen=True)
class SpecularPatches:
    """Per patch: kind (DIFFUSE, MIRROR, PANE), specular reflectance (mirrors), ior and internal
    transmittance (panes); all (np,)."""

    kind: np.ndarray
    specular: np.ndarray
    ior: np.ndarray
    transmittance: np.ndarray

    @property
    def any(self) -> bool:
        return bool(np.any(self.kind != DIFFUSE))

    @property
    def received(self) -> np.ndarray:
        """(np,) the fraction of arriving energy a patch's diffuse surface receives (1 - s)."""
        return np.where(self.kind == MIRROR, 1.0 - self.specular, np.where(self.kind == PANE, 0.0, 1.0))


def material_kinds(materials) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per material (kind, specular Y, ior, transmittance Y)."""
    kind = np.array([PANE if np.any(m.transmittance > 0) else MIRROR if np.any(m.specular > 0)
                     else DIFFUSE for m in materials], dtype=np.int64)
    spec = np.array([float(m.specular @ LUMINOUS) for m in materials])
    ior = np.array([m.ior for m in materials])
    tau = np.array([float(m.transmittance @ LUMINOUS) for m in materials])
    return kind, spec, ior, tau


def specular_patches(materials, patch_material) -> SpecularPatches:
    kind, spec, ior, tau = material_kinds(materials)
    return SpecularPatches(kind=kind[patch_material], specular=spec[patch_material],
                           ior=ior[patch_material], transmittance=tau[patch_material])


def fresnel_dielectric(cos_i, n):
    """Unpolarised reflectance of one interface from air (index 1) into index n; cos_i >= 0."""
    cos_i = np.clip(cos_i, 0.0, 1.0)
    sin_t2 = (1.0 - cos_i**2) / n**2
    cos_t = np.sqrt(np.clip(1.0 - sin_t2, 0.0, 1.0))
    rs = (cos_i - n * cos_t) / (cos_i + n * cos_t)
    rp = (n * cos_i - cos_t) / (n * cos_i + cos_t)
    return 0.5 * (rs * rs + rp * rp), cos_t


def pane_fresnel(cos_i, n, tau):
    """(R_slab, T_slab) of a pane at incidence cos_i (arrays broadcast)."""
    R, cos_t = fresnel_dielectric(cos_i, n)
    tp = np.power(np.clip(tau, 0.0, 1.0), 1.0 / np.maximum(cos_t, 1e-6))
    den = 1.0 - tp**2 * R**2
    T = tp * (1.0 - R) ** 2 / den
    Rs = R + tp**2 * R * (1.0 - R) ** 2 / den
    return Rs, T


def primed_system(rho_p, emit_p, spec: SpecularPatches):
    """The patch system's reflectance and emittance for the unknowns B' (see module doc)."""
    r = spec.received
    mirror = spec.kind == MIRROR
    scale = np.where(mirror, 1.0 / np.maximum(r, 1e-12), 1.0)[:, None]
    rho = np.where((spec.kind == PANE)[:, None], 0.0, rho_p * scale)
    return np.minimum(rho, 1.0), emit_p * scale
