"""Radiosity-focused architectural lighting simulator.

The pipeline: `scene` (TOML) -> `mesh` (patches, elements) -> `formfactors` -> `solve` ->
`solution`, read by `export` and the commands of `cli`. Heavy parts (GL, Embree, VTK) are imported
lazily by the modules that need them, so ``import radiosity`` is fast.
"""

__version__ = "0.1.0"

import raytrace  # noqa: E402,F401  (first: a writable numba cache for every kernel, raytrace/jit_cache.py)
