"""Helpers for benchmarks/analysis.py, radiance_compare.py and batch_throughput.py.

Not a benchmark itself. ``analyze_in_child`` runs ``analyze_scene(scene, OUT, scene_settings(scene,
preset=P, ...))`` in a fresh Python process with its own empty form-factor cache
(``RADIOSITY_CACHE`` set to a new temporary folder, so the form factors and the direct light are
really computed, never read from a cache) and an empty OUT (so no earlier solution is reused),
and returns the report's timings and grid statistics plus the workplane's points and illuminance
(read back from OUT/grids/<grid>.csv).

    python benchmarks/_office_runs.py '{"scene": ..., "preset": ..., "out": ..., "cache": ...}'
is the child's entry point (it prints one JSON line).
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
OFFICE = ROOT / "sample_rooms" / "office" / "scene.toml"
STAGES = ("meshing", "form_factors", "direct_light", "solve", "grids", "export", "analyze_total")


def read_grid_csv(path):
    """OUT/grids/NAME.csv -> (points (k, 3) m, illuminance (k,) lux, direct (k,), indirect (k,))."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    pts = np.array([[float(r["x"]), float(r["y"]), float(r["z"])] for r in rows]).reshape(-1, 3)
    col = lambda k: np.array([float(r[k]) for r in rows])  # noqa: E731
    return pts, col("illuminance"), col("direct"), col("indirect")


def _child(spec: dict) -> dict:
    os.environ["RADIOSITY_CACHE"] = spec["cache"]  # read at each cache access: a fresh cache
    from radiosity.pipeline import analyze_scene, scene_settings
    from radiosity.scene.load import load_scene

    scene = load_scene(spec["scene"])
    settings = scene_settings(scene, preset=spec["preset"], **spec.get("overrides", {}))
    t0 = time.perf_counter()
    report = analyze_scene(scene, spec["out"], settings, **spec.get("kwargs", {}))
    wall = time.perf_counter() - t0
    grid = spec.get("grid", "workplane")
    pts, E, d, i = read_grid_csv(Path(spec["out"]) / "grids" / f"{grid}.csv")
    summary = json.loads((Path(spec["out"]) / "summary.json").read_text())
    if summary["form_factors"].get("cached") and not spec.get("allow_cached"):
        raise RuntimeError("the form factors came from the cache: the timing would not include them")
    return {"preset": spec["preset"], "wall": wall, "timings": report["timings"],
            "grids": report["grids"], "points": pts.tolist(), "E": E.tolist(),
            "direct": d.tolist(), "indirect": i.tolist(),
            "form_factors_cached": bool(summary["form_factors"].get("cached")),
            "solution_reused": bool(report.get("solution_reused", False)),
            "settings": {k: getattr(settings, k) for k in settings.__dataclass_fields__}}


