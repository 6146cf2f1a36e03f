"""The ray engine and the view-dependent pass: arrays in, arrays out (never imports radiosity)."""

from pathlib import Path as _Path

from raytrace.jit_cache import ensure_numba_cache as _ensure_numba_cache

# numba's compiled kernels (cache=True) need a writable cache; a read-only install falls back to a
# temporary folder (raytrace/jit_cache.py). radiosity/__init__.py imports this package first.
_ensure_numba_cache([_Path(__file__).parent, _Path(__file__).parent.parent / "radiosity"])
