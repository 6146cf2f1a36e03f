"""Element-to-patch form factors behind one interface.

Backends: ``hemicube`` (moderngl item buffers; EGL then OSMesa), ``raycast`` (Embree,
cosine-weighted rays from stratified points on each element), and ``analytic`` closed forms for
tests. ``auto`` picks by the measured rule in `choose_backend`.

`compute_form_factors` returns a `FormFactors`: a CSR matrix F (elements x patches), the fraction
of each element's hemisphere that saw back faces, and which elements are hidden (inside furniture
standing on them, behind a panel touching them).

Modules: ``glcontext`` (headless GL contexts), ``shaders`` (the item-buffer GLSL),
``hemicube_geometry`` (delta form factors, face frames, frusta), ``kernels`` (numba culling and
accumulation), ``mirrors`` (Wallace's virtual mirror passes: planning, pruning, memory),
``hemicube`` (the renderer), ``raycast`` (Embree rows), ``ray_trees`` (Sillion's ray trees through
mirrors and panes), ``parallel`` (rows over processes or a dask cluster), ``progress``, ``cache``,
``analytic``."""

from __future__ import annotations

import functools
import os
import time
from dataclasses import dataclass, field

import numpy as np

from radiosity.scene import tolerances
from radiosity.scene.errors import BackendUnavailable


@dataclass
class FormFactors:
    """Element-to-patch form factors.

    matrix : scipy.sparse.csr_matrix (ne, np) float32, F[e, p] (dimensionless)
    back_fraction : (ne,) float64, fraction of the hemisphere seeing the back of a patch
    hidden : (ne,) bool, elements whose hemisphere is mostly back faces (enclosed)
    backend : "hemicube" | "raycast"; renderer : GL renderer or ray engine description
    stats : counters and timings (seconds) of the computation
    """

    matrix: object
    back_fraction: np.ndarray
    hidden: np.ndarray
    backend: str
    renderer: str
    stats: dict = field(default_factory=dict)


def backs_inside_solids(mesh, elements: np.ndarray) -> np.ndarray:
    """(len(elements),) bool: whether a ray from each element's centroid backwards (against its
    normal) meets a back face first, i.e. the element's back lies inside a solid (the bottom of
    a box standing on the floor looks out of the room, and behind it is the box). A floor under
    the open sky has nothing behind it."""
    from raytrace.intersect import Intersector

    if len(elements) == 0:
        return np.zeros(0, dtype=bool)
    engine = Intersector(mesh.patch_triangles()[0])
    n = mesh.elem_normal[elements]
    offset = tolerances.SURFACE_OFFSET * mesh.diagonal
    hits = engine.intersect(mesh.elem_centroid[elements] - offset * n, -n)
    return hits.hit & hits.backface


def classify_hidden(matrix, back, mesh=None):
    """Hidden elements, and the matrix with their rows zeroed.

    An element seeing mostly back faces lies under or inside a solid (the floor under a
    cabinet), one that sees nothing at all and has a solid behind it looks out of the scene
    through a touching surface (the cabinet's bottom): both are hidden. (Without ``mesh``, every
    element that sees nothing is taken to be the second kind.) A few back faces seen from a visible element are the
    black back of a one-sided surface and absorb what reaches them, unless they are so few that
    they are a crack in a closed solid (below tolerances.CRACK_BACKFACE_FRACTION), which the row
    is renormalized over. (The mesher cuts floors along the footprints of axis-aligned furniture,
    so elements half under a solid are rare.)
    """
    rows = np.asarray(matrix.sum(axis=1)).ravel()
    hidden, scale = hidden_and_row_scale(rows, back, mesh)
    # scale the rows in place: F can be gigabytes
    matrix = matrix.tocsr()
    matrix.data *= np.repeat(scale.astype(np.float32), np.diff(matrix.indptr))
    matrix.eliminate_zeros()
    return hidden, matrix


def hidden_and_row_scale(rows, back, mesh=None):
    """(hidden (ne,) bool, scale (ne,) float64) from each element's row sum (the fraction of its
    hemisphere landing on patches' fronts) and back-face fraction, by the rules of
    `classify_hidden`: the hidden get scale 0, a crack's row 1 / (1 - back), the others 1. The
    matrix path scales its rows by it; the hierarchy its leaves' closure."""
    rows = np.asarray(rows, dtype=np.float64)
    back = np.asarray(back, dtype=np.float64)
    empty = rows < tolerances.HIDDEN_EMPTY_ROW
    hidden = back >= tolerances.HIDDEN_BACKFACE_FRACTION
    if mesh is not None:
        # an empty row under the open sky (a floor with nothing around it) still takes direct
        # light: only an element whose back lies inside a solid is hidden for seeing nothing
        look = np.flatnonzero(empty & ~hidden)
        empty = np.zeros_like(empty)
        empty[look] = backs_inside_solids(mesh, look)
    hidden = hidden | empty
    # a pixel or two of back faces is a crack where two faces of a solid meet with different
    # subdivisions (a T-junction): the solid is closed, so spread that bit over the row
    crack = back < tolerances.CRACK_BACKFACE_FRACTION
    scale = np.where(hidden, 0.0, np.where(crack, 1.0 / np.maximum(1.0 - back, 0.5), 1.0))
    return hidden, scale


