"""A solved scene: per-element radiosity, irradiance, luminance, and how it was obtained.

Saved as ``solution.npz`` (plain arrays, no pickle) plus ``summary.json`` (and, through
`radiosity.pipeline.write_solution`, ``solution.vtp``), replaced as one set
(`raytrace.atomic.replace_set`): an interrupted run never leaves a half-written file, and every
member carries the same ``run_id``, which `Solution.load` checks, so a reader never takes a new
solution with an old summary.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from radiosity.scene.errors import InputError
from raytrace.atomic import new_run_id, replace_set
from raytrace.optics.colour import LUMINOUS

FORMAT_VERSION = 1
#: a loader that finds solution.npz and summary.json of two runs (a set being replaced as it
#: reads) tries again this many times, this long apart, before it reports the mismatch
LOAD_RETRIES = 20
LOAD_RETRY_SECONDS = 0.05


@dataclass
class Solution:
    """Element-level results (ne elements, nv vertices), SI photometric units.

    vertices : (nv, 3) float64 m; elem_corners : (ne, 4) int64 (-1 = triangle)
    radiosity : (ne, 3) lm/m2; irradiance : (ne, 3) lux, of which ``direct`` (ne, 3) lux came
    straight from luminaires; reflectance, emittance : (ne, 3)
    caustic : (ne,) lux, the luminous part of ``irradiance`` that came from a source by way of
        specular surfaces only (mirror images, beam-traced caustic polygons, illumination maps);
        zeros where the scene has no specular path
    area : (ne,) m2; normal, centroid : (ne, 3); surface_id, material_id, patch_id : (ne,) int64
    hidden : (ne,) bool, enclosed elements (under furniture), excluded from the solve
    hanging : (h, 3) int64 rows (vertex, a, b): T-vertices of adaptive refinement, whose vertex
        values are interpolated along the unsplit edge a-b so the display has no seams
    summary : dict, what summary.json holds (counts, backend, timings, convergence, energy)

    Derived: ``illuminance`` (ne,) lux and ``luminance`` (ne,) cd/m2 (the luminous values of
    irradiance and radiosity / pi), ``mesh`` (pyvista.PolyData, built lazily); `Solution.load`
    reads an OUT folder back.
    """

    vertices: np.ndarray
    elem_corners: np.ndarray
    radiosity: np.ndarray
    irradiance: np.ndarray
    reflectance: np.ndarray
    emittance: np.ndarray
    area: np.ndarray
    normal: np.ndarray
    centroid: np.ndarray
    surface_id: np.ndarray
    material_id: np.ndarray
    patch_id: np.ndarray
    hidden: np.ndarray
    direct: np.ndarray
    hanging: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), dtype=np.int64))
    summary: dict = field(default_factory=dict)
    caustic: np.ndarray | None = None
    #: files written with the solution set, not kept in solution.npz: {name: writer(tmp, run_id)}
    #: (OUT/caustics.vtp, radiosity.transport.caustic_output)
    outputs: dict = field(default_factory=dict, repr=False, compare=False)
    #: the illumination maps at texel resolution (radiosity.transport.illumination_maps
    #: IlluminationMaps, saved as illumination_maps.npz beside the solution) or None
    maps: object = None
    #: the spectral solve (radiosity.transport.spectral.SpectralSolution: (ne, 2 bands) radiosity,
    #: irradiance, emittance) where the scene gives a spectrum, else None; saved in solution.npz
    #: as spectral_radiosity, spectral_irradiance, spectral_emittance, spectral_bands
    spectral: object = None
    #: (ne, 3) lm/m2, the radiosity of the daylight alone (the same system solved for the
    #: daylight's first shot, no emission: the daylight factors' reflected part), where the scene
    #: has a [sky] or [sun] and luminaires or emitting surfaces too; else None (the radiosity is
    #: the daylight's, or there is none). Saved in solution.npz as daylight_radiosity
    daylight_radiosity: np.ndarray | None = None

    ARRAYS = ("vertices", "elem_corners", "radiosity", "irradiance", "direct", "reflectance",
              "emittance", "area", "normal", "centroid", "surface_id", "material_id", "patch_id",
              "hidden", "hanging", "caustic")

    def __post_init__(self):
        if self.caustic is None:
            self.caustic = np.zeros(len(self.area))

    @property
    def illuminance(self) -> np.ndarray:
        """(ne,) lux, the luminous (Y) value of the irradiance."""
        return self.irradiance @ LUMINOUS

    @property
    def luminance(self) -> np.ndarray:
        """(ne,) cd/m2 = Y(B) / pi for diffuse surfaces."""
        return (self.radiosity @ LUMINOUS) / np.pi

    @cached_property
    def mesh(self):
        """The elements as a pyvista.PolyData (one cell per element, the cell and point arrays of
        ``solution.vtp``: `radiosity.results.polydata.to_polydata`), built on first use; pyvista
        is imported then, not before."""
        from radiosity.results.polydata import to_polydata

        return to_polydata(self)

    def vertex_values(self, values: np.ndarray) -> np.ndarray:
        """Element values (ne, ...) interpolated to the vertices (nv, ...) for display: the
        least-squares plane through the visible elements around a vertex, kept within their
        range, a bounded linear extrapolation on the outline of a polygon's visible part,
        T-vertices along their edge (`radiosity.results.reconstruct`)."""
        from radiosity.results.reconstruct import vertex_values

        return vertex_values(self.vertices, self.elem_corners, self.area, self.hidden,
                             self.hanging, values)

    def writers(self, run_id: str) -> dict:
        """{file name: writer(tmp_path)} of solution.npz and summary.json, both stamped with
        ``run_id`` (the summary last: readers look at it first)."""
        arrays = {name: getattr(self, name) for name in self.ARRAYS}
        if self.spectral is not None:
            arrays.update({f"spectral_{k}": getattr(self.spectral, k) for k in ("radiosity", "irradiance", "emittance")})
            arrays["spectral_bands"] = np.array(self.spectral.bands)
        if self.daylight_radiosity is not None:
            arrays["daylight_radiosity"] = self.daylight_radiosity
        arrays["format_version"] = np.array(FORMAT_VERSION)
        arrays["run_id"] = np.array(run_id)
        self.summary["run_id"] = run_id

        def write_npz(tmp):
            with open(tmp, "wb") as f:  # a file object: savez must not append ".npz"
                np.savez_compressed(f, **arrays)

        def write_summary(tmp):  # serialised when written: the members before it may add timings
            Path(tmp).write_text(json.dumps(self.summary, indent=2, default=_json_default))

        return {"solution.npz": write_npz, "summary.json": write_summary}

    def save(self, out_dir, *, also: dict | None = None) -> None:
        """Replace OUT's solution set: ``also`` ({name: writer(tmp_path, run_id)}, e.g. the VTK
        export) first, then solution.npz, then summary.json; nothing is replaced if a writer fails."""
        run_id = new_run_id()
        extra = {name: (lambda tmp, w=w: w(tmp, run_id)) for name, w in (also or {}).items()}
        replace_set(out_dir, {**extra, **self.writers(run_id)})

    @classmethod
    def reusable(cls, out, digest: str, settings: dict, *, daylight: bool) -> "Solution | None":
        """OUT's solution where it is of the same scene (``digest``, its files' sha256) and
        ``settings`` (the plain dict summary.json keeps) and, where the scene needs them
        (``daylight``), holds the daylight factors' own radiosity; else None (a stale or foreign
        folder is solved afresh)."""
        from pathlib import Path

        if not (Path(out) / "solution.npz").is_file():
            return None
        try:
            old = cls.load(out)
        except Exception:  # a stale or foreign folder: solve afresh
            return None
        same = (old.summary.get("scene_sha256") == digest and old.summary.get("settings") == settings
                and (old.daylight_radiosity is not None or not daylight))
        return old if same else None

    @classmethod
    def load(cls, out_dir) -> "Solution":
        out = Path(out_dir)
        npz, js = out / "solution.npz", out / "summary.json"
        for f in (npz, js):
            if not f.is_file():
                raise InputError(f, None, "no solution here (run `radiosity solve` first)")
        for attempt in range(LOAD_RETRIES + 1):
            try:
                with np.load(npz, allow_pickle=False) as data:
                    missing = [a for a in cls.ARRAYS if a not in data]
                    if missing:
                        raise InputError(npz, missing[0], "array missing from the solution")
                    arrays = {a: data[a] for a in cls.ARRAYS}
                    spectral = _spectral_arrays(data)
                    daylight = data["daylight_radiosity"] if "daylight_radiosity" in data else None
                    run_id = str(data["run_id"]) if "run_id" in data else None
                summary = json.loads(js.read_text())
            except (ValueError, OSError) as exc:
                raise InputError(npz, None, f"unreadable solution ({exc})") from None
            if summary.get("run_id") == run_id:
                from radiosity.transport.illumination_maps import load_maps

                if spectral is not None:
                    spectral.record = summary.get("spectral", {})
                return cls(**arrays, summary=summary, maps=load_maps(out, run_id), spectral=spectral,
                           daylight_radiosity=daylight)
            time.sleep(LOAD_RETRY_SECONDS)  # a writer is replacing the set: read it again
        raise InputError(js, "run_id", f"summary.json is not from the run that wrote {npz.name} "
                         "(solve again to write them as one set)")


def _spectral_arrays(data):
    """The spectral solve's arrays of a loaded solution.npz, or None."""
    if "spectral_bands" not in data:
        return None
    from radiosity.transport.spectral import SpectralSolution

    return SpectralSolution(bands=int(data["spectral_bands"]), radiosity=data["spectral_radiosity"],
                            irradiance=data["spectral_irradiance"], emittance=data["spectral_emittance"])


def _json_default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")

