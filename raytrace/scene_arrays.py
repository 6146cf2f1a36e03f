"""The renderer's inputs as arrays: `RenderScene` (triangles, materials, the radiosity solution
sampled at vertices and elements); its point luminaires are `raytrace.emitters.PointEmitter`s,
the objects the radiosity solve's first shot and the sensor grids evaluate.

`radiosity.results.render` builds these from a Scene and a Solution; this module never imports
`radiosity`. Units: metres, radiance cd/m2 (photometric RGB), intensity cd, flux lm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RenderScene:
    """Everything the renderer needs, as arrays (nt triangles, nv vertices, nm materials).

    triangles : (nt, 3, 3) float64, metres, at time 0; right-hand normal = the lit (front) side
    material : (nt,) int64, index into the material arrays
    corners : (nt, 4) int64, the vertex indices (into ``vertex_radiance``) of the element the
        triangle belongs to, -1 in column 3 for a triangular element
    half : (nt,) int8, which part of its element a triangle is: 0 = corners (0, 1, 2),
        1 = corners (0, 2, 3) of a quadrilateral
    vertex_radiance : (nv, 3) float64, cd/m2, diffuse radiance leaving the surface at each vertex,
        without self-emission (solution mode: (B - E) / pi; rays mode: the indirect part only)
    element_radiance : (nt, 3) float64, cd/m2, the same per triangle, constant (its element's)
    emitted : (nt, 3) float64, cd/m2, self-emitted radiance (emittance / pi)
    diffuse, specular, transmittance : (nm, 3) float64, reflectance factors
    ior, roughness : (nm,) float64
    thin : (nt,) bool, transmitting triangles that are thin slabs (not faces of a solid)
    motion : (nt, 3) float64, metres per unit shutter time (zeros: static)
    point_lights : tuple of `raytrace.emitters.PointEmitter` (used by ``direct="rays"`` only)
    diffuse_share : (nm, 3) float64 or None (ones): the part of ``vertex_radiance`` a camera path
        shows at the material; a gathered path (``RenderSettings.gather``) reads it whole. Below
        1 where the solve folded a glossy specular part into the diffuse reflectance (the
        material rule of `raytrace.optics.bsdf`: share = rho / (rho + s)): the lobe the camera
        path then draws carries the rest, and a gathered path neither draws it nor scales.
    """

    triangles: np.ndarray
    material: np.ndarray
    corners: np.ndarray
    half: np.ndarray
    vertex_radiance: np.ndarray
    element_radiance: np.ndarray
    emitted: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    transmittance: np.ndarray
    ior: np.ndarray
    roughness: np.ndarray
    thin: np.ndarray
    motion: np.ndarray
    point_lights: tuple = ()
    diffuse_share: np.ndarray | None = None
    sun: object = None
    environment: object = None

    def __post_init__(self):
        tri = np.ascontiguousarray(self.triangles, dtype=np.float64)
        nt = len(tri)
        if tri.shape != (nt, 3, 3):
            raise ValueError(f"triangles must be (n, 3, 3), got {tri.shape}")
        conv = {
            "triangles": tri,
            "material": np.ascontiguousarray(self.material, dtype=np.int64),
            "corners": np.ascontiguousarray(self.corners, dtype=np.int64),
            "half": np.ascontiguousarray(self.half, dtype=np.int8),
            "vertex_radiance": np.ascontiguousarray(self.vertex_radiance, dtype=np.float64),
            "element_radiance": np.ascontiguousarray(self.element_radiance, dtype=np.float64),
            "emitted": np.ascontiguousarray(self.emitted, dtype=np.float64),
            "diffuse": np.ascontiguousarray(self.diffuse, dtype=np.float64).reshape(-1, 3),
            "specular": np.ascontiguousarray(self.specular, dtype=np.float64).reshape(-1, 3),
            "transmittance": np.ascontiguousarray(self.transmittance, dtype=np.float64).reshape(-1, 3),
            "ior": np.ascontiguousarray(self.ior, dtype=np.float64).reshape(-1),
            "roughness": np.ascontiguousarray(self.roughness, dtype=np.float64).reshape(-1),
            "thin": np.ascontiguousarray(self.thin, dtype=np.bool_).reshape(-1),
            "motion": np.ascontiguousarray(self.motion, dtype=np.float64),
            "point_lights": tuple(self.point_lights),
        }
        nm = len(conv["diffuse"])
        share = np.ones((nm, 3)) if self.diffuse_share is None else self.diffuse_share
        conv["diffuse_share"] = np.ascontiguousarray(share, dtype=np.float64).reshape(-1, 3)
        for name, shape in (("material", (nt,)), ("corners", (nt, 4)), ("half", (nt,)),
                            ("element_radiance", (nt, 3)), ("emitted", (nt, 3)), ("thin", (nt,)),
                            ("motion", (nt, 3))):
            if conv[name].shape != shape:
                raise ValueError(f"{name} must have shape {shape}, got {conv[name].shape}")
        nm = len(conv["diffuse"])
        for name in ("specular", "transmittance", "ior", "roughness", "diffuse_share"):
            if len(conv[name]) != nm:
                raise ValueError(f"{name} must have one row per material ({nm})")
        if nt and (conv["material"].min() < 0 or conv["material"].max() >= nm):
            raise ValueError("material index out of range")
        nv = len(conv["vertex_radiance"])
        if conv["vertex_radiance"].shape != (nv, 3):
            raise ValueError("vertex_radiance must be (nv, 3)")
        if nt and conv["corners"].max() >= nv:
            raise ValueError("corners index past vertex_radiance")
        for name, value in conv.items():
            object.__setattr__(self, name, value)

    @property
    def diagonal(self) -> float:
        """Bounding-box diagonal, metres (over the whole motion)."""
        if not len(self.triangles):
            return 1.0
        pts = np.concatenate([self.triangles.reshape(-1, 3),
                              (self.triangles + self.motion[:, None, :]).reshape(-1, 3)])
        return float(np.linalg.norm(np.ptp(pts, axis=0))) or 1.0

    @property
    def moving(self) -> bool:
        return bool(np.any(self.motion != 0))