def default_workers() -> int:
    return max(1, min(os.cpu_count() or 1, 8))


def choose_backend(renderer: str | None) -> str:
    """``auto``: the hemicube on a real GPU; ray casting on a software rasterizer (llvmpipe,
    softpipe, swrast), where Embree reached the same error in less time (README, benchmarks/
    backends.py); raycast when no GL context could be made at all."""
    if renderer is None:
        return "raycast"
    software = ("llvmpipe", "softpipe", "swrast", "software")
    return "raycast" if any(s in renderer.lower() for s in software) else "hemicube"


@functools.lru_cache(maxsize=1)
def probe_renderer() -> tuple[str | None, str | None]:
    """(GL renderer string, context kind) of the first context in the chain, or (None, None).
    Probed once per process (making a context is slow, and it changes the current one)."""
    from radiosity.formfactors.glcontext import create_context, renderer_name

    try:
        ctx, kind = create_context()
    except BackendUnavailable:
        return None, None
    try:
        return renderer_name(ctx), kind
    finally:
        ctx.release()


#: what to install for the hemicube's OpenGL context (Debian/Ubuntu package names)
GL_INSTALL_HINT = ("install Mesa's EGL (apt-get install libegl1 libgl1-mesa-dri) or OSMesa "
                   "(apt-get install libosmesa6), or use --backend raycast")


def compute_form_factors(mesh, settings, *, backend: str | None = None, workers: int | None = None,
                         progress: bool = False, gl: str | None = None, client=None,
                         specular=None, elements=None) -> FormFactors:
    """Form factors of every element of ``mesh`` to every patch.

    elements : (k,) int64 or None: the rows of these elements only (a zone's,
        `radiosity.transport.zones`), against every patch of ``mesh``; the ray-cast rows are
        seeded by the elements' own indices, so they are the whole scene's rows (but in the seed
        blocks, `raycast.SEED_BLOCK` elements, that the subset cuts).

    backend : "auto" | "hemicube" | "raycast" (default: settings.backend)
    workers : processes (default: the cores); gl : force a GL context kind ("egl", "osmesa")
    client : a dask.distributed Client: the rows (hemicube and ray-cast alike) are split over the
        cluster's workers; stats["rows_ran_on"] names the scheduler and its workers
    specular : radiosity.scene.materials.SpecularPatches or None; with mirrors or panes the rows are
        extended form factors: in the hemicube, Wallace's virtual mirror passes for planar
        mirrors, and, for the rows that see a pane (directly or through mirrors), the paths by
        way of a pane from Sillion's ray trees, which carry Fresnel's law through it; in raycast,
        ray trees for every row. stats["specular"] counts the rows of each kind.
    Raises InputError (exit 2) when the hemicube is asked for and no OpenGL context can be made.
    """
    if specular is not None and not specular.any:
        specular = None
    from scipy.sparse import csr_matrix

    from radiosity.scene.errors import InputError

    backend = backend or settings.backend
    start = time.perf_counter()
    whole = mesh
    if elements is not None:
        elements = np.asarray(elements, dtype=np.int64)
        mesh = element_subset(whole, elements)
    renderer = None
    if backend in ("auto", "hemicube"):
        renderer, kind = probe_renderer() if gl is None else (None, gl)
        if backend == "auto":
            backend = choose_backend(renderer)
        elif renderer is None and gl is None:
            from radiosity.formfactors.glcontext import create_context

            try:  # the probe is cached: say why this time
                create_context()[0].release()
                why = "no OpenGL context could be made"
            except BackendUnavailable as exc:
                why = str(exc)
            raise InputError(None, "backend",
                             f"the hemicube needs an OpenGL context ({why}): {GL_INSTALL_HINT}")
    workers = workers or default_workers()
    spec_info = None
    if backend == "hemicube" and specular is not None:
        from radiosity.formfactors.mirrors import MAX_PLANAR_MIRRORS, planar_mirrors

        if planar_mirrors(mesh, specular) is None:
            # a curved mirror is many facets: the hemicube renders a few planar mirrors only
            backend = "raycast"
            spec_info = {"method": "ray_trees", "reason": f"more than {MAX_PLANAR_MIRRORS} mirror planes"}
    if backend == "hemicube":
        from radiosity.formfactors.parallel import hemicube_rows

        indptr, indices, values, back, stats = hemicube_rows(
            mesh, settings.hemicube, workers=workers, progress=progress, gl=gl, client=client,
            specular=specular, depth=settings.specular_depth, threshold=settings.specular_threshold)
        renderer = stats.pop("renderer")
        pane_weight = stats.pop("per_row", {}).get("pane", np.zeros(mesh.n_elements))
        matrix = csr_matrix((values, indices, indptr), shape=(mesh.n_elements, mesh.n_patches))
        if specular is not None:
            seen = np.flatnonzero(pane_weight > 0)
            spec_info = {"method": "wallace" if len(seen) == 0 else "wallace+ray_trees",
                         "rows": {"wallace": int(mesh.n_elements),
                                  "pane_paths_by_ray_trees": int(len(seen))}}
            if len(seen):
                matrix, ray_stats = _add_pane_paths(mesh, settings, matrix, seen, specular,
                                                    workers, client)
                spec_info["ray_trees"] = ray_stats
    elif backend == "raycast":
        from radiosity.formfactors.raycast import raycast_rows

        indptr, indices, values, back, stats = raycast_rows(
            whole, settings.rays, workers=workers, progress=progress, specular=specular,
            max_depth=settings.specular_depth, min_weight=settings.specular_threshold,
            client=client, elements=elements)
        renderer = stats.pop("renderer")
        stats.pop("per_row", None)
        matrix = csr_matrix((values, indices, indptr), shape=(mesh.n_elements, mesh.n_patches))
        if specular is not None:
            spec_info = spec_info or {"method": "ray_trees"}
            spec_info["rows"] = {"ray_trees": int(mesh.n_elements)}
    else:
        raise ValueError(f"unknown form-factor backend {backend!r}")
    if spec_info is not None:
        stats["specular"] = spec_info
    hidden, matrix = classify_hidden(matrix, back, mesh)
    stats["seconds"] = time.perf_counter() - start
    ran_on = stats.get("rows_ran_on", {})
    stats["workers"] = len(ran_on["workers"]) if ran_on.get("where") == "dask" else workers
    return FormFactors(matrix=matrix, back_fraction=back, hidden=hidden, backend=backend,
                       renderer=renderer, stats=stats)


