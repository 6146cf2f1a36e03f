"""glTF materials and lights (pygltflib reads the file's raw floats; trimesh, which reads the
geometry, rounds ``baseColorFactor`` to bytes).

Materials (glTF 2.0 metallic-roughness; a material the scene's ``[materials]`` names wins):
- ``reflectance`` = baseColorFactor (linear RGB) x (1 - metallicFactor): the non-metal part;
- ``specular`` = baseColorFactor x metallicFactor (a metal reflects in its colour), with
  ``roughness`` = roughnessFactor (the glossy part rougher than the material rule's threshold is
  folded into the diffuse, as for any material);
- ``emittance`` = pi x emissiveFactor x KHR_materials_emissive_strength, lm/m2: the emissive
  value read as a luminance in cd/m2 (glTF leaves its unit open; the extension's text speaks
  of nits). glTF's defaults hold where a factor is absent (metallicFactor 1, roughnessFactor 1).

Lights (KHR_lights_punctual): ``point`` and ``spot`` lights become luminaires at their node's
world position, aimed along the node's -z, ``intensity`` in candela (as the extension defines
it) times ``color`` per channel; a spot's cone falls off between innerConeAngle and
outerConeAngle by the extension's recommended smooth curve. A ``directional`` light is no
luminaire (an error unless the entry says ``lights = false``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from radiosity.scene.model import Material

GLTF_SUFFIXES = (".gltf", ".glb")
#: gamma steps (deg) of the candela table a spot light becomes
SPOT_STEP_DEG = 0.5


class GltfError(ValueError):
    """A glTF file whose materials or lights cannot be used (one-line message)."""


@dataclass(frozen=True)
class GltfLight:
    """name; position (3,) metres; aim (3,) unit; intensity cd; color (3,); cone (inner, outer)
    radians or None for a point light."""

    name: str
    position: np.ndarray
    aim: np.ndarray
    intensity: float
    color: np.ndarray
    cone: tuple | None


def _document(file: Path):
    try:
        import pygltflib
    except ImportError:
        raise GltfError("reading glTF materials needs pygltflib (pip install pygltflib)") from None
    try:
        return pygltflib.GLTF2().load(str(file))
    except Exception as exc:  # pygltflib raises many types for broken files
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise GltfError(f"cannot read glTF file: {why}") from None


def gltf_materials(file: Path) -> dict:
    """{name: Material} of the file's materials."""
    doc = _document(file)
    out = {}
    for i, m in enumerate(doc.materials or []):
        name = m.name or f"material_{i}"
        pbr = m.pbrMetallicRoughness
        base = np.array((pbr.baseColorFactor if pbr and pbr.baseColorFactor else [1, 1, 1, 1])[:3], dtype=np.float64)
        metal = float(pbr.metallicFactor) if pbr and pbr.metallicFactor is not None else 1.0
        rough = float(pbr.roughnessFactor) if pbr and pbr.roughnessFactor is not None else 1.0
        emissive = np.array(m.emissiveFactor or [0, 0, 0], dtype=np.float64)
        strength = 1.0
        ext = (m.extensions or {}).get("KHR_materials_emissive_strength")
        if ext:
            strength = float(ext.get("emissiveStrength", 1.0))
        vals = np.concatenate([base, emissive, [metal, rough, strength]])
        if not np.all(np.isfinite(vals)):
            raise GltfError(f"material '{name}' has a non-finite factor")
        out[name] = Material(name=name, reflectance=base * (1 - metal), specular=base * metal,
                             transmittance=np.zeros(3), emittance=math.pi * emissive * strength,
                             roughness=min(max(rough, 0.0), 1.0))
    return out


