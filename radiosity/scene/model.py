"""The scene as the rest of the pipeline sees it: materials, surfaces, luminaires, grids, views.

`radiosity.scene.load.load_scene` reads a scene file (TOML) into these, in metres. See docs/scene-file.md
for the format::

    [scene]
    name = "Office"
    length_unit = "m"            # m | cm | mm | ft | in
    up = [0, 0, 1]

    [materials.wall]
    reflectance = 0.7            # scalar or [r, g, b], 0 <= rho < 1
    emittance = 0                # lm/m2, scalar or [r, g, b]

    [[surfaces]]
    box = { min = [0, 0, 0], max = [6, 4, 3] }
    material = "wall"

    [solve]
    preset = "balanced"
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

LENGTH_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "ft": 0.3048, "in": 0.0254}


@dataclass(frozen=True)
class Material:
    """Optical properties of a surface.

    Parameters (scene keys under ``[materials.NAME]``)
    ----------
    reflectance : (3,) float64, diffuse reflectance per channel, 0 <= rho < 1 (default 0.5)
    emittance : (3,) float64, lm/m2, self-emitted exitance (default 0)
    specular : (3,) float64, ideal specular reflectance; reflectance + specular <= 1 (default 0)
    transmittance : (3,) float64, specular transmittance (default 0), with ``ior`` (default 1.5)
    roughness : float, glossy lobe width used by the ray-tracing pass (default 0)
    """

    name: str
    reflectance: np.ndarray
    emittance: np.ndarray
    specular: np.ndarray
    transmittance: np.ndarray
    ior: float = 1.5
    roughness: float = 0.0
    spectrum: np.ndarray | None = None  # (401,) spectral reflectance (`spectrum = "FILE.csv"`)


@dataclass(frozen=True)
class Surface:
    """One ``[[surfaces]]`` entry, as planar polygons in metres.

    polygons : list of (k, 3) float64 arrays, metres, counter-clockwise seen from the lit side
    material_ids : (len(polygons),) int, index into `Scene.materials`
    """

    index: int
    kind: str  # "box" | "polygon" | "mesh"
    label: str
    polygons: list
    material_ids: np.ndarray
    source: Path | None = None  # the mesh file, for mesh surfaces
    motion: np.ndarray | None = None  # (3,) metres per unit shutter time (`motion = [dx, dy, dz]`)


@dataclass(frozen=True)
class Luminaire:
    """One ``[[luminaires]]`` entry (photometric file or bare point source)."""

    name: str
    position: np.ndarray  # (3,) metres
    aim: np.ndarray  # (3,) unit vector
    rotation: float  # degrees about the aim
    dimming: float
    color: np.ndarray  # (3,) multiplier per channel
    intensity: float | None  # cd, for a bare point source
    photometry: Path | None
    distribution: object = None  # a candela table (Photometry) from an imported file (glTF spot)
    luminous_size: tuple | None = None  # (width, length) metres: `luminous_size = [w, l]`
    # the standards (radiosity.scene.maintenance, radiosity.scene.spectra)
    maintenance_factor: float | None = None  # CIE 97 MF: its own, else [maintenance]'s (load), else 1
    emergency: bool = False  # an emergency luminaire (EN 1838)
    emergency_factor: float = 1.0  # the fraction of its flux on battery
    spectrum: np.ndarray | None = None  # (401,) relative spectral power, or None
    spectrum_name: str | None = None  # the scene's `spectrum` value


@dataclass(frozen=True)
class Grid:
    """One ``[[grids]]`` entry: a work plane (height over the floor) or a rectangle."""

    name: str
    spacing: float  # metres
    height: float | None = None  # metres, work plane
    margin: float = 0.0  # metres
    origin: np.ndarray | None = None  # (3,) metres
    u: np.ndarray | None = None  # (3,) metres
    v: np.ndarray | None = None  # (3,) metres
    required: dict | None = None  # EN 12464-1 task requirement {"E_m": lux, "U_o": ratio}
    ugr_limit: float | None = None  # `UGR_L`, the task's glare limit
    kind: str = "plane"  # "plane" | "cylindrical" (E_z) | "vertical" (normal `facing`)
    facing: np.ndarray | None = None  # (3,) unit, the normal of a vertical grid's points
    melanopic_edi: float | None = None  # lux, the threshold of melanopic EDI (WELL v2 L03)
    melanopic_share: float = 1.0  # the share of the points that must reach it


@dataclass(frozen=True)
class View:
    """One ``[[views]]`` entry: a camera for the ray-tracing pass and the walkthrough."""

    name: str
    eye: np.ndarray
    look_at: np.ndarray
    up: np.ndarray
    fov: float
    resolution: tuple
    aperture: float
    focus_distance: float
    samples: int
    shutter_open: float = 0.0  # `shutter = { open, close, function }`, in shutter time units
    shutter_close: float = 1.0
    shutter_function: str = "box"  # "box" | "gaussian"


@dataclass(frozen=True)
class Zone:
    """One ``[[zones]]`` entry: a room of a building named by hand (``name``, ``surfaces``)."""

    name: str
    surfaces: tuple  # indices of its [[surfaces]] entries


@dataclass(frozen=True)
class Scene:
    """A validated scene, in metres. ``solve`` holds the raw ``[solve]`` table (see `presets`)."""

    path: Path
    name: str
    up: np.ndarray
    materials: list
    surfaces: list
    luminaires: list = field(default_factory=list)
    grids: list = field(default_factory=list)
    views: list = field(default_factory=list)
    solve: dict = field(default_factory=dict)
    length_unit: str = "m"
    referenced_files: tuple = ()  # mesh files (photometry files are on the luminaires)
    # optional tables, each validated by the module that models it (None: not in the scene)
    site: object = None  # [site]: radiosity.scene.daylight_tables.Site
    sky: object = None  # [sky]: radiosity.scene.daylight_tables.SkyTable
    sun: object = None  # [sun]: radiosity.scene.daylight_tables.SunTable
    photons: object = None  # [photons]: raytrace.photons
    medium: object = None  # [medium]: raytrace.medium
    warnings: tuple = ()  # one line each: what loading noticed that is no error (an IFC room open to the sky)
    # the standards (radiosity.scene.maintenance, .tasks, .emergency, .spectra)
    maintenance: object = None  # [maintenance]: Maintenance
    task_areas: list = field(default_factory=list)  # [[task_areas]]: TaskArea
    compliance: object = None  # [compliance]: Compliance (room type, walls, ceilings)
    escape_routes: list = field(default_factory=list)  # [[escape_routes]]: EscapeRoute
    open_areas: list = field(default_factory=list)  # [[open_areas]]: OpenArea
    spectral: object = None  # SpectralSetup where any spectrum is given, else None (RGB)
    zones: tuple = ()  # [[zones]]: Zone, the rooms named by hand (radiosity.mesh.zones)

    @property
    def unit_scale(self) -> float:
        """Metres per scene length unit."""
        return LENGTH_UNITS[self.length_unit]
