"""What the hierarchy stores, estimated before any work; the choice of transport.

Estimate for E elements (counted from the surfaces' areas and the element limit by
`radiosity.mesh.budget.estimate`, no meshing):
    mesh        E x MESH_BYTES_PER_ELEMENT (radiosity.mesh.budget)
    nodes       E x NODE_BYTES_PER_ELEMENT: at most 2 E nodes of the tree (sample points, boxes,
                half-axis areas, ranges), the leaves' outlines, and the solve's arrays per
                element and per receiver slot (radiosity.transport.hierarchy.tree, .solve)
    links       E x LINKS_PER_ELEMENT_BOUND x LINK_BYTES x 2: receiver, source, factor and
                visibility of every link, in arrays that grow by doubling
    work        WORK_BYTES: the batches of rays (closure, visibility) and candidate links
The bound on links per element is above what the benchmarks measured (benchmarks/scale.py:
at most about 12 on the sample rooms and the office floor at any size); the solve also stops
refining at the links the budget holds (`max_links`), recorded as ``capped``.

`choose_transport` resolves ``[solve] transport = "auto"``: the matrix up to
AUTO_HIERARCHY_ELEMENTS elements (where it was faster, benchmarks/scale.py) where its form
factors fit, the hierarchy above and wherever they would not (its own guard refuses what it
cannot hold, naming its own bytes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from radiosity.scene.errors import InputError
from radiosity.mesh import budget
from radiosity.transport.hierarchy.links import LINK_BYTES

#: bytes per element of the tree, the leaves' outlines and the solve's arrays (measured peak
#: less the mesh and the links, benchmarks/scale.py, rounded up)
NODE_BYTES_PER_ELEMENT = 2400
#: links per element the estimate allows for (measured: see the module docstring)
LINKS_PER_ELEMENT_BOUND = 30
#: the batches of rays and candidates (bytes)
WORK_BYTES = 600e6


@dataclass(frozen=True)
class HierarchyEstimate:
    """Counts and bytes of the hierarchy of a mesh at (max_patch_area, max_element_area) m2."""

    elements: float
    patches: float

    @property
    def mesh_bytes(self) -> float:
        return self.elements * budget.MESH_BYTES_PER_ELEMENT

    @property
    def node_bytes(self) -> float:
        return self.elements * NODE_BYTES_PER_ELEMENT

    @property
    def link_bytes(self) -> float:
        return self.elements * LINKS_PER_ELEMENT_BOUND * LINK_BYTES * 2

    @property
    def bytes(self) -> float:
        return self.mesh_bytes + self.node_bytes + self.link_bytes + WORK_BYTES


def estimate(scene, settings) -> HierarchyEstimate:
    est = budget.estimate(budget.polygon_areas(scene), settings.max_patch_area, settings.max_element_area)
    return HierarchyEstimate(elements=est.elements, patches=est.patches)


def _gb(n: float) -> str:
    return f"{n / 1e9:.3g} GB"


def check_hierarchy_budget(scene, settings, *, memory: int | None = None) -> HierarchyEstimate:
    """Raise InputError (``solve.max_element_area``) if the hierarchy of ``settings`` would not
    fit in ``memory`` bytes (default: the available memory), naming what it would store; else
    the estimate."""
    est = estimate(scene, settings)
    avail = budget.available_memory() if memory is None else int(memory)
    allowed = budget.MEMORY_FRACTION * avail
    if est.bytes <= allowed:
        return est
    unit2 = float(getattr(scene, "unit_scale", 1.0)) ** 2
    per_element = est.bytes / max(est.elements, 1.0)
    fit = max((allowed - WORK_BYTES) / per_element, 0.0)
    scale = est.elements / fit if fit > 0 else math.inf
    advice = ("the scene does not fit at any element size" if not math.isfinite(scale) else
              f"about {fit:.3g} elements fit: max_element_area = "
              f"{settings.max_element_area * scale / unit2:.3g} in the scene's unit^2 or more")
    raise InputError(
        getattr(scene, "path", None), "solve.max_element_area",
        f"hierarchical radiosity at max_element_area = {settings.max_element_area / unit2:.3g} would make "
        f"about {est.elements:.3g} elements and need {_gb(est.bytes)}: {_gb(est.mesh_bytes)} for the mesh, "
        f"{_gb(est.node_bytes)} for the nodes and leaves, {_gb(est.link_bytes)} for up to "
        f"{LINKS_PER_ELEMENT_BOUND} links per element ({LINK_BYTES} bytes each, arrays grown by doubling) "
        f"and {_gb(WORK_BYTES)} for the ray batches; that exceeds the {_gb(allowed)} budgeted of "
        f"{_gb(avail)} available; {advice}")


def max_links(scene, settings, *, memory: int | None = None) -> int:
    """The links the memory left after the mesh and nodes holds (the refinement's cap)."""
    est = estimate(scene, settings)
    avail = budget.available_memory() if memory is None else int(memory)
    left = budget.MEMORY_FRACTION * avail - est.mesh_bytes - est.node_bytes - WORK_BYTES
    return int(max(left, 0) / (2 * LINK_BYTES))


def max_links_for(n_elements: int, *, memory: int | None = None) -> int:
    """`max_links` from a mesh's element count (the solve's cap, where the scene is not at hand)."""
    avail = budget.available_memory() if memory is None else int(memory)
    left = budget.MEMORY_FRACTION * avail - n_elements * (budget.MESH_BYTES_PER_ELEMENT + NODE_BYTES_PER_ELEMENT) \
        - WORK_BYTES
    return int(max(left, 0) / (2 * LINK_BYTES))


def choose_and_check(scene, settings, *, backend: str, mirrors: bool = False, panes: bool = False,
                     memory: int | None = None):
    """The settings with ``transport`` chosen (`choose_transport`: "matrix" or "hierarchical")
    once the chosen method's memory guard has let the scene through: the hierarchy's
    (`check_hierarchy_budget`) or the matrix's (`radiosity.mesh.budget.check_budget`, for the
    ``backend`` the run will use). Raises InputError naming the bytes of the method it would use."""
    from dataclasses import replace

    transport = choose_transport(scene, settings, memory=memory, backend=backend, mirrors=mirrors, panes=panes)
    if transport == "hierarchical":
        check_hierarchy_budget(scene, settings, memory=memory)
    else:
        budget.check_budget(scene, settings, memory=memory, backend=backend, mirrors=mirrors, panes=panes)
    return replace(settings, transport=transport)


def choose_transport(scene, settings, *, memory: int | None = None, backend: str | None = None,
                     mirrors: bool = False, panes: bool = False) -> str:
    """"matrix" or "hierarchical" for settings.transport (see the module docstring): ``auto``
    takes the matrix for a scene of at most AUTO_HIERARCHY_ELEMENTS estimated elements whose
    form factors fit, the hierarchy otherwise (whose own guard then refuses what it cannot hold)."""
    if settings.transport != "auto":
        return settings.transport
    from radiosity.scene.settings import AUTO_HIERARCHY_ELEMENTS

    if estimate(scene, settings).elements > AUTO_HIERARCHY_ELEMENTS:
        return "hierarchical"
    try:
        budget.check_budget(scene, settings, memory=memory, backend=backend, mirrors=mirrors, panes=panes)
    except InputError:
        return "hierarchical"
    return "matrix"


@dataclass(frozen=True)
class ZoneBudget:
    """The zoned solve's transport and what each zone's worker would hold by it.

    transport : "matrix" | "hierarchical"; zone_bytes : (nz,) bytes each zone's worker would
    need (its rows, or its hierarchy and coupling); budget_bytes : what one worker is given."""

    transport: str
    zone_bytes: tuple
    budget_bytes: float


def zone_bytes(transport: str, elements: int, patches: int, n_patches: int, settings, *, backend: str,
               mirrors: bool = False, panes: bool = False) -> float:
    """Bytes a zone of ``elements`` elements and ``patches`` patches of a mesh of ``n_patches``
    would hold on its worker: by the matrix, its rows against every patch (the row bound of
    ``backend``, `radiosity.mesh.budget`); by the hierarchy, its tree and links (`HierarchyEstimate`)
    and its coupling to the other zones (at most its rows' bound)."""
    bound = budget.row_entries_bound(backend, settings, mirrors=mirrors, panes=panes)
    rows = budget.Estimate(settings.max_patch_area, settings.max_element_area, patches=float(n_patches),
                           elements=float(elements), row_entries=bound.entries, backend=backend)
    if transport == "matrix":
        return rows.bytes
    return HierarchyEstimate(elements=float(elements), patches=float(patches)).bytes + \
        budget.FF_ENTRY_BYTES * rows.entries


def choose_and_check_zones(scene, settings, sizes, n_patches: int, *, backend: str, workers: int,
                           mirrors: bool = False, panes: bool = False, memory: int | None = None) -> ZoneBudget:
    """The zoned solve's transport, sized per zone: ``sizes`` [(name, elements, patches)] of the
    zones of a mesh of ``n_patches`` patches, ``workers`` of them held at once on this machine.
    ``settings.transport`` "auto" takes the hierarchy where the largest zone has more than
    AUTO_HIERARCHY_ELEMENTS elements or its rows would not fit a worker, else the matrix; mirrors
    or panes keep the matrix (the zones' hierarchies do not carry them: `radiosity.zoning`).
    Raises InputError (``solve.zones``) naming the zone and the bytes where a zone does not fit."""
    from radiosity.scene.settings import AUTO_HIERARCHY_ELEMENTS

    avail = budget.available_memory() if memory is None else int(memory)
    share = budget.MEMORY_FRACTION * avail / max(1, min(int(workers), len(sizes)))
    largest = max(sizes, key=lambda s: s[1])

    def need(method):
        return tuple(zone_bytes(method, e, p, n_patches, settings, backend=backend, mirrors=mirrors, panes=panes)
                     for _, e, p in sizes)

    transport = settings.transport
    if mirrors or panes:
        transport = "matrix"
    elif transport == "auto":
        transport = "hierarchical" if largest[1] > AUTO_HIERARCHY_ELEMENTS or max(need("matrix")) > share \
            else "matrix"
    zb = need(transport)
    for (name, e, p), b in zip(sizes, zb):
        if b > share:
            what = ("its rows against every patch" if transport == "matrix" else
                    "its tree, up to {LINKS_PER_ELEMENT_BOUND} links per element and the ray batches")
            raise InputError(getattr(scene, "path", None), "solve.zones",
                             f"zone {name!r} ({e} elements, {p} patches) by the {transport} transport would need "
                             f"{_gb(b)} on its worker ({what.format(LINKS_PER_ELEMENT_BOUND=LINKS_PER_ELEMENT_BOUND)})"
                             f"; {_gb(share)} is budgeted a worker ({min(int(workers), len(sizes))} at once of "
                             f"{_gb(avail)} available): split it into more zones ([[zones]]) or raise max_element_area")
    return ZoneBudget(transport=transport, zone_bytes=zb, budget_bytes=share)


def check_zoned_mesh(scene, settings, *, memory: int | None = None) -> float:
    """Raise InputError (``solve.max_element_area``) where the mesh of a zoned scene, which the
    driver holds whole (its workers a copy each), would not fit: the mesh bytes once per worker
    and the driver, before any meshing; else those bytes (the zones' own transports are sized
    after meshing, `choose_and_check_zones`)."""
    est = estimate(scene, settings)
    avail = budget.available_memory() if memory is None else int(memory)
    allowed = budget.MEMORY_FRACTION * avail
    need = est.mesh_bytes * 2 + budget.WORKING_BYTES  # the driver's and one worker's copy at least
    if need <= allowed:
        return need
    unit2 = float(getattr(scene, "unit_scale", 1.0)) ** 2
    raise InputError(getattr(scene, "path", None), "solve.max_element_area",
                     f"a zoned solve at max_element_area = {settings.max_element_area / unit2:.3g} would make about "
                     f"{est.elements:.3g} elements, whose mesh the driver and each worker hold whole: "
                     f"{_gb(need)} for two copies and the ray batches, over the {_gb(allowed)} budgeted of "
                     f"{_gb(avail)} available; raise max_element_area")
