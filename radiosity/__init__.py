"""Radiosity-focused architectural lighting simulator.

The Python API (`radiosity.api`), the same calls the command line makes::

    import radiosity

    scene = radiosity.load_scene("sample_rooms/office/scene.toml")
    solution = radiosity.solve(scene, preset="draft")        # Solution: .irradiance (n, 3) lux, ...
    report = radiosity.analyze(scene, "out/office")           # Report: .grids["workplane"]["illuminance"]
    images = radiosity.render(scene, "out/render", solution=solution)   # {view: (h, w, 3) cd/m2}

The names are exported lazily (a module ``__getattr__``), so ``import radiosity`` loads nothing
but this file; the stages' heavy parts (GL, Embree, VTK) are imported by the modules that need
them when they run.
"""

import raytrace  # noqa: F401  (first: a writable numba cache for every kernel, raytrace/jit_cache.py)
from radiosity.scene.version import __version__

#: the Python API, from `radiosity.api`, but `FigureProcess` (`radiosity.results.figure_process`,
#: a light module: the command line starts one before the API's imports)
__all__ = ["FigureProcess", "InputError", "Report", "SceneWarning", "Solution", "analyze", "analyze_batch",
           "annual", "export", "load_scene", "render", "report", "solve", "view"]


def __getattr__(name):
    if name == "FigureProcess":
        from radiosity.results.figure_process import FigureProcess

        return FigureProcess
    if name in __all__:
        from radiosity import api

        return getattr(api, name)
    raise AttributeError(f"module 'radiosity' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
