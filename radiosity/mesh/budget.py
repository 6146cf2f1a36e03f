"""Refuse a mesh that cannot be built or whose form factors cannot be held, before any work.

`check_budget(scene, settings, backend=...)` estimates, from the surfaces' areas and the patch
and element area limits alone (no meshing), how many patches and elements the mesher would make,
and the memory the mesh and the form factors *of the backend that will compute them* would need;
where that exceeds the memory this machine has available it raises
`radiosity.scene.errors.InputError` (exit code 2) naming the counts, the bytes, the backend's bound on
its rows and the largest ``max_patch_area`` that would fit.

Counts (per polygon of area A, patch limit a, element limit e <= a):
    patches  P_A = ceil(A / a)           elements E_A = P_A * ceil((A / P_A) / e)
the counts of a uniform grid; the mesher's own counts are these or a few more (aspect limits,
imprinted footprints: 15-19 % more elements on the open-plan floor below). The counts err low and
the rows' bounds high: a refusal says that the fewest elements the mesher could make, with rows
as full as the backend can make them, would not fit.

Non-zeros of an element's row of F, N (`row_entries_bound`), bounded by what the backend
computes, and never more than the patches P:
    raycast    N <= rays x D, D the deposits one primary ray makes: 1 in a diffuse scene (the
               patch it lands on); with mirrors one more per reflection (a mirror keeps 1 - s
               and passes s on) up to specular_depth; with panes a branch splits in two at each
               pane, so level d of a ray tree holds at most 2^d branches and no more than
               1 / specular_threshold (their weights sum to at most 1, each above the
               threshold): D = sum over d = 0..specular_depth of min(b^d, 1 / threshold), b = 2
               with panes, else 1
    hemicube   N <= 3 R^2 pixels (the top face R x R and four half faces), each pixel one patch,
               or 1 + specular_depth along a chain of planar mirrors; plus the ray trees' rows
               (above) for the rows that see a pane
With ``backend="auto"`` (not resolved yet) the larger of the two. Measured on an open-plan
floor at 1024 rays (benchmarks/memory_guard.py): 759 entries a row at 0.0088 m2 elements (240k
elements, 62k patches), 392 at the balanced preset; the dense E x P the check assumed before
was 80 times more.

Memory (f = E * N entries of F at most, k = min(f, P^2) entries of the patch matrix K):
    mesh           E * (MESH_BYTES_PER_ELEMENT + DIRECT_BYTES_PER_ELEMENT * luminaires)
    form factors   the peak of: the rows' gathering, 16 f (float32 value + int32 column, in
                   pieces and then concatenated); the solve, 8 f + 20 k (F held while K = P F is
                   formed in float32 and converted to float64); an adaptive round's merge, 40 f
                   (the old F, its kept rows, the new rows, their merge and its reordering; the
                   round's solve holds the old F too: 16 f + 20 k); the hemicube's pane paths,
                   40 f (F, a float64 copy, the sum, the float32 result)
    working        WORKING_BYTES (a batch of shadow rays), whatever the scene
With adaptive substructuring on, the elements are counted as up to ADAPTIVE_GROWTH times the
uniform mesh's (or ``max_elements`` where that is smaller). Measured on an open-plan floor at the
balanced preset (benchmarks/memory_guard.py: 35k elements, 392 entries a row against the bound's
1024): the arrays the run traces (tracemalloc) peak at 250 MB while the rows are gathered and at
362 MB in the solve, where the estimate (29.5k elements from the areas) plans 0.48 and 0.85 GB;
at 0.035 / 0.0088 m2 the whole process grew by 5.7 GB (peak RSS 5.9 GB) where the estimate
plans 6.6 GB.

Available memory: `raytrace.memory.available_memory` (psutil, else /proc/meminfo's
MemAvailable, capped by a cgroup v2 limit). Only MEMORY_FRACTION of it is budgeted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from radiosity.scene.errors import InputError
from raytrace.memory import MEMORY_FRACTION, available_memory

#: bytes per element of the mesh: corners, area, centroid, normal, patch, vertices (~2 per
#: element), the direct-light and solution arrays
MESH_BYTES_PER_ELEMENT = 400
#: bytes per element and luminaire: each luminaire's direct light on the elements (float64),
#: kept for the direct-light cache while the solve runs
DIRECT_BYTES_PER_ELEMENT = 8
#: working memory whatever the scene's size: the shadow rays' batch (2^21 rays of about 150
#: bytes, measured: the chunk radiosity.transport.emitting_surfaces.visible_fraction asks of
#: radiosity.transport.luminaires.shadowed_kernel), which the
#: direct light of luminaires and emitting surfaces casts while F is held; the ray-cast rows'
#: batches are smaller
WORKING_BYTES = 2 ** 21 * 160
#: bytes an entry of F takes held (float32 value + int32 column), and while the rows are
#: gathered (the pieces and their concatenation)
FF_ENTRY_BYTES = 8
FF_GATHER_BYTES = 16
#: bytes an entry of the patch matrix K = P F takes while it is formed: float32, then float64
K_ENTRY_BYTES = 8 + 12
#: bytes an entry of F takes in an adaptive round's merge (the old F, its kept rows, the new
#: rows, the merge and its reordering) and where the hemicube's pane paths are added (F, a
#: float64 copy, the sum, the float32 result)
FF_MERGE_BYTES = 40
FF_PANE_PATHS_BYTES = 40
#: the hemicube's pixels per row: the top face R x R and four half faces R x R / 2
HEMICUBE_PIXELS_PER_R2 = 3
BACKENDS = ("raycast", "hemicube")
#: adaptive substructuring is counted as growing the elements this much at most (the default
#: max_elements of radiosity.scene.settings is 4 x the uniform mesh)
ADAPTIVE_GROWTH = 4.0


@dataclass(frozen=True)
class Estimate:
    """Counts and bytes a mesh at (max_patch_area, max_element_area) m2 would need.

    row_entries : the most non-zeros an element's row of F holds (`row_entries_bound` capped at
        the patches; None: every patch, dense); row_limit : what bounds it, in words;
    merge_bytes : bytes an entry of F takes in the largest copy-and-merge the run does (an
        adaptive round, the hemicube's pane paths), 0 where it does none."""

    max_patch_area: float
    max_element_area: float
    patches: float
    elements: float
    row_entries: float | None = None
    row_limit: str = "every patch"
    backend: str = "dense"
    merge_bytes: float = 0.0
    luminaires: int = 0

    @property
    def entries(self) -> float:
        """Non-zeros of F at most."""
        n = self.patches if self.row_entries is None else min(self.row_entries, self.patches)
        return self.elements * n

    @property
    def patch_entries(self) -> float:
        """Non-zeros of the patch matrix K = P F at most: neither more than F's nor P^2."""
        return min(self.entries, self.patches * self.patches)

    @property
    def mesh_bytes(self) -> float:
        """The mesh, its per-element arrays and each luminaire's direct light on it."""
        return self.elements * (MESH_BYTES_PER_ELEMENT + DIRECT_BYTES_PER_ELEMENT * self.luminaires)

    @property
    def form_factor_bytes(self) -> float:
        """The peak: the rows' gathering, F with K being formed, or a merge (module docstring)."""
        f = self.entries
        solve = FF_ENTRY_BYTES * f + K_ENTRY_BYTES * self.patch_entries
        if self.merge_bytes:  # an adaptive round's solve still holds the old F beside the new
            solve += FF_ENTRY_BYTES * f
        return max(FF_GATHER_BYTES * f, solve, self.merge_bytes * f)

    @property
    def bytes(self) -> float:
        return self.mesh_bytes + self.form_factor_bytes + WORKING_BYTES


@dataclass(frozen=True)
class RowBound:
    """What bounds a backend's rows: ``entries`` non-zeros at most (before the cap at the
    patch count) and, in words, why (``limit``)."""

    entries: float
    limit: str


def ray_tree_deposits(depth: int, threshold: float, *, mirrors: bool, panes: bool) -> float:
    """The most row entries one primary ray makes (see the module docstring): 1 in a diffuse
    scene; with mirrors or panes sum over d = 0..depth of min(b^d, 1 / threshold), b = 2 with
    panes (a branch splits at each), else 1."""
    if not (mirrors or panes):
        return 1.0
    branch = 2.0 if panes else 1.0
    cap = 1.0 / threshold if threshold > 0 else math.inf
    return float(sum(min(branch ** d, cap) for d in range(int(depth) + 1)))


def row_entries_bound(backend: str, settings, *, mirrors: bool = False, panes: bool = False) -> RowBound:
    """The most non-zeros one element's row of F holds as ``backend`` ("raycast", "hemicube";
    "auto": the larger) computes it with ``settings`` (rays, hemicube, specular_depth,
    specular_threshold), in a scene with planar or other ``mirrors`` and ``panes``; the caller
    caps it at the patch count."""
    if backend not in BACKENDS:
        bounds = [row_entries_bound(b, settings, mirrors=mirrors, panes=panes) for b in BACKENDS]
        return max(bounds, key=lambda b: b.entries)
    deposits = ray_tree_deposits(settings.specular_depth, settings.specular_threshold,
                                 mirrors=mirrors, panes=panes)
    trees = f" x {deposits:.3g} ray-tree deposits" if deposits > 1 else ""
    if backend == "raycast":
        return RowBound(settings.rays * deposits, f"raycast rows: {settings.rays} rays{trees}")
    pixels = HEMICUBE_PIXELS_PER_R2 * settings.hemicube ** 2
    chain = 1 + int(settings.specular_depth) if mirrors else 1
    entries, limit = pixels * chain, f"hemicube rows: 3 x {settings.hemicube}^2 pixels"
    if chain > 1:
        limit += f" x {chain} along mirror chains"
    if panes:  # the rows that see a pane get the ray trees' paths through it
        entries += settings.rays * ray_tree_deposits(settings.specular_depth, settings.specular_threshold,
                                                     mirrors=mirrors, panes=True)
        limit += f" + {settings.rays} rays' ray trees through panes"
    return RowBound(float(entries), limit)


def polygon_areas(scene) -> np.ndarray:
    """(n,) float64 m2, the area of every polygon of every surface."""
    from radiosity.scene.geometry import polygon_normal_area

    return np.array([polygon_normal_area(p)[1] for s in scene.surfaces for p in s.polygons], dtype=float)


def estimate(areas: np.ndarray, max_patch_area: float, max_element_area: float) -> Estimate:
    """Patch and element counts of uniform grids on polygons of ``areas`` (n,) m2 (floats, so
    absurd limits do not overflow)."""
    a = float(max_patch_area)
    e = min(float(max_element_area), a)
    areas = np.asarray(areas, dtype=float)
    patches = np.maximum(1.0, np.ceil(areas / a - 1e-9))
    per_patch = np.maximum(1.0, np.ceil(areas / patches / e - 1e-9))
    return Estimate(a, e, float(patches.sum()), float((patches * per_patch).sum()))


def largest_fitting_patch_area(fits, most: float) -> float:
    """The largest scale s >= 1 of the patch (and element) limits with ``fits(s)``, to 1 %
    (bisection on log s, ``fits`` monotone), searched up to max(2, 2 ``most``); inf if even
    that does not fit."""
    lo, hi = 1.0, max(2.0, 2.0 * most)
    if not fits(hi):
        return math.inf
    for _ in range(200):
        if hi / lo < 1.01:
            break
        mid = math.sqrt(lo * hi)
        if fits(mid):
            hi = mid
        else:
            lo = mid
    return hi


def _gb(n: float) -> str:
    return f"{n / 1e9:.3g} GB"


def _with_rows(est: Estimate, bound: RowBound, merge_bytes: float, backend: str) -> Estimate:
    n = min(bound.entries, est.patches)
    limit = bound.limit if bound.entries < est.patches else f"{bound.limit}, capped at every patch"
    return replace(est, row_entries=n, row_limit=limit, backend=backend, merge_bytes=merge_bytes)


def check_budget(scene, settings, *, memory: int | None = None, backend: str | None = None,
                 mirrors: bool = False, panes: bool = False) -> Estimate:
    """Raise InputError (``solve.max_patch_area``) if the mesh of ``settings`` and the form
    factors ``backend`` ("raycast" | "hemicube"; "auto" or None: the larger bound of the two)
    would compute for it would not fit in ``memory`` bytes (default: `available_memory`, times
    MEMORY_FRACTION); else the Estimate. ``mirrors``, ``panes``: whether the scene has mirror or
    pane materials (their ray trees and mirror chains widen the rows). Takes milliseconds for
    any setting: it counts, it does not mesh."""
    backend = backend or getattr(settings, "backend", "auto")
    bound = row_entries_bound(backend, settings, mirrors=mirrors, panes=panes)
    adaptive = getattr(settings, "subdivision_threshold", 0) > 0
    merge = max(FF_MERGE_BYTES if adaptive else 0.0,
                FF_PANE_PATHS_BYTES if panes and backend != "raycast" else 0.0)
    areas = polygon_areas(scene)

    def at(max_patch_area, max_element_area):
        est = replace(_with_rows(estimate(areas, max_patch_area, max_element_area), bound, merge, backend),
                      luminaires=len(getattr(scene, "luminaires", ()) or ()))
        if adaptive:
            # adaptive refinement adds elements later: up to ADAPTIVE_GROWTH times the uniform
            # mesh (the default element budget), or max_elements where that is smaller
            grown = ADAPTIVE_GROWTH * est.elements
            cap = getattr(settings, "max_elements", 0)
            if cap > 0:
                grown = min(grown, float(cap))
            est = replace(est, elements=max(est.elements, grown))
        return est

    est = at(settings.max_patch_area, settings.max_element_area)
    avail = available_memory() if memory is None else int(memory)
    budget = MEMORY_FRACTION * avail
    if est.bytes <= budget:
        return est
    unit2 = float(getattr(scene, "unit_scale", 1.0)) ** 2
    fit = largest_fitting_patch_area(
        lambda s: at(s * settings.max_patch_area, s * settings.max_element_area).bytes <= budget,
        float(np.sum(areas)) / settings.max_patch_area) * settings.max_patch_area
    if math.isinf(fit):
        advice = "the scene does not fit at any patch size"
    else:
        advice = (f"the largest max_patch_area that fits is {fit / unit2:.3g} in the scene's unit^2 "
                  f"({fit:.3g} m2, max_element_area scaled alike)")
    if backend == "hemicube" and settings.rays < HEMICUBE_PIXELS_PER_R2 * settings.hemicube ** 2:
        ray = replace(est, row_entries=min(row_entries_bound("raycast", settings, mirrors=mirrors,
                                                               panes=panes).entries, est.patches),
                      merge_bytes=FF_MERGE_BYTES if adaptive else 0.0)
        if ray.bytes <= budget:
            advice += f", or --backend raycast, whose rows would need {_gb(ray.form_factor_bytes)}"
    what = "the mesh alone exceeds" if est.mesh_bytes > budget else "together they exceed"
    raise InputError(
        getattr(scene, "path", None), "solve.max_patch_area",
        f"max_patch_area = {settings.max_patch_area / unit2:.3g} (max_element_area = "
        f"{settings.max_element_area / unit2:.3g}) would make about {est.elements:.3g} elements and "
        f"{est.patches:.3g} patches, needing {_gb(est.mesh_bytes)} for the mesh and "
        f"{_gb(est.form_factor_bytes)} for the form factors at their peak ({est.row_limit}; up to "
        f"{est.row_entries:.3g} entries a row); "
        f"{what} the {_gb(budget)} budgeted of {_gb(avail)} available; {advice}")
