"""Many scenes in parallel on dask.distributed: `radiosity batch`.

A LocalCluster of N single-threaded worker processes by default (each makes its own GL context
and Embree scene), or an existing cluster given by its scheduler address. Each scene is analysed
into OUT/<scene name>/ as `radiosity analyze` writes it; OUT/batch.csv gets one row per scene and
grid. A scene that fails is reported in its row (status "error" and the message); the others
still finish. Workers of a remote cluster must see the scene files and OUT at the same paths
(a shared file system).
"""

from __future__ import annotations

import csv
import io
import time
from pathlib import Path

from raytrace.atomic import atomic_write

COLUMNS = ["scene", "grid", "E_avg", "E_min", "E_max", "U0", "U1", "seconds", "status", "error"]


def analyze_one(scene_path: str, out_dir: str, preset: str | None) -> list:
    """Analyse one scene; never raises: errors become a row with status "error"."""
    from radiosity.scene.errors import InputError
    from radiosity.pipeline import analyze_scene, scene_settings
    from radiosity.scene.load import load_scene

    t0 = time.perf_counter()
    try:
        scene = load_scene(scene_path)
        # one process per worker already: the form factors run in-process
        report = analyze_scene(scene, out_dir, scene_settings(scene, preset=preset), workers=1)
        seconds = time.perf_counter() - t0
        rows = [{"scene": scene_path, "grid": name, **{k: st[k] for k in ("E_avg", "E_min", "E_max", "U0", "U1")},
                 "seconds": seconds, "status": "ok", "error": ""} for name, st in report["grids"].items()]
        return rows or [{"scene": scene_path, "grid": "", "seconds": seconds, "status": "ok",
                         "error": "the scene has no [[grids]]"}]
    except InputError as exc:
        message = exc.one_line()
    except Exception as exc:  # a batch reports every failure in its row and carries on
        message = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
    return [{"scene": scene_path, "grid": "", "seconds": time.perf_counter() - t0, "status": "error",
             "error": message}]


def _out_names(scenes: list) -> list:
    """A distinct output folder name per scene: its folder name, or its file stem."""
    names, seen = [], {}
    for s in scenes:
        p = Path(s)
        base = p.parent.name if p.stem == "scene" and p.parent.name else p.stem
        n = seen.get(base, 0)
        seen[base] = n + 1
        names.append(base if n == 0 else f"{base}-{n + 1}")
    return names


def run_batch(scenes, out_dir, *, workers: int | None = None, scheduler: str | None = None,
              preset: str | None = None, progress: bool = True) -> list:
    """Analyse ``scenes`` on a Dask cluster; writes OUT/batch.csv and returns its rows."""
    from dask.distributed import Client, as_completed

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    scenes = [str(Path(s).resolve()) for s in scenes]
    folders = [str((out / name).resolve()) for name in _out_names(scenes)]
    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        import os

        from radiosity.formfactors.parallel import local_cluster

        cluster = local_cluster(workers or max(1, min(len(scenes), os.cpu_count() or 1)))
        client = Client(cluster)
    results = {}
    try:
        # keyed by position: the same scene given twice is analysed twice, into two folders
        futures = {client.submit(analyze_one, s, f, preset, pure=False): i
                   for i, (s, f) in enumerate(zip(scenes, folders))}
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(futures), desc="scenes", unit="scene")
        for fut in as_completed(futures):
            try:
                results[futures[fut]] = fut.result()
            except Exception as exc:  # a worker died: report it in the scene's row
                results[futures[fut]] = [{"scene": scenes[futures[fut]], "grid": "", "seconds": 0.0,
                                          "status": "error", "error": f"worker failed: {exc}"}]
            if bar:
                bar.update(1)
        if bar:
            bar.close()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    rows = [r for i in range(len(scenes)) for r in results[i]]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=COLUMNS, extrasaction="ignore")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: r.get(k, "") for k in COLUMNS})
    atomic_write(out / "batch.csv", lambda tmp: Path(tmp).write_text(buf.getvalue()))
    return rows
