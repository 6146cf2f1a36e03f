"""The form-factor stage of the solve, as the pipeline and the annual path both run it: the
backend chosen (`resolve_backend`), then the element-to-patch rows of a mesh read from the cache
(`radiosity.formfactors.cache`) or computed (`radiosity.formfactors.compute_form_factors`) and
stored.

Inputs: a `radiosity.mesh.build.Mesh`, the `radiosity.scene.settings.Settings`, the specular
table per patch (`radiosity.scene.materials.SpecularPatches`, or None: the extended form factors
through mirrors and panes depend on it). Output: a `FormFactors` (F (ne, np) CSR float32, the
back-face fraction (ne,), hidden (ne,) bool) and the summary's "form_factors" record.
"""

from __future__ import annotations

import numpy as np

from radiosity.formfactors import FormFactors, choose_backend, compute_form_factors, probe_renderer
from radiosity.formfactors import cache as ff_cache


def resolve_backend(backend: str, gl: str | None = None) -> str:
    """"hemicube" or "raycast" for a settings' backend: "auto" by the measured rule
    (`radiosity.formfactors.choose_backend`) on the GL renderer this machine gives (probed once)
    or, with ``gl`` (a forced context kind), on that."""
    if backend != "auto":
        return backend
    return choose_backend(probe_renderer()[0] if gl is None else gl)


def form_factors(mesh, settings, *, backend: str, specular=None, use_cache: bool = True, cache_folder=None,
                 workers=None, progress: bool = False, gl=None, client=None,
                 elements=None) -> tuple[FormFactors, dict]:
    """(FormFactors of ``mesh``, the summary's "form_factors" record: backend, renderer,
    cached, cache_key and the computation's counters). ``backend``: a resolved one
    (`resolve_backend`); use_cache False: neither read nor write the cache; ``elements`` (k,)
    int64: those elements' rows only (`compute_form_factors`), cached under a key of their own."""
    if elements is None:
        key = ff_cache.cache_key(mesh, backend, settings, specular)
    else:  # a zone's rows: its elements (seeded by their indices in the whole mesh) to every patch
        import hashlib

        from radiosity.formfactors import element_subset

        elements = np.asarray(elements, dtype=np.int64)
        sub = ff_cache.cache_key(element_subset(mesh, elements), backend, settings, specular)
        key = hashlib.sha256(sub.encode() + elements.tobytes()).hexdigest()
    ff = ff_cache.load(key, cache_folder) if use_cache else None
    cached = ff is not None
    if ff is None:
        ff = compute_form_factors(mesh, settings, backend=backend, workers=workers, progress=progress, gl=gl,
                                  client=client, specular=specular, elements=elements)
        if use_cache:
            ff_cache.store(key, ff, cache_folder)
    record = {"backend": ff.backend, "renderer": ff.renderer, "cached": cached, "cache_key": key,
              **{k: v for k, v in ff.stats.items() if k != "cached"}}
    return ff, record
