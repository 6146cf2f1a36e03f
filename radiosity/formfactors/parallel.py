"""Form-factor rows split across processes or a dask cluster, each worker with its own GL
context or ray engine.

Rows are independent, so elements are cut into chunks and handed out; each worker builds its row
computer once (a `HemicubeWorker` or a radiosity.formfactors.raycast.RaycastWorker: any object
with ``rows(*chunk)`` and ``release()``) and returns CSR pieces. Small jobs run in the calling
process, where a pool's start-up (about a second per worker) would cost more than it saves.
"""

from __future__ import annotations

import concurrent.futures as cf
from contextlib import contextmanager
import multiprocessing as mp
import threading
import time

import numpy as np

from radiosity.formfactors.progress import progress_bar

#: below this many elements the rows are computed in this process
MIN_PARALLEL_ELEMENTS = 1500
#: from this many patches (at hemicube resolution 128, scaled by R^2) the hemicube draws whole
#: polygons rather than patch triangles (benchmarks/hemicube_speed.py)
ITEM_RENDERER_PATCHES = 2000
#: hemicubes per atlas at most (about 3 megapixels at R = 64)
MAX_BATCH = 256

_WORKER = {}


class HemicubeWorker:
    """A GL context and a HemicubeRenderer; ``rows(centroids (k, 3), normals (k, 3))`` returns
    (indptr, indices, values, back, stats) with the per-row pane weight in stats["per_row"]."""

    def __init__(self, triangles, tri_patch, n_patches, res, diagonal, gl, mirrors=None, depth=1,
                 items=None, panes=None, threshold=0.0, batch=None):
        from radiosity.formfactors.glcontext import create_context, renderer_name
        from radiosity.formfactors.hemicube import HemicubeRenderer

        ctx, kind = create_context(gl)
        self.renderer = HemicubeRenderer(ctx, triangles, tri_patch, n_patches, res, diagonal,
                                         mirrors=mirrors, depth=depth, items=items, panes=panes,
                                         threshold=threshold, batch=batch)
        self.name = f"{renderer_name(ctx)} via {kind}"

    def rows(self, centroids, normals):
        from radiosity.formfactors.mirrors import PassLog

        r = self.renderer
        t0, drawn, cubes = time.perf_counter(), r.triangles_drawn, r.hemicubes
        indptr, indices, values, back, pane = r.rows_for(centroids, normals, panes=True)
        stats = {"renderer": self.name, "triangles_drawn": r.triangles_drawn - drawn,
                 "hemicubes": r.hemicubes - cubes, "busy_seconds": time.perf_counter() - t0,
                 "per_row": {"pane": pane}}
        if r.specular:
            stats["passes"] = r.passes.as_stats()
            r.passes = PassLog()
        return indptr, indices, values, back, stats

    def release(self):
        self.renderer.release()
        self.renderer.ctx.release()


def _init_worker(make, args):
    _WORKER["rows"] = make(*args)


def _run_worker(*chunk):
    return _WORKER["rows"].rows(*chunk)


def _release_worker():
    w = _WORKER.pop("rows", None)
    if w is not None:
        w.release()


