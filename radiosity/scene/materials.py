"""The material kinds the specular machinery tells apart (scene data): which materials are
mirrors or panes, and their specular coefficients per patch.

The material rule of `raytrace.optics.bsdf`: a material with a transmittance is a PANE; one
with a specular part is a MIRROR where its roughness is at most ``GLOSSY_FOLD_ROUGHNESS`` (a
rougher one is folded into the diffuse reflectance, `effective_reflectance`, which the solve
uses, and the material is DIFFUSE). Specular weights are luminous (Y) scalars: a coloured
mirror's tint is carried by the ray-tracing pass, not by the extended form factors
(`radiosity.transport.specular`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from raytrace.optics.colour import LUMINOUS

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
    """Per material (kind, specular Y, ior, transmittance Y).

    The material rule of `raytrace.optics.bsdf`: a specular part is a MIRROR only where its
    roughness is at most ``GLOSSY_FOLD_ROUGHNESS``; a rougher one is folded into the diffuse
    reflectance (`effective_reflectance`, which the solve uses) and the material is DIFFUSE."""
    from raytrace.optics.bsdf import folds_specular

    kind = np.array([PANE if np.any(m.transmittance > 0) else
                     MIRROR if np.any(m.specular > 0) and not folds_specular(m.specular, m.roughness, m.transmittance)
                     else DIFFUSE for m in materials], dtype=np.int64)
    spec = np.array([float(m.specular @ LUMINOUS) for m in materials])
    ior = np.array([m.ior for m in materials])
    tau = np.array([float(m.transmittance @ LUMINOUS) for m in materials])
    return kind, spec, ior, tau


def has_specular(materials) -> bool:
    """Whether any material is a mirror or a pane under the material rule (a glossy part rougher
    than the rule's threshold is folded into the diffuse reflectance, so it needs no specular
    transfer): the scenes that run the specular machinery."""
    return bool(np.any(material_kinds(materials)[0] != DIFFUSE))


def has_kind(materials, kind: int) -> bool:
    """Whether some material is of ``kind`` (DIFFUSE, MIRROR or PANE)."""
    return bool(np.any(material_kinds(materials)[0] == kind))


def specular_patches(materials, patch_material) -> SpecularPatches:
    kind, spec, ior, tau = material_kinds(materials)
    return SpecularPatches(kind=kind[patch_material], specular=spec[patch_material],
                           ior=ior[patch_material], transmittance=tau[patch_material])
