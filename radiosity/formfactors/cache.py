"""On-disk cache of form factors (npz, no pickle), keyed by geometry + meshing + backend settings,
and of the first shot's per-element arrays (npy), with every key the solve uses: `cache_key`
(the form factors), `direct_key` (a luminaire's straight light on the elements), `emitter_key`
(the emitting surfaces' light by shadow rays).

Materials and luminaires' dimming are not part of the form factors' key, so changing a
reflectance or an emittance re-solves from the cached matrix. The cache folder is ``$RADIOSITY_CACHE`` or
``~/.cache/radiosity``; each entry is one ``<sha256>.npz``.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np

from raytrace.atomic import atomic_write
from radiosity.formfactors import FormFactors

#: bumped when what a cache holds is computed differently (2: hemicube rows with panes, the pane
#: slab law, IES tilt, earcut triangles of the emitters); it keys the form factors and, through
#: the pipeline, the direct-light caches of luminaires and emitting surfaces too
CACHE_VERSION = 2


def cache_dir() -> Path:
    return Path(os.environ.get("RADIOSITY_CACHE") or Path.home() / ".cache" / "radiosity")


def cache_key(mesh, backend: str, settings, specular=None) -> str:
    """sha256 over the mesh arrays, the backend and the settings that change form factors (and,
    with mirrors or panes, their specular properties: extended form factors depend on them)."""
    h = hashlib.sha256()
    h.update(json.dumps({"version": CACHE_VERSION, "backend": backend,
                         **settings.formfactor_key()}, sort_keys=True).encode())
    if specular is not None and specular.any:
        for arr in (specular.kind, specular.specular, specular.ior, specular.transmittance):
            h.update(np.ascontiguousarray(arr).tobytes())
    for arr in (mesh.vertices, mesh.elem_corners, mesh.patch_corners, mesh.elem_patch):
        h.update(np.ascontiguousarray(arr).tobytes())
    return h.hexdigest()


def load(key: str, folder: Path | None = None) -> FormFactors | None:
    from scipy.sparse import csr_matrix

    path = (folder or cache_dir()) / f"{key}.npz"
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as d:
            matrix = csr_matrix((d["data"], d["indices"], d["indptr"]), shape=tuple(d["shape"]))
            back = d["back_fraction"]
            hidden = d["hidden"]
            meta = json.loads(str(d["meta"]))
    except (OSError, ValueError, KeyError):
        return None  # a broken entry is recomputed, not trusted
    return FormFactors(matrix=matrix, back_fraction=back, hidden=hidden, backend=meta["backend"],
                       renderer=meta["renderer"], stats={**meta["stats"], "cached": True})


def store(key: str, ff: FormFactors, folder: Path | None = None) -> Path:
    path = (folder or cache_dir()) / f"{key}.npz"
    meta = json.dumps({"backend": ff.backend, "renderer": ff.renderer, "stats": ff.stats})
    m = ff.matrix

    def write(tmp):
        with open(tmp, "wb") as f:  # a file object: savez must not append ".npz"
            np.savez(f, data=m.data, indices=m.indices, indptr=m.indptr, shape=np.array(m.shape),
                     back_fraction=ff.back_fraction, hidden=ff.hidden, meta=np.array(meta))

    atomic_write(path, write)
    return path


def mesh_digest(mesh) -> str:
    """sha256 over the mesh arrays alone (for caches of other per-element quantities)."""
    h = hashlib.sha256()
    for arr in (mesh.vertices, mesh.elem_corners, mesh.patch_corners, mesh.elem_patch):
        h.update(np.ascontiguousarray(arr).tobytes())
    return h.hexdigest()


def load_array(key: str, folder: Path | None = None) -> np.ndarray | None:
    """A cached plain array (e.g. a luminaire's direct light on the elements), or None."""
    path = (folder or cache_dir()) / f"{key}.npy"
    if not path.is_file():
        return None
    try:
        return np.load(path, allow_pickle=False)
    except (OSError, ValueError):
        return None


def store_array(key: str, array: np.ndarray, folder: Path | None = None) -> Path:
    path = (folder or cache_dir()) / f"{key}.npy"

    def write(tmp):
        with open(tmp, "wb") as f:  # a file object: save must not append ".npy"
            np.save(f, array, allow_pickle=False)

    atomic_write(path, write)
    return path


def direct_key(mesh, identity: str) -> str:
    """The key of one luminaire's straight light on the elements (ne,) lux, before dimming and
    colour: the mesh and the luminaire's ``identity`` (placement and photometry,
    `radiosity.transport.luminaires.Source.identity`)."""
    digest = mesh_digest(mesh) + ":straight"
    return hashlib.sha256(f"direct-v{CACHE_VERSION}:{digest}:{identity}".encode()).hexdigest()


def emitter_key(mesh, emitters, hidden, points_per_side: int, visibility_samples: int) -> str:
    """The key of the emitting surfaces' light (ne, 6) lux by shadow rays
    (`radiosity.transport.emitting_surfaces.emitter_light`): the mesh, the hidden elements, the
    sample counts, each emitter's outline, emittance and points and, through mirrors and panes,
    the image chains, the reflectors and the specular table."""
    h = hashlib.sha256(f"emitters-v{CACHE_VERSION}:{mesh_digest(mesh)}:{points_per_side}:"
                       f"{visibility_samples}".encode())
    h.update(np.ascontiguousarray(hidden).tobytes())
    for e in emitters:
        for a in (e.outline, e.emittance, e.points):
            h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    spec = getattr(emitters, "spec", None)
    if spec is not None:
        h.update(repr([(c.emitter, c.path) for c in emitters.chains]).encode())
        h.update(repr([(r.outline.tolist(), r.normal.tolist(), r.specular, r.ior, r.transmittance)
                       for r in emitters.reflectors]).encode())
        h.update(np.concatenate([spec.kind, spec.ior, spec.transmittance, spec.specular]).tobytes())
    return h.hexdigest()