def analyze_in_child(scene, preset, *, overrides=None, timeout=None, grid="workplane",
                     keep_out=None, cache=None, kwargs=None, allow_cached=False) -> dict | None:
    """Run analyze in a fresh process with a fresh cache and OUT; None if it ran past ``timeout``.

    ``keep_out``: a folder to use as OUT (kept); otherwise a temporary one, removed afterwards.
    ``cache``: a cache folder to use (to time a warm cache on purpose); default a fresh one, and
    then the child checks (OUT/summary.json) that the form factors were computed, not loaded."""
    with tempfile.TemporaryDirectory(prefix="radiosity-bench-") as tmp:
        spec = {"scene": str(scene), "preset": preset, "overrides": overrides or {}, "grid": grid,
                "out": str(keep_out or Path(tmp) / "out"), "cache": str(cache or Path(tmp) / "cache"),
                "kwargs": kwargs or {}, "allow_cached": bool(allow_cached or cache)}
        try:
            res = subprocess.run([sys.executable, __file__, json.dumps(spec)], cwd=ROOT,
                                 capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            return None
        if res.returncode != 0:
            raise RuntimeError(f"analyze ({preset}) failed:\n{res.stderr[-3000:]}")
        out = json.loads(res.stdout.strip().splitlines()[-1])
    for k in ("points", "E", "direct", "indirect"):
        out[k] = np.array(out[k])
    return out


def cli_cold(scene, *, tree=ROOT, extra=(), env=None, timeout=None) -> dict:
    """``radiosity analyze SCENE -o OUT --no-cache`` as a user runs it: a fresh Python process
    (``python -m cli.main``, with ``tree`` first on PYTHONPATH: this worktree, or a baseline
    commit's), a fresh OUT and a fresh form-factor cache. The tree's bytecode is kept (an
    inherited PYTHONDONTWRITEBYTECODE is dropped: an installed package has its .pyc files, and
    compiling ours from source every run cost about 0.2 s). Returns its wall time (s, the whole
    process: start, imports, exit), ``cpu`` (s, user + system of it and its children: a helper
    process's work counts), summary.json's ``timings`` (the stages and their ``total``),
    report.json's ``analyze_total`` and the workplane's points and illuminance."""
    import resource

    tree = Path(tree)
    with tempfile.TemporaryDirectory(prefix="radiosity-cold-") as tmp:
        out = Path(tmp) / "out"
        e = {**os.environ, **(env or {}), "PYTHONPATH": str(tree), "RADIOSITY_CACHE": str(Path(tmp) / "cache")}
        e.pop("PYTHONDONTWRITEBYTECODE", None)
        cmd = [sys.executable, "-m", "cli.main", "analyze", str(scene), "-o", str(out), "--no-cache", *extra]
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        res = subprocess.run(cmd, cwd=tree, env=e, capture_output=True, text=True, timeout=timeout)
        wall = time.perf_counter() - t0
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        if res.returncode != 0:
            raise RuntimeError(f"cold analyze in {tree} failed:\n{res.stderr[-3000:]}")
        summary = json.loads((out / "summary.json").read_text())
        report = json.loads((out / "report.json").read_text())
        pts, E, _, _ = read_grid_csv(out / "grids" / "workplane.csv")
    return {"wall": wall, "cpu": (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime),
            "timings": summary["timings"], "analyze_total": report["timings"]["analyze_total"],
            "points": pts, "E": E}


def match_points(ref_pts, pts, tol=1e-4):
    """Index into ``pts`` of each reference point (same coordinates within tol m); raises if
    the sets differ."""
    key = lambda p: tuple(np.round(np.asarray(p) / tol).astype(np.int64))  # noqa: E731
    where = {key(p): i for i, p in enumerate(pts)}
    idx = [where.get(key(p)) for p in ref_pts]
    if len(pts) != len(ref_pts) or any(i is None for i in idx):
        missing = sum(i is None for i in idx)
        raise RuntimeError(f"sensor points differ: {len(pts)} vs {len(ref_pts)} points, "
                           f"{missing} reference points not found")
    return np.array(idx)


def rel_errors(E, ref):
    """(RMS, max) of |E / ref - 1| over points where ref > 0."""
    E, ref = np.asarray(E, float), np.asarray(ref, float)
    ok = ref > 0
    r = E[ok] / ref[ok] - 1.0
    return float(np.sqrt(np.mean(r * r))), float(np.max(np.abs(r)))


def stats(E) -> dict:
    E = np.asarray(E, float)
    return {"E_avg": float(E.mean()), "E_min": float(E.min()), "E_max": float(E.max()),
            "U0": float(E.min() / E.mean())}


def fmt(x, spec=".3g") -> str:
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    return format(float(x), spec)


def pct(x, digits=2) -> str:
    return "-" if x is None else f"{100.0 * float(x):.{digits}f} %"


def table(headers, rows, title=None) -> str:
    """A markdown pipe table, printed and returned."""
    rows = [[c if isinstance(c, str) else fmt(c) for c in r] for r in rows]
    widths = [max([len(str(h))] + [len(r[i]) for r in rows]) for i, h in enumerate(headers)]
    lines = ([title, ""] if title else [])
    lines.append("| " + " | ".join(str(h).ljust(w) for h, w in zip(headers, widths)) + " |")
    lines.append("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    lines += ["| " + " | ".join(c.ljust(w) for c, w in zip(r, widths)) + " |" for r in rows]
    text = "\n".join(lines)
    print(text + "\n", flush=True)
    return text


def machine_line() -> str:
    load = os.getloadavg()
    return f"machine: {os.cpu_count()} CPUs, load average {load[0]:.2f} / {load[1]:.2f} at start"


if __name__ == "__main__":
    print(json.dumps(_child(json.loads(sys.argv[1]))))
