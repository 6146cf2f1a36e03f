"""A cold `radiosity analyze --no-cache` of the office: the process's wall time against its own
stages (issue 21, part 4: within 1.25x of summary.json's stage total, and within 2 s wall).

Each run is a fresh Python process (`_office_runs.cli_cold`: ``python -m cli.main analyze
sample_rooms/office/scene.toml -o OUT --no-cache``, fresh OUT and form-factor cache); numba's
kernel cache is warm (one untimed run per tree first), as it is for a user's second command.
``--base DIR``: a worktree of a baseline commit (e.g. ``git worktree add /tmp/cli-base f531f83``),
run alternately with this tree in the same run, so the ratios hold on a shared machine.
Columns: wall (median of ``--runs``), summary.json ``total`` (the stages to the last file of the
solution set), report.json ``analyze_total`` (with the grids' CSV and PNG and report.json), the
ratio of wall to each, and the time outside the stages (imports, scene loading, exit); cpu: user
+ system seconds of the process and its children (the heat maps' helper process included: wall
below cpu is work done on the second core). A second table: each stage's median seconds
(summary.json ``timings``), per tree.

    python benchmarks/cli_cold.py --base /tmp/cli-base --runs 5
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

import _office_runs as R


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", type=Path, help="a worktree of the baseline commit")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--no-stills", action="store_true", help="pass --no-stills (no view renders)")
    args = ap.parse_args(argv)
    extra = ["--no-stills"] if args.no_stills else []
    trees = [("this tree", R.ROOT)] + ([("baseline", args.base)] if args.base else [])
    print(R.machine_line())
    for _, tree in trees:
        R.cli_cold(R.OFFICE, tree=tree, extra=extra)  # numba's kernel cache, the GL driver: untimed
    runs = {name: [] for name, _ in trees}
    for i in range(args.runs):  # alternate the trees: the machine's load hits both alike
        for name, tree in (trees if i % 2 == 0 else trees[::-1]):
            r = R.cli_cold(R.OFFICE, tree=tree, extra=extra)
            runs[name].append(r)
            print(f"  run {i + 1} {name}: wall {r['wall']:.2f} s, stages {r['timings']['total']:.2f} s, "
                  f"analyze_total {r['analyze_total']:.2f} s", flush=True)
    med = lambda xs: statistics.median(xs)  # noqa: E731
    rows = []
    for name, _ in trees:
        rs = runs[name]
        wall = med([r["wall"] for r in rs])
        total = med([r["timings"]["total"] for r in rs])
        atot = med([r["analyze_total"] for r in rs])
        ratio = med([r["wall"] / r["timings"]["total"] for r in rs])
        ratio_a = med([r["wall"] / r["analyze_total"] for r in rs])
        ff = med([r["timings"]["form_factors"] for r in rs])
        ex = med([r["timings"].get("export", 0.0) for r in rs])
        cpu = med([r["cpu"] for r in rs])
        rows.append([name, f"{wall:.2f}", f"{cpu:.2f}", f"{total:.2f}", f"{ratio:.2f}x", f"{atot:.2f}",
                     f"{ratio_a:.2f}x", f"{wall - atot:.2f}", f"{ff:.2f}", f"{ex:.2f}"])
    R.table(["tree", "wall (s)", "cpu (s)", "summary total (s)", "wall / summary total", "analyze_total (s)",
             "wall / analyze_total", "outside analyze (s)", "form_factors (s)", "export (s)"], rows,
            title=f"Office `analyze --no-cache{' --no-stills' if extra else ''}`, cold process, median of "
                  f"{args.runs} (this machine is shared: compare within the run)")
    stages = [k for k in runs[trees[0][0]][0]["timings"] if k != "total"]
    R.table(["stage (s)"] + [name for name, _ in trees],
            [[k] + [f"{med([r['timings'].get(k, 0.0) for r in runs[name]]):.2f}" for name, _ in trees]
             for k in stages + ["total"]] + [["wall"] + [f"{med([r['wall'] for r in runs[name]]):.2f}"
                                                         for name, _ in trees]],
            title="Each stage, median seconds (summary.json timings)")
    if args.base:
        w = med([a["wall"] / b["wall"] for a, b in zip(runs["this tree"], runs["baseline"])])
        e = med([a["timings"]["export"] / b["timings"]["export"] for a, b in zip(runs["this tree"], runs["baseline"])])
        print(f"this tree / baseline, paired runs (median): wall {w:.2f}x, export {e:.2f}x")
    new = rows[0]
    print(f"target: wall within 1.25x of the stage total ({new[4]}) and within 2 s ({new[1]} s)")


if __name__ == "__main__":
    main()