def element_subset(mesh, elems: np.ndarray):
    """The mesh with only the elements ``elems`` (k,) int64 (same patches)."""
    from dataclasses import replace

    return replace(mesh, elem_corners=mesh.elem_corners[elems], elem_area=mesh.elem_area[elems],
                   elem_centroid=mesh.elem_centroid[elems], elem_normal=mesh.elem_normal[elems],
                   elem_patch=mesh.elem_patch[elems])


def _add_pane_paths(mesh, settings, matrix, rows, specular, workers, client):
    """Add to the hemicube rows ``rows`` (those that saw a pane) what reaches the patches by way
    of a pane, from Sillion's ray trees, which follow Fresnel's law through it (the hemicube
    dropped what its pixels saw of a pane).

    The pane paths are the ray trees' rows with the panes as panes less the same rays' rows with
    the panes as black walls: the two runs trace the same rays (same seeds), so every path that
    meets no pane is deposited in both, in the same order, and cancels exactly; what is left is
    the paths through a pane (reflected or transmitted, after mirrors or before them).
    Returns (matrix, stats)."""
    from dataclasses import replace

    from scipy.sparse import csr_matrix, diags

    from radiosity.formfactors.raycast import raycast_rows
    from radiosity.scene.materials import DIFFUSE, PANE

    sub = element_subset(mesh, rows)
    black = replace(specular, kind=np.where(specular.kind == PANE, DIFFUSE, specular.kind))
    runs = []
    for spec in (specular, black):
        ip, ind, val, _, st = raycast_rows(sub, settings.rays, workers=workers, specular=spec,
                                           max_depth=settings.specular_depth,
                                           min_weight=settings.specular_threshold, client=client)
        runs.append((csr_matrix((val.astype(np.float64), ind, ip), shape=(len(rows), mesh.n_patches)), st))
    through = (runs[0][0] - runs[1][0]).tocsr()
    not_pane = (specular.kind != PANE).astype(np.float64)
    through = (through @ diags(not_pane)).tocsr()
    # float32 sums of the same deposits with and without pane branches: 1e-7 of an entry at most
    through.data[np.abs(through.data) < 1e-6 / settings.rays] = 0.0
    through.eliminate_zeros()
    lift = csr_matrix((np.ones(len(rows)), (rows, np.arange(len(rows)))),
                      shape=(mesh.n_elements, len(rows)))
    merged = (matrix.astype(np.float64) + lift @ through).astype(np.float32).tocsr()
    return merged, {"rays": 2 * runs[0][1].get("rays", 0),
                    "trace_seconds": runs[0][1].get("trace_seconds", 0.0) + runs[1][1].get("trace_seconds", 0.0),
                    "renderer": runs[0][1].get("renderer", "")}