def _local_matrix(node) -> np.ndarray:
    if node.matrix:
        return np.array(node.matrix, dtype=np.float64).reshape(4, 4).T  # column-major in glTF
    T = np.eye(4)
    if node.translation:
        T[:3, 3] = node.translation
    R = np.eye(4)
    if node.rotation:
        x, y, z, w = node.rotation
        R[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    S = np.eye(4)
    if node.scale:
        S[:3, :3] = np.diag(node.scale)
    return T @ R @ S


def gltf_lights(file: Path, scale: float, *, allow_directional: bool = False) -> list:
    """The file's KHR_lights_punctual point and spot lights placed by their nodes (metres)."""
    doc = _document(file)
    ext = (doc.extensions or {}).get("KHR_lights_punctual") or {}
    lights = ext.get("lights", [])
    if not lights:
        return []
    nodes = doc.nodes or []
    roots = []
    for sc in (doc.scenes or []):
        roots.extend(sc.nodes or [])
    if not roots:
        children = {c for n in nodes for c in (n.children or [])}
        roots = [i for i in range(len(nodes)) if i not in children]
    out = []
    stack = [(i, np.eye(4)) for i in roots]
    seen = set()
    while stack:
        i, parent = stack.pop()
        if i in seen or not 0 <= i < len(nodes):
            continue
        seen.add(i)
        node = nodes[i]
        world = parent @ _local_matrix(node)
        for c in node.children or []:
            stack.append((c, world))
        ref = (node.extensions or {}).get("KHR_lights_punctual")
        if not ref or "light" not in ref:
            continue
        k = int(ref["light"])
        if not 0 <= k < len(lights):
            raise GltfError(f"node '{node.name or i}' refers to light {k}, which the file does not define")
        light = lights[k]
        name = light.get("name") or node.name or f"light_{k}"
        kind = light.get("type")
        if kind == "directional":
            if allow_directional:
                continue
            raise GltfError(f"directional light '{name}' is no luminaire (set lights = false to leave the "
                            "file's lights out)")
        if kind not in ("point", "spot"):
            raise GltfError(f"light '{name}' has unknown type '{kind}'")
        aim = -world[:3, 2]
        if np.linalg.norm(aim) == 0:
            raise GltfError(f"light '{name}' has a degenerate node transform")
        cone = None
        if kind == "spot":
            spot = light.get("spot", {})
            cone = (float(spot.get("innerConeAngle", 0.0)), float(spot.get("outerConeAngle", math.pi / 4)))
            if not 0 <= cone[0] < cone[1] <= math.pi / 2:
                raise GltfError(f"spot light '{name}': cone angles must satisfy 0 <= inner < outer <= pi/2")
        intensity = float(light.get("intensity", 1.0))
        color = np.array(light.get("color", [1, 1, 1]), dtype=np.float64)
        if not (math.isfinite(intensity) and intensity >= 0 and np.all(np.isfinite(color)) and np.all(color >= 0)):
            raise GltfError(f"light '{name}' has a negative or non-finite intensity or colour")
        out.append(GltfLight(name=name, position=world[:3, 3] * scale, aim=aim / np.linalg.norm(aim),
                             intensity=intensity, color=color, cone=cone))
    return out


def spot_falloff(cos_angle, inner: float, outer: float):
    """KHR_lights_punctual's recommended spot attenuation: a smooth step, squared, from 0 at the
    outer cone to 1 at the inner cone; ``cos_angle`` the cosine from the spot's axis."""
    c_in, c_out = math.cos(inner), math.cos(outer)
    s = 1.0 / max(1e-3, c_in - c_out)
    a = np.clip(np.asarray(cos_angle, dtype=np.float64) * s - c_out * s, 0.0, 1.0)
    return a * a


def spot_photometry(light: GltfLight, label: str):
    """A candela table (radiosity.scene.photometry.table.Photometry) of a spot light: symmetric
    about its aim, gamma from the nadir (the aim) in SPOT_STEP_DEG steps."""
    from radiosity.scene.photometry.table import Photometry

    gamma = np.arange(0.0, 180.0 + SPOT_STEP_DEG / 2, SPOT_STEP_DEG)
    cd = light.intensity * spot_falloff(np.cos(np.radians(gamma)), *light.cone)
    candela = np.vstack([cd, cd])
    flux = float(2 * np.pi * np.trapezoid(cd * np.sin(np.radians(gamma)), np.radians(gamma)))
    return Photometry(vertical_deg=gamma, horizontal_deg=np.array([0.0, 360.0]), candela=candela,
                      lumens=flux, source=f"{label}: spot light '{light.name}'")
