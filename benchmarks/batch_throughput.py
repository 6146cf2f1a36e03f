"""Batch throughput: scenes per minute through `radiosity.batch.run_batch` on a LocalCluster with
1 and 2 workers.

Scenes (written to a temporary folder, each distinct so that no scene reads another's form
factors from the cache):
- copies of the office (sample_rooms/office, with furniture.obj and downlight.ies), each with its
  own ``[solve] max_patch_area`` a little above the draft preset's 0.795 m2 (0.80, 0.81, ...): the
  same draft-size work, a different mesh and so a different cache key;
- small synthetic rooms: boxes of different sizes with a desk-sized block, one emitting ceiling
  panel, two or four IES downlights (the office's downlight.ies) and a workplane grid.

Each run is ``run_batch(scenes, OUT, workers=W, preset="draft", progress=False)`` with a fresh,
empty ``RADIOSITY_CACHE`` (set in this process before the cluster starts; the workers inherit it)
and a fresh OUT. "wall" is the whole call: cluster start, every scene, cluster shutdown. The
cluster start-up alone is timed separately, before each run, as a LocalCluster of the same shape
started and closed on its own (same arguments as run_batch uses); "scenes/min excl. start-up"
divides by wall minus that start-up time. "busy" is the sum of the per-scene seconds the rows
report (load + analyze in the worker) over W x wall; the second table splits the workers' time per
stage (report.json).

    python benchmarks/batch_throughput.py            # 12 scenes, about 2 minutes
    python benchmarks/batch_throughput.py --copies 8 --rooms 8
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile
import textwrap
import time
from pathlib import Path

import _office_runs as R

OFFICE_DIR = R.OFFICE.parent


def office_copy(folder: Path, k: int) -> Path:
    d = folder / f"office{k:02d}"
    d.mkdir(parents=True)
    for f in ("furniture.obj", "furniture.mtl", "downlight.ies"):
        shutil.copy(OFFICE_DIR / f, d / f)
    text = (OFFICE_DIR / "scene.toml").read_text()
    text = text.replace('name = "Office 6 x 4 m"', f'name = "Office copy {k}"')
    assert '[solve]\npreset = "balanced"' in text
    text = text.replace('[solve]\npreset = "balanced"', f'[solve]\nmax_patch_area = {0.80 + 0.01 * k:.2f}')
    (d / "scene.toml").write_text(text)
    return d / "scene.toml"


def synthetic_room(folder: Path, k: int) -> Path:
    """A box room (sizes vary with k), a block, a panel, downlights on a grid, a workplane."""
    w, l, h = 3.0 + 0.5 * (k % 4), 2.5 + 0.5 * (k % 3), 2.6 + 0.1 * (k % 2)
    d = folder / f"room{k:02d}"
    d.mkdir(parents=True)
    shutil.copy(OFFICE_DIR / "downlight.ies", d / "downlight.ies")
    n = 2 if k % 2 == 0 else 4
    xs = [w * (i + 0.5) / (n // 2) for i in range(n // 2)]
    ys = [l / 3, 2 * l / 3]
    lums = "\n".join(f"""
        [[luminaires]]
        name = "dl-{i}-{j}"
        photometry = "downlight.ies"
        position = [{x:.3f}, {y:.3f}, {h - 0.05:.3f}]
        aim = [0, 0, -1]""" for i, x in enumerate(xs) for j, y in enumerate(ys))
    text = textwrap.dedent(f"""
        [scene]
        name = "Room {k}: {w:.1f} x {l:.1f} x {h:.1f} m"
        [materials.floor]
        reflectance = 0.3
        [materials.wall]
        reflectance = 0.7
        [materials.block]
        reflectance = 0.5
        [materials.panel]
        reflectance = 0.8
        emittance = 4000
        [[surfaces]]
        box = {{ min = [0, 0, 0], max = [{w}, {l}, {h}] }}
        material = "wall"
        [[surfaces]]
        name = "block"
        box = {{ min = [{0.3 * w:.3f}, {0.3 * l:.3f}, 0], max = [{0.3 * w + 1.2:.3f}, {0.3 * l + 0.6:.3f}, 0.75] }}
        facing = "outward"
        material = "block"
        [[surfaces]]
        name = "panel"
        polygon = [[{w / 2 - 0.6:.3f}, {l / 2 - 0.3:.3f}, {h - 0.01:.3f}], [{w / 2 - 0.6:.3f}, {l / 2 + 0.3:.3f}, {h - 0.01:.3f}], [{w / 2 + 0.6:.3f}, {l / 2 + 0.3:.3f}, {h - 0.01:.3f}], [{w / 2 + 0.6:.3f}, {l / 2 - 0.3:.3f}, {h - 0.01:.3f}]]
        material = "panel"
        """) + textwrap.dedent(lums) + textwrap.dedent("""
        [[grids]]
        name = "workplane"
        height = 0.8
        spacing = 0.25
        margin = 0.5
        """)
    (d / "scene.toml").write_text(text)
    return d / "scene.toml"


def startup_time(workers: int) -> float:
    """Seconds to start a LocalCluster as run_batch does, and a Client on it (closed after)."""
    from dask.distributed import Client, LocalCluster

    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    client = Client(cluster)
    client.wait_for_workers(workers)
    t = time.perf_counter() - t0
    client.close()
    cluster.close()
    return t


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--copies", type=int, default=6, help="office copies")
    ap.add_argument("--rooms", type=int, default=6, help="synthetic rooms")
    ap.add_argument("--workers", default="1,2")
    args = ap.parse_args(argv)
    from radiosity.batch import run_batch

    print(R.machine_line(), flush=True)
    tmp = Path(tempfile.mkdtemp(prefix="radiosity-batch-"))
    scenes = [office_copy(tmp / "scenes", k) for k in range(args.copies)]
    scenes += [synthetic_room(tmp / "scenes", k) for k in range(args.rooms)]
    n = len(scenes)
    print(f"{n} scenes ({args.copies} office copies, {args.rooms} synthetic rooms), preset draft", flush=True)
    rows, stage_rows = [], []
    for W in (int(x) for x in args.workers.split(",")):
        os.environ["RADIOSITY_CACHE"] = str(tmp / f"cache-w{W}")  # fresh: nothing cached
        start = startup_time(W)
        out = tmp / f"out-w{W}"
        t0 = time.perf_counter()
        result = run_batch([str(s) for s in scenes], out, workers=W, preset="draft", progress=False)
        wall = time.perf_counter() - t0
        bad = [r for r in result if r["status"] != "ok"]
        per_scene = {}
        for r in result:
            per_scene[r["scene"]] = float(r["seconds"])
        busy = sum(per_scene.values())
        folders = sorted(p for p in out.iterdir() if p.is_dir())
        stage_sum = {}
        for f in folders:
            rep = json.loads((f / "report.json").read_text())
            for k in R.STAGES:
                stage_sum[k] = stage_sum.get(k, 0.0) + float(rep["timings"].get(k, 0.0))
        stage_rows.append([str(W)] + [R.fmt(stage_sum.get(k, 0.0) / max(1, len(folders)), ".2f")
                                      for k in R.STAGES])
        print(f"  W={W}: {wall:.1f} s, {len(bad)} errors, {len(per_scene)} distinct scene rows, "
              f"{len(folders)} output folders", flush=True)
        for r in bad[:3]:
            print("    error:", r["scene"], r["error"])
        rows.append([str(W), str(n), R.fmt(wall, ".1f"), R.fmt(start, ".1f"), R.fmt(60 * n / wall, ".1f"),
                     R.fmt(60 * n / max(wall - start, 1e-9), ".1f"), R.fmt(busy / n, ".2f"),
                     R.pct(busy / (W * wall), 0), str(len(bad))])
    R.table(["workers", "scenes", "wall (s)", "cluster start-up (s)", "scenes/min",
             "scenes/min excl. start-up", "mean s/scene in worker", "busy", "errors"], rows,
            title="Batch throughput, run_batch(preset='draft'), LocalCluster, fresh form-factor cache")
    R.table(["workers"] + [f"{k} (s)" for k in R.STAGES], stage_rows,
            title="Mean seconds per scene and stage inside the workers (report.json timings)")
    if len(rows) == 2:
        w1, w2 = float(rows[0][2]), float(rows[1][2])
        print(f"speed-up 1 -> 2 workers: {w1 / w2:.2f}x (wall, start-up included)")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
