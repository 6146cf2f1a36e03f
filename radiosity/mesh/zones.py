"""A building's zones: which patches belong to which room (`plan_zones`).

The zoned solve (`radiosity.transport.zones`) gives each zone to a Dask worker: the worker
computes its own elements' rows only, and the light through the openings between zones is
exchanged in block Gauss-Seidel rounds. The partition decides how much work a round does and how
many rounds there are, never the answer: every coupling between zones is carried by the
exchange, so a poor partition converges more slowly to the same solution.

- ``[[zones]]`` (``name``, ``surfaces``): by hand (`named_zones`); surfaces named in no zone form
  one more zone, "rest".
- ``[solve] zones = "auto"``: the rooms found from the geometry (`auto_zones`), a watershed of
  the air: the scene's bounding box is cut into voxels (``h``, 0.1 m or coarser so that at most
  `MAX_VOXELS` are made), the voxels that a surface passes through are solid, and the distance
  of every free voxel to the nearest solid one is taken. Where it exceeds `OPENING_HALF_WIDTH`
  (0.6 m) lies the core of a room: a door (0.9 m), a stair opening or a corridor narrower than
  1.2 m has no such core, so it parts the cores, whose connected components are the rooms' seeds.
  The seeds then grow over the free voxels (face neighbours, breadth first, never through a
  solid voxel), and each patch joins the room in front of it (its centroid stepped along its
  normal). A glazed partition is a surface, so it parts rooms as a wall does; the light through
  it is exchanged like the light through a door. Rooms too small to hold a core (a closet under
  1.2 m across) join a neighbour. The thin layer of air kept around the scene's bounding box
  holds no core: a surface facing outside joins the room whose air reaches it through an
  opening, or else the room behind it.
  This was chosen over connected components of form-factor coupling because it needs no form
  factors (which are what the zones exist to split) and it is robust to how the walls are
  modelled (one face or two, thick or not).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: metres: free space farther than this from every surface is a room's core (an opening up to
#: twice as wide, 1.2 m, parts two rooms)
OPENING_HALF_WIDTH = 0.6
#: the voxel edge of the auto zones, metres, unless the scene needs coarser ones
VOXEL = 0.1
#: metres: how far a patch with solid voxels in front of it looks for the room it faces
FRONT_SEARCH = 1.0
#: the most voxels the auto zones make (int32 labels and float64 distances: about 60 MB)
MAX_VOXELS = 4_000_000


@dataclass(frozen=True)
class ZonePlan:
    """A partition of a mesh's patches into zones.

    names : (nz,) str; patch_zone : (np,) int64, the zone of each patch; method : "named" | "auto"
    """

    names: tuple
    patch_zone: np.ndarray
    method: str

    @property
    def count(self) -> int:
        return len(self.names)

    def elements(self, mesh, z: int) -> np.ndarray:
        """(k,) int64, the elements of zone ``z`` in mesh order."""
        return np.flatnonzero(self.patch_zone[mesh.elem_patch] == z)

    def patches(self, z: int) -> np.ndarray:
        """(m,) int64, the patches of zone ``z``."""
        return np.flatnonzero(self.patch_zone == z)


def plan_zones(scene, mesh, mode: str) -> ZonePlan | None:
    """The zones of ``mode`` ("none": None, "named": the scene's [[zones]], "auto")."""
    if mode == "none":
        return None
    if mode == "named":
        return named_zones(scene, mesh)
    if mode == "auto":
        return auto_zones(mesh)
    raise ValueError(f"unknown zone mode {mode!r}")


def named_zones(scene, mesh) -> ZonePlan:
    """The scene's ``[[zones]]`` as a `ZonePlan`; surfaces in no zone make the zone "rest"."""
    surface_zone = np.full(len(scene.surfaces), -1, dtype=np.int64)
    names = []
    for z, zone in enumerate(scene.zones):
        surface_zone[list(zone.surfaces)] = z
        names.append(zone.name)
    patch_zone = surface_zone[mesh.patch_surface]
    if np.any(patch_zone < 0):
        patch_zone = np.where(patch_zone < 0, len(names), patch_zone)
        names.append("rest")
    return _compact(names, patch_zone, "named")


def auto_zones(mesh, *, voxel: float = VOXEL, half_width: float = OPENING_HALF_WIDTH) -> ZonePlan:
    """The rooms of ``mesh`` found from its geometry (module doc)."""
    from scipy import ndimage

    lo = mesh.vertices.min(axis=0)
    hi = mesh.vertices.max(axis=0)
    extent = hi - lo
    h = max(voxel, float(np.prod(extent + 4 * voxel) / MAX_VOXELS) ** (1.0 / 3.0))
    origin = lo - 2 * h  # two free voxels around everything: the outside is one region
    shape = tuple(int(n) for n in np.ceil((extent + 4 * h) / h).astype(np.int64) + 1)
    solid = np.zeros(shape, dtype=bool)
    tris, _ = mesh.patch_triangles()
    for pts in _triangle_samples(tris, h / 2):
        ijk = np.floor((pts - origin) / h).astype(np.int64)
        solid[ijk[:, 0], ijk[:, 1], ijk[:, 2]] = True
    free = ~solid
    depth = ndimage.distance_transform_edt(free) * h  # metres to the nearest solid voxel
    seeds, n_seeds = ndimage.label(depth > half_width)  # face-connected cores
    if n_seeds == 0:
        return ZonePlan(names=("zone-1",), patch_zone=np.zeros(mesh.n_patches, np.int64), method="auto")
    labels = _grow(seeds, free)
    patch_zone = _patch_labels(mesh, labels, origin, h) - 1
    return _compact([f"zone-{k + 1}" for k in range(n_seeds)], patch_zone, "auto", rename=True)


def _triangle_samples(tris: np.ndarray, spacing: float):
    """Points on each triangle no farther apart than ``spacing`` (barycentric lattices), in
    batches of triangles with the same lattice size: yields (k, 3) arrays, metres."""
    edges = np.stack([np.linalg.norm(tris[:, 1] - tris[:, 0], axis=1),
                      np.linalg.norm(tris[:, 2] - tris[:, 1], axis=1),
                      np.linalg.norm(tris[:, 0] - tris[:, 2], axis=1)], axis=1)
    steps = np.maximum(1, np.ceil(edges.max(axis=1) / spacing)).astype(np.int64)
    for n in np.unique(steps):
        sel = tris[steps == n]
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        keep = (i + j) <= n
        a, b = i[keep] / n, j[keep] / n
        w = np.stack([1 - a - b, a, b], axis=1)  # (m, 3) barycentric weights
        yield np.einsum("mk,tkd->tmd", w, sel).reshape(-1, 3)


def _grow(seeds: np.ndarray, free: np.ndarray) -> np.ndarray:
    """The seeds' labels spread breadth first over the free voxels (face neighbours)."""
    labels = seeds.copy()
    while True:
        open_ = free & (labels == 0)
        grown = False
        for axis in range(3):
            for step in (1, -1):
                src = np.roll(labels, step, axis=axis)
                wrapped = [slice(None)] * 3
                wrapped[axis] = 0 if step == 1 else -1
                src[tuple(wrapped)] = 0  # np.roll wraps around: nothing comes from across the box
                take = open_ & (src > 0) & (labels == 0)
                if take.any():
                    labels[take] = src[take]
                    grown = True
        if not grown:
            return labels


def _patch_labels(mesh, labels: np.ndarray, origin: np.ndarray, h: float) -> np.ndarray:
    """(np,) the label of the free voxel in front of each patch (its centroid stepped 1.5, 2.5,
    ... voxels along its normal); a patch with none there (a threshold under a glazed door's
    pane) takes the nearest labelled voxel's in front of it (within `FRONT_SEARCH`), else the
    nearest labelled voxel's."""
    from scipy import ndimage

    shape = np.array(labels.shape)
    out = np.zeros(mesh.n_patches, dtype=np.int64)
    for k in range(8):
        todo = np.flatnonzero(out == 0)
        if len(todo) == 0:
            break
        p = mesh.patch_centroid[todo] + (1.5 + k) * h * mesh.patch_normal[todo]
        ijk = np.clip(np.floor((p - origin) / h).astype(np.int64), 0, shape - 1)
        out[todo] = labels[ijk[:, 0], ijk[:, 1], ijk[:, 2]]
    todo = np.flatnonzero(out == 0)
    reach = int(np.ceil(FRONT_SEARCH / h))
    offsets = np.stack(np.meshgrid(*[np.arange(-reach, reach + 1)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    for i in todo:  # the nearest labelled voxel in front of the patch (its normal's half-space)
        c = (mesh.patch_centroid[i] - origin) / h
        ijk = np.floor(c).astype(np.int64) + offsets
        ijk = ijk[np.all((ijk >= 0) & (ijk < shape), axis=1)]
        lab = labels[ijk[:, 0], ijk[:, 1], ijk[:, 2]]
        d = (ijk + 0.5 - c) @ mesh.patch_normal[i]
        ok = (lab > 0) & (d > 0)
        if ok.any():
            dist = np.linalg.norm(ijk[ok] + 0.5 - c, axis=1)
            out[i] = lab[ok][np.argmin(dist)]
    todo = np.flatnonzero(out == 0)
    if len(todo):
        _, nearest = ndimage.distance_transform_edt(labels == 0, return_indices=True)
        ijk = np.clip(np.floor((mesh.patch_centroid[todo] - origin) / h).astype(np.int64), 0, shape - 1)
        near = nearest[:, ijk[:, 0], ijk[:, 1], ijk[:, 2]]
        out[todo] = labels[near[0], near[1], near[2]]
    return out


def _compact(names: list, patch_zone: np.ndarray, method: str, *, rename: bool = False) -> ZonePlan:
    """Zones without patches dropped, the rest numbered in order of their first patch."""
    used, first = np.unique(patch_zone, return_index=True)
    order = used[np.argsort(first)]
    remap = np.full(max(len(names), int(patch_zone.max()) + 1), -1, dtype=np.int64)
    remap[order] = np.arange(len(order))
    kept = [f"zone-{k + 1}" for k in range(len(order))] if rename else [names[z] for z in order]
    return ZonePlan(names=tuple(kept), patch_zone=remap[patch_zone], method=method)
