"""What a zone's worker shares whichever transport runs in the zone (`radiosity.transport.zones`
for the rows, `radiosity.transport.zone_hierarchy` for the hierarchy): the zone's sub-scene
(its mesh and specular table), its patches' exchanged means, and where and in how much memory
it runs."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from raytrace.optics.colour import LUMINOUS


def sub_mesh(mesh, elems: np.ndarray, patches: np.ndarray):
    """The mesh of ``patches`` (m,) and their elements ``elems`` (k,), renumbered (vertices
    kept whole; no hemicube items: the zone's rows are already computed)."""
    index = np.full(mesh.n_patches, -1, dtype=np.int64)
    index[patches] = np.arange(len(patches))
    return replace(mesh, elem_corners=mesh.elem_corners[elems], elem_area=mesh.elem_area[elems],
                   elem_centroid=mesh.elem_centroid[elems], elem_normal=mesh.elem_normal[elems],
                   elem_patch=index[mesh.elem_patch[elems]], patch_corners=mesh.patch_corners[patches],
                   patch_area=mesh.patch_area[patches], patch_centroid=mesh.patch_centroid[patches],
                   patch_normal=mesh.patch_normal[patches], patch_surface=mesh.patch_surface[patches],
                   patch_material=mesh.patch_material[patches], patch_polygon=mesh.patch_polygon[patches],
                   items=())


def sub_specular(spec, patches: np.ndarray):
    """The specular table of ``patches`` only (None stays None)."""
    if spec is None:
        return None
    return replace(spec, kind=spec.kind[patches], specular=spec.specular[patches], ior=spec.ior[patches],
                   transmittance=spec.transmittance[patches])


def patch_means(mesh, values: np.ndarray, visible: np.ndarray) -> np.ndarray:
    """(m, C) the area-weighted mean of each patch's visible elements' ``values`` (k, C)."""
    w = mesh.elem_area * visible
    wsum = np.bincount(mesh.elem_patch, weights=w, minlength=mesh.n_patches)
    sums = np.stack([np.bincount(mesh.elem_patch, weights=w * values[:, c], minlength=mesh.n_patches)
                     for c in range(values.shape[1])], axis=1)
    return sums / np.maximum(wsum, 1e-300)[:, None]


def exchanged_flux(area_v: np.ndarray, incoming: np.ndarray) -> float:
    """The luminous flux (lm) arriving through a zone's openings: its visible elements' areas
    ``area_v`` (k,) m2 times the light from the other zones ``incoming`` (k, C) lux, weighted by
    the luminous weights over the first three channels (the plain sum where there are fewer)."""
    per_channel = (area_v[:, None] * incoming).sum(axis=0)
    return float(per_channel[:3] @ LUMINOUS) if incoming.shape[1] >= 3 else float(per_channel.sum())


def worker_name() -> str:
    """The address of the Dask worker running this, or "local"."""
    try:
        from dask.distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return "local"


def rss() -> int:
    """This process's resident memory, bytes (0 where psutil is missing)."""
    try:
        import psutil

        return int(psutil.Process().memory_info().rss)
    except ImportError:
        return 0
