"""Solver settings: presets that set patch size, hemicube resolution and tolerance together.

A preset sizes the mesh relative to the scene (a target count of patches over the total surface
area, capped by an absolute size), so a 0.55 m Cornell box and a 6 m office both get a sensible
mesh. Explicit ``[solve]`` keys override the preset; their lengths are in the scene's unit.

| preset    | patches (target) | max patch | elements/patch | hemicube | rays/element | tolerance | map texel |
|-----------|------------------|-----------|----------------|----------|--------------|-----------|-----------|
| draft     | 150              | 1.0 m2    | 1              | 64       | 256          | 1e-3      | 5 cm      |
| balanced  | 600              | 0.25 m2   | 4              | 128      | 1024         | 1e-4      | 2 cm      |
| fine      | 2000             | 0.1 m2    | 4              | 256      | 2048         | 1e-5      | 1 cm      |
| reference | 5000             | 0.04 m2   | 4              | 512      | 8192         | 1e-6      | 0.5 cm    |

The light transport (``transport``): ``matrix`` (element-to-patch form-factor rows, solved on
the patches) or ``hierarchical`` (links between a hierarchy of elements and clusters,
`radiosity.transport.hierarchy`); ``auto`` (the default) takes the matrix up to
AUTO_HIERARCHY_ELEMENTS estimated elements, where it is faster, and the hierarchy above
(benchmarks/scale.py measured the crossover). ``link_tolerance`` is the hierarchy's: a link is
kept when the power it carries is below that share of the power all surfaces send out; per
preset: draft 3e-4, balanced 3e-5, fine 1e-5, reference 1e-5 (balanced at 3e-5: the office floor
at 240k within 1 % of Mitsuba 3 at the time 1e-4 took, benchmarks/scale.py). ``receiver_share``
is its second test, after each solve: a link is also split where sending the source's mean could
be off by more than that share of what the receiver gathers (a dim surface lit by a bright
neighbour); 0 turns it off (default 2e-3; the office floor at 240k: 69 s with it, the work plane
-0.002 % of the matrix, p95 point 0.39 %; 51.5 s without, +0.15 %, 0.77 %).

``fine`` also refines adaptively (subdivision_threshold 0.15, down to a sixteenth of an element,
at most four times the elements); the others mesh uniformly unless ``[solve]`` asks for it.

The figures behind these choices are in docs/benchmarks.md (benchmarks/presets.py).

The same presets size the photon maps of ``radiosity render --indirect gather|photons``
(`PHOTON_PRESETS`; explicit ``[photons]`` keys override them, `radiosity.scene.photons`):

| preset    | global photons | caustic photons | k   | gather rays per hit |
|-----------|----------------|-----------------|-----|---------------------|
| draft     | 50 000         | 20 000          | 30  | 4                   |
| balanced  | 200 000        | 100 000         | 50  | 8                   |
| fine      | 500 000        | 200 000         | 80  | 16                  |
| reference | 2 000 000      | 500 000         | 100 | 64                  |
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from radiosity.scene.errors import InputError

PRESETS = {
    "draft": dict(patches=150, cap=1.0, elements_per_patch=1, hemicube=64, rays=256, tolerance=1e-3,
                  map_texel=0.05, link_tolerance=3e-4),
    "balanced": dict(patches=600, cap=0.25, elements_per_patch=4, hemicube=128, rays=1024, tolerance=1e-4,
                     map_texel=0.02, link_tolerance=3e-5),
    "fine": dict(patches=2000, cap=0.1, elements_per_patch=4, hemicube=256, rays=2048, tolerance=1e-5,
                 subdivision_threshold=0.15, map_texel=0.01, link_tolerance=1e-5),
    "reference": dict(patches=5000, cap=0.04, elements_per_patch=4, hemicube=512, rays=8192, tolerance=1e-6,
                      map_texel=0.005, link_tolerance=1e-5),
}
PHOTON_PRESETS = {
    "draft": dict(global_photons=50_000, caustic_photons=20_000, volume_photons=20_000, k=30, gather=4),
    "balanced": dict(global_photons=200_000, caustic_photons=100_000, volume_photons=100_000, k=50, gather=8),
    "fine": dict(global_photons=500_000, caustic_photons=200_000, volume_photons=200_000, k=80, gather=16),
    "reference": dict(global_photons=2_000_000, caustic_photons=500_000, volume_photons=500_000, k=100,
                      gather=64),
}
BACKENDS = ("auto", "hemicube", "raycast")
METHODS = ("gauss-seidel", "jacobi", "gmres")
TRANSPORTS = ("auto", "matrix", "hierarchical")
#: ``transport = "auto"`` takes the hierarchy above this many (estimated) elements
AUTO_HIERARCHY_ELEMENTS = 20_000


@dataclass(frozen=True)
class Settings:
    """Resolved solver settings (SI units).

    max_patch_area, max_element_area : m2
    hemicube : pixels across the full top face of a hemicube
    rays : rays per element for the raycast backend
    tolerance : target relative error of B (estimated bound, infinity norm)
    specular_depth : specular bounces followed (mirror recursion, ray-tree depth)
    specular_threshold : ray-tree branches below this weight of a primary ray are dropped
    subdivision_threshold : adaptive substructuring splits elements whose luminance departs by
        more than this (relative) from the mean of their neighbours; 0 = off
    min_element_area : m2, no element is split below this; max_elements : the element budget
    max_subdivision_depth : splits of one element at most
    map_texel : m, texel size of the illumination maps (light by way of glass solids and faceted
        mirrors, `radiosity.transport.illumination_maps`): 5, 2, 1, 0.5 cm by preset
    zones : "none" (the scene whole) | "auto" (rooms found from the geometry) |
        "named" (the scene's [[zones]]), `radiosity.mesh.zones`
    backend : "auto" | "hemicube" | "raycast"
    method : "gauss-seidel" (with an ambient correction) | "jacobi" | "gmres"
    transport : "auto" | "matrix" | "hierarchical" (see the module docstring)
    link_tolerance : the hierarchy's link threshold, a share of the power the surfaces send out
    receiver_share : the hierarchy's receiver-relative threshold, a share of what a receiver
        gathers (0: off; `radiosity.transport.hierarchy.transport.receiver_thresholds`)
    """

    preset: str
    max_patch_area: float
    max_element_area: float
    hemicube: int
    rays: int
    tolerance: float
    backend: str = "auto"
    method: str = "gauss-seidel"
    max_sweeps: int = 10_000
    specular_depth: int = 4
    specular_threshold: float = 1e-3
    subdivision_threshold: float = 0.0
    min_element_area: float = 0.0
    max_elements: int = 0
    max_subdivision_depth: int = 3
    map_texel: float = 0.02
    transport: str = "auto"
    link_tolerance: float = 3e-5
    receiver_share: float = 2e-3
    zones: str = "none"

    def formfactor_key(self) -> dict:
        """The settings that change form factors (for the cache key)."""
        return {"max_patch_area": self.max_patch_area, "max_element_area": self.max_element_area,
                "hemicube": self.hemicube, "rays": self.rays, "specular_depth": self.specular_depth,
                "specular_threshold": self.specular_threshold}


def resolve_settings(solve: dict, total_area: float, unit_scale: float, **overrides) -> Settings:
    """Apply the preset named in ``solve`` (default balanced), then explicit keys, then
    ``overrides`` (command-line options, already in SI units, None meaning "not given")."""
    file = solve.get("_file")
    name = overrides.pop("preset", None) or solve.get("preset", "balanced")
    if name not in PRESETS:
        raise InputError(file, "solve.preset", f"'{name}' is not one of {', '.join(PRESETS)}")
    p = PRESETS[name]
    patch = min(p["cap"], total_area / p["patches"])
    s = Settings(preset=name, max_patch_area=patch, max_element_area=patch / p["elements_per_patch"],
                 hemicube=p["hemicube"], rays=p["rays"], tolerance=p["tolerance"],
                 subdivision_threshold=p.get("subdivision_threshold", 0.0), map_texel=p["map_texel"],
                 link_tolerance=p["link_tolerance"])
    area_scale = unit_scale**2
    explicit = {}
    for key in ("max_patch_area", "max_element_area", "min_element_area"):
        if key in solve:
            explicit[key] = solve[key] * area_scale
    if "map_texel" in solve:
        explicit["map_texel"] = solve["map_texel"] * unit_scale
    if "max_patch_area" in explicit and "max_element_area" not in explicit:
        explicit["max_element_area"] = explicit["max_patch_area"] / p["elements_per_patch"]
    for key in ("hemicube", "rays", "tolerance", "backend", "method", "max_sweeps",
                "specular_depth", "specular_threshold", "subdivision_threshold", "max_elements",
                "max_subdivision_depth", "transport", "link_tolerance", "receiver_share", "zones"):
        if key in solve:
            explicit[key] = solve[key]
    explicit.update({k: v for k, v in overrides.items() if v is not None})
    s = replace(s, **explicit)
    if s.backend not in BACKENDS:
        raise InputError(file, "solve.backend", f"'{s.backend}' is not one of {', '.join(BACKENDS)}")
    if s.method not in METHODS:
        raise InputError(file, "solve.method", f"'{s.method}' is not one of {', '.join(METHODS)}")
    if s.transport not in TRANSPORTS:
        raise InputError(file, "solve.transport", f"'{s.transport}' is not one of {', '.join(TRANSPORTS)}")
    if not (isinstance(s.link_tolerance, (int, float)) and 0 < s.link_tolerance < 1):
        raise InputError(file, "solve.link_tolerance", f"{s.link_tolerance!r} must be a number above 0 and below 1")
    if not (isinstance(s.receiver_share, (int, float)) and not isinstance(s.receiver_share, bool)
            and 0 <= s.receiver_share < 1):
        raise InputError(file, "solve.receiver_share", f"{s.receiver_share!r} must be a number from 0 (off) to below 1")
    if not 8 <= s.hemicube <= 4096 or s.hemicube % 2:
        raise InputError(file, "solve.hemicube", f"{s.hemicube} must be an even number from 8 to 4096")
    if s.tolerance >= 1:
        raise InputError(file, "solve.tolerance", f"{s.tolerance:g} must be below 1")
    if s.subdivision_threshold < 0:
        raise InputError(file, "solve.subdivision_threshold",
                         f"{s.subdivision_threshold:g} must not be negative (0 = off)")
    if s.max_element_area > s.max_patch_area:
        s = replace(s, max_element_area=s.max_patch_area)
    if s.subdivision_threshold > 0:
        # adaptive defaults: split down to a sixteenth of an element, four times the elements
        if s.min_element_area <= 0:
            s = replace(s, min_element_area=s.max_element_area / 16)
        if s.max_elements <= 0:
            s = replace(s, max_elements=int(4 * total_area / s.max_element_area))
    return s


def scene_area(scene) -> float:
    """The total area of a scene's polygons (its unit squared): what a preset's patch count is
    spread over."""
    from radiosity.scene.geometry import polygon_normal_area

    return sum(sum(polygon_normal_area(p)[1] for p in s.polygons) for s in scene.surfaces)


def settings_for(scene, **overrides) -> Settings:
    """The `Settings` of a scene: its ``[solve]`` table over its preset, sized to its area, then
    ``overrides`` (`resolve_settings`). A scene with ``[[zones]]`` is solved by those zones
    (``zones = "named"``) unless its ``[solve] zones`` is "none"."""
    s = resolve_settings(scene.solve, scene_area(scene), scene.unit_scale, **overrides)
    if getattr(scene, "zones", ()) and scene.solve.get("zones") != "none":
        s = replace(s, zones="named")
    return s
