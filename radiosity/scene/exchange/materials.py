"""A material as an imported file states it, before the scene checks it
(`radiosity.scene.exchange.surfaces` turns it into a `radiosity.scene.model.Material`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ImportedMaterial:
    """The scene's material keys: (3,) float64 arrays; emittance in lm/m2."""

    name: str
    reflectance: np.ndarray
    specular: np.ndarray
    transmittance: np.ndarray
    emittance: np.ndarray
    ior: float = 1.5
    roughness: float = 0.0
