"""Adaptive substructuring as a solve in progress: mark the elements whose illuminance changes
too fast, split them (`radiosity.mesh.refine`), compute the new elements' form-factor rows and
direct light, re-solve; round after round until nothing is marked.

`Refinement` holds the state one round hands to the next (mesh, form factors, direct light, the
solution); the stages it needs (form factors of new elements, their first shot, the solve) come
in as a `RefinementPasses` (`radiosity.transport.first_shot.RoundPasses`), so that this module
knows nothing of caches or backends.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable, Protocol

import numpy as np

from radiosity.formfactors import FormFactors
from radiosity.mesh.build import Mesh
from radiosity.mesh.refine import hanging_vertices, mark_for_split, refine_mesh
from raytrace.optics.colour import LUMINOUS


class RefinementPasses(Protocol):
    """What a refinement round asks of the pipeline, for a mesh ``sub`` holding only the new
    elements (its patches are the full mesh's)."""

    def form_factors(self, sub: Mesh) -> FormFactors:
        """The new elements' rows, (n_new, np)."""

    def direct(self, sub: Mesh, hidden: np.ndarray) -> tuple:
        """The first shot (n_new, 3) lux on the new elements (what the solve reflects) and its
        daylight part (n_new, 3) lux, or None without daylight."""

    def emitter_direct(self, sub: Mesh, hidden: np.ndarray) -> np.ndarray:
        """The emitting surfaces' direct irradiance (n_new, 3) lux by shadow rays."""

    def solve(self, mesh: Mesh, ff: FormFactors, direct: np.ndarray,
              emit_direct: np.ndarray | None) -> tuple:
        """(H (ne, 3) lux, B (ne, 3) lm/m2, the solver's record) on the whole mesh
        (`radiosity.transport.system.solve`)."""


@dataclass
class Refinement:
    """A solve being refined.

    mesh, ff : the current mesh and its element-to-patch form factors
    direct : (ne, 3) float64 lux, the first shot the solve reflects
    emit_direct : (ne, 3) float64 lux, the emitters' direct irradiance by shadow rays, or None
        where the form factors carry the emitters' light
    daylight : (ne, 3) float64 lux, the daylight's part of ``direct``, or None
    record, H, B : the last solve's record (`radiosity.transport.system.solve`), its irradiance
        (ne, 3) lux and radiosity (ne, 3) lm/m2
    depth : (ne,) int64, how often each element's ancestors were split
    midpoints : edge (lo, hi) -> vertex index of its midpoint, shared by the two sides
    rounds : one record per round (elements split, elements after, solver sweeps)
    hanging : (h, 3) int64, the hanging vertices once `run` is done
        (see `radiosity.mesh.refine.hanging_vertices`)
    """

    mesh: Mesh
    ff: FormFactors
    direct: np.ndarray
    emit_direct: np.ndarray | None
    record: dict
    H: np.ndarray
    B: np.ndarray
    daylight: np.ndarray | None = None
    depth: np.ndarray = None
    midpoints: dict = field(default_factory=dict)
    rounds: list = field(default_factory=list)
    elements_before: int = 0
    hanging: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), dtype=np.int64))

    def __post_init__(self):
        if self.depth is None:
            self.depth = np.zeros(self.mesh.n_elements, dtype=np.int64)
        self.elements_before = self.elements_before or self.mesh.n_elements

    @property
    def changed(self) -> bool:
        """Whether the rounds split any element (the mesh is not the one they started from)."""
        return self.mesh.n_elements != self.elements_before

    def marked(self, settings) -> np.ndarray:
        """(ne,) bool, the elements to split. On the light arriving (illuminance), not the
        luminance: a shadow on a dark red wall is as deep in lux as one on a white wall, and a
        lux grid shows it as such."""
        E = self.H @ LUMINOUS
        w = self.mesh.elem_area * ~self.ff.hidden
        scale = float((w * E).sum() / max(w.sum(), 1e-300))
        return mark_for_split(self.mesh, E, self.ff.hidden, self.depth, scale=scale,
                              threshold=settings.subdivision_threshold,
                              min_area=settings.min_element_area,
                              max_depth=settings.max_subdivision_depth,
                              budget=settings.max_elements - self.mesh.n_elements,
                              midpoints=self.midpoints)

    def split(self, split: np.ndarray, passes: RefinementPasses) -> None:
        """One round: split the ``split`` (ne,) elements, compute the new elements' rows and
        direct light, keep the others', and re-solve."""
        from scipy.sparse import vstack

        new_mesh, parent = refine_mesh(self.mesh, split, self.midpoints)
        new = parent >= 0
        # refine_mesh keeps the old order (children in their parent's place), so the kept
        # elements appear in the new mesh in increasing old index
        kept = np.nonzero(~split)[0]
        sub = replace(new_mesh, elem_corners=new_mesh.elem_corners[new], elem_area=new_mesh.elem_area[new],
                      elem_centroid=new_mesh.elem_centroid[new], elem_normal=new_mesh.elem_normal[new],
                      elem_patch=new_mesh.elem_patch[new])
        ff_new = passes.form_factors(sub)
        # rows in the new element order: kept rows from before, new ones just computed
        order = np.empty(new_mesh.n_elements, dtype=np.int64)
        order[~new] = np.arange(len(kept))
        order[new] = len(kept) + np.arange(int(new.sum()))

        def merged(old, fresh):
            return np.concatenate([old[kept], fresh])[order]

        ff = self.ff
        self.ff = FormFactors(matrix=vstack([ff.matrix[kept], ff_new.matrix]).tocsr()[order],
                              back_fraction=merged(ff.back_fraction, ff_new.back_fraction),
                              hidden=merged(ff.hidden, ff_new.hidden), backend=ff.backend,
                              renderer=ff.renderer, stats=ff.stats)
        direct, daylight = passes.direct(sub, ff_new.hidden)
        self.direct = merged(self.direct, direct)
        if self.daylight is not None:
            self.daylight = merged(self.daylight, daylight)
        if self.emit_direct is not None:
            self.emit_direct = merged(self.emit_direct, passes.emitter_direct(sub, ff_new.hidden))
        depth = np.empty(new_mesh.n_elements, dtype=np.int64)
        depth[~new] = self.depth[kept]
        depth[new] = self.depth[parent[new]] + 1
        self.depth = depth
        self.mesh = new_mesh
        self.H, self.B, self.record = passes.solve(self.mesh, self.ff, self.direct, self.emit_direct)
        self.rounds.append({"split": int(split.sum()), "elements": self.mesh.n_elements,
                            "sweeps": self.record["iterations"],
                            "rows_ran_on": ff_new.stats.get("rows_ran_on")})

    def run(self, settings, passes: RefinementPasses, say: Callable[[str], None] = lambda msg: None) -> dict:
        """Rounds until no element is marked; returns the summary's "adaptive" record."""
        while True:
            split = self.marked(settings)
            if not split.any():
                break
            self.split(split, passes)
            say(f"adaptive: split {int(split.sum())} elements -> {self.mesh.n_elements}")
        self.hanging = hanging_vertices(self.mesh.elem_corners, self.midpoints)
        return {"rounds": self.rounds, "elements_before": self.elements_before,
                "elements_after": self.mesh.n_elements, "hanging_vertices": int(len(self.hanging))}