def hemicube_rows(mesh, resolution, *, workers=1, progress=False, gl=None, client=None,
                  specular=None, depth=1, threshold=0.0):
    """(indptr, indices, values, back, stats) of hemicube rows for every element of ``mesh``.

    client : a dask.distributed Client: the rows are split over its workers instead (each worker
    builds its own GL context once and keeps it for the chunks it is given).
    specular : SpecularPatches whose mirrors are planar (see `mirrors.planar_mirrors`): Wallace's
    virtual mirror worlds up to ``depth`` reflections, chains below ``threshold`` dropped; rows
    that see a pane are flagged in stats["per_row"]["pane"] (weight > 0) for the ray trees.
    Raises InputError when even one hemicube a batch would not fit in memory.
    """
    from radiosity.scene.errors import InputError
    from radiosity.formfactors import mirrors as mir
    from radiosity.mesh.items import item_geometry
    from radiosity.scene.materials import PANE
    from raytrace import memory

    # whole polygons, each fragment finding its patch (~100 triangles for a 5k-patch office),
    # where that beats drawing two triangles a patch: its cost is per pixel, the other's per
    # triangle (office at R = 128: 2.2 against 3.3 ms a hemicube at 5071 patches, 2.0 against
    # 1.7 ms at 1020; the crossover near 2000 patches, moving with R^2)
    use_items = bool(mesh.items) and mesh.n_patches > ITEM_RENDERER_PATCHES * (resolution / 128) ** 2
    items = item_geometry(mesh) if use_items else None
    triangles, tri_patch = (items.triangles, None) if items is not None else mesh.patch_triangles()
    mirrors = mir.planar_mirrors(mesh, specular) if specular is not None else None
    panes = (specular.kind == PANE) if specular is not None and np.any(specular.kind == PANE) else None
    n_mirrors = len(mirrors[1]) if mirrors is not None else 0
    special = mirrors is not None or panes is not None
    # memory before any allocation: reduce the batch until the workers fit, else refuse
    batch = max(1, min(MAX_BATCH, 3_000_000 // (3 * resolution * resolution)))
    budget = mir.MEMORY_SHARE * memory.available_memory() / max(1, workers if client is None else 1)

    def need(b):
        return mir.memory_estimate(b * 3 * resolution * resolution, b, mesh.n_patches, special)

    while batch > 1 and need(batch) > budget:
        batch //= 2
    if need(batch) > budget:
        raise InputError(None, "hemicube", f"one hemicube of {resolution} px over {mesh.n_patches} "
                         f"patches needs {need(1) / 1e6:.1f} MB per worker and "
                         f"{budget / 1e6:.1f} MB is available: lower [solve] hemicube, raise "
                         f"max_patch_area, or use --backend raycast")
    args = (triangles, tri_patch, mesh.n_patches, resolution, mesh.diagonal, gl, mirrors, depth,
            items, panes, threshold, batch)
    out = run_rows(HemicubeWorker, args, (mesh.elem_centroid, mesh.elem_normal),
                   workers=workers, progress=progress, label="hemicubes", client=client)
    stats = out[4]
    stats["memory"] = {"estimate_bytes": need(batch), "batch": batch, "budget_bytes": int(budget)}
    if n_mirrors:
        summary = mir.pass_summary(stats.pop("passes", []), n_mirrors, depth, threshold)
        summary["all_passes_at_once_bytes"] = int(summary["planned"] * batch * 3 * resolution ** 2 * 4)
        stats["mirror_passes"] = summary
    stats.pop("passes", None)
    return out


def _dask_rows(client, make, make_args, arrays, bar, align):
    """Row pieces of every chunk, computed on ``client``'s workers.

    The row computer's arguments go to the workers once, as one scattered object under a key of
    its own (``hash=False``): scattered with their content hashed, equal arguments of two calls
    (the adaptive rounds' ``n_rays``, seed, ``None``...) shared one key, and the first call's
    release of it, reaching the scheduler after the next call's scatter, took the next call's
    inputs away ("lost dependencies"). This call holds its future until every result is in and
    then only lets go of it (a release, never a cancel: that would be forced on the key)."""
    import uuid

    from dask.distributed import as_completed

    n = len(arrays[0])
    n_workers = max(1, len(client.scheduler_info().get("workers", {})))
    chunk = max(64, min(1024, n // (4 * n_workers) or 64))
    chunk = max(align, chunk // align * align)
    starts = list(range(0, n, chunk))
    token = uuid.uuid4().hex
    [shared] = client.scatter([make_args], broadcast=True, hash=False)
    futures = {}
    try:
        futures = {client.submit(_dask_task, token, make, shared, *[a[s:s + chunk] for a in arrays],
                                 pure=False): i for i, s in enumerate(starts)}
        results = [None] * len(starts)
        for fut in as_completed(futures):
            results[futures[fut]] = fut.result()
            if bar:
                bar.update(len(results[futures[fut]][3]))
    except BaseException:
        client.cancel(list(futures))  # this call's own tasks (pure=False: keys of their own)
        raise
    finally:
        for fut in futures:
            fut.release()
        shared.release()
    return results


#: one row computer per process serves the dask tasks of that process's worker threads in turn
_DASK_LOCK = threading.Lock()


def _dask_task(token, make, make_args, *chunk):
    with _DASK_LOCK:
        if _WORKER.get("token") != token:
            _release_worker()
            _WORKER.clear()
            _init_worker(make, make_args)
            _WORKER["token"] = token
        return _run_worker(*chunk)


def where_rows_ran(client, workers: int) -> dict:
    """summary.json's record of where the rows ran: the dask scheduler's address and its
    workers' addresses, or this machine's process count."""
    if client is None:
        return {"where": "local", "processes": int(workers)}
    return {"where": "dask", "scheduler": str(client.scheduler.address),
            "workers": sorted(client.scheduler_info().get("workers", {}))}


def run_rows(make, make_args, arrays, *, workers, progress, label, client=None, align=64):
    """Rows of ``make(*make_args).rows(*chunk)`` over all rows, ``arrays`` a tuple of per-row
    arrays cut into chunks (multiples of ``align`` rows): in-process, in a process pool, or on a
    dask cluster (``client``). Returns (indptr, indices, values, back, stats)."""
    n = len(arrays[0])
    bar = progress_bar(n, label) if progress else None
    pieces = []
    if client is not None:
        pieces = _dask_rows(client, make, make_args, arrays, bar, align)
    elif workers <= 1 or n < MIN_PARALLEL_ELEMENTS:
        rows = make(*make_args)
        try:
            step = 512
            for s in range(0, n, step):
                pieces.append(rows.rows(*[a[s:s + step] for a in arrays]))
                if bar:
                    bar.update(len(pieces[-1][3]))
        finally:
            rows.release()
        workers = 1
    else:
        # interleave the chunks so both workers see walls, floor and furniture alike
        chunk = max(64, min(1024, n // (8 * workers)))
        chunk = max(align, chunk // align * align)
        starts = list(range(0, n, chunk))
        ctx = mp.get_context("spawn")
        with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker,
                                    initargs=(make, make_args)) as pool:
            futures = {pool.submit(_run_worker, *[a[s:s + chunk] for a in arrays]): i
                       for i, s in enumerate(starts)}
            results = [None] * len(starts)
            for fut in cf.as_completed(futures):
                results[futures[fut]] = fut.result()
                if bar:
                    bar.update(len(results[futures[fut]][3]))
        pieces = results
    if bar:
        bar.close()
    return merge_pieces(pieces, where_rows_ran(client, workers))


def merge_pieces(pieces, ran_on: dict):
    """Concatenate row pieces (indptr, indices, values, back, stats) in order."""
    indptr = [np.zeros(1, dtype=np.int64)]
    offset = 0
    for p in pieces:
        indptr.append(p[0][1:] + offset)
        offset += p[0][-1]
    stats = {"renderer": pieces[0][4]["renderer"] if pieces else "",
             "busy_seconds": float(sum(p[4]["busy_seconds"] for p in pieces)),
             "rows_ran_on": ran_on}
    for key in ("triangles_drawn", "hemicubes", "rays"):
        if pieces and key in pieces[0][4]:
            stats[key] = int(sum(p[4][key] for p in pieces))
    if pieces and "trace_seconds" in pieces[0][4]:
        stats["trace_seconds"] = float(sum(p[4]["trace_seconds"] for p in pieces))
    if pieces and "per_row" in pieces[0][4]:
        stats["per_row"] = {k: np.concatenate([p[4]["per_row"][k] for p in pieces])
                            for k in pieces[0][4]["per_row"]}
    if pieces and "passes" in pieces[0][4]:
        stats["passes"] = [p[4]["passes"] for p in pieces]
    empty_i, empty_v = np.zeros(0, np.int32), np.zeros(0, np.float32)
    return (np.concatenate(indptr), np.concatenate([empty_i] + [p[1] for p in pieces]),
            np.concatenate([empty_v] + [p[2] for p in pieces]),
            np.concatenate([np.zeros(0)] + [p[3] for p in pieces]), stats)


def local_cluster(n: int):
    """A LocalCluster of ``n`` single-threaded worker processes: one scene (or zone) per worker
    process, one thread each, numba and llvmpipe kept from running their own thread pools on top
    (the cores are already shared out by the workers). `radiosity batch`'s and the zoned solve's."""
    from dask.distributed import LocalCluster

    single = {"NUMBA_NUM_THREADS": "1", "LP_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    return LocalCluster(n_workers=max(1, int(n)), threads_per_worker=1, processes=True,
                        dashboard_address=None, env=single)


@contextmanager
def zone_client(client, workers: int):
    """The Dask client the zones run on: ``client`` (``--scheduler``); inside a Dask task (a
    scene of `radiosity batch`), that task's own cluster (a worker client: the task secedes
    while its zones run); else a LocalCluster of ``workers`` processes, closed afterwards."""
    if client is not None:
        yield client
        return
    from dask.distributed import Client, get_worker, worker_client

    try:
        get_worker()
    except ValueError:  # not in a Dask task
        with local_cluster(workers) as cluster, Client(cluster) as own:
            yield own
        return
    with worker_client() as inner:
        yield inner
