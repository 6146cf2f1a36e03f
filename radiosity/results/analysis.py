"""An analyzed folder read back: `Report` holds report.json as a dict and every grid's CSV as
numpy arrays, what `radiosity analyze` (or `radiosity annual`) wrote. The Python API's
`radiosity.analyze` and `radiosity.annual` return one; `Report.load(OUT)` reads any folder.

    report = Report.load("out/office")
    report.json["grids"]["workplane"]["E_avg"]          # lux, as report.json holds it
    g = report.grids["workplane"]                         # {column: (k,) float64}
    g["x"], g["y"], g["illuminance"]                      # m, m, lux
    report.to_csv("workplane.csv", grid="workplane")
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from radiosity.scene.errors import InputError
from raytrace.atomic import atomic_write

#: the zones of an EN 12464-1 task area written as grids/TASK_ZONE.csv
#: (`radiosity.results.compliance`)
TASK_ZONES = ("task", "surrounding", "background", "cylindrical")


@dataclass(frozen=True)
class Report:
    """What an analysis wrote, in memory.

    json : dict, report.json as written (per grid ``E_avg``, ``E_min``, ``E_max``, ``U0``, ...;
        the views' glare, the standards' checks: docs/outputs.md lists every key)
    grids : {name: {column: (k,) float64}}, one entry per CSV: each sensor grid's
        ``grids/NAME.csv`` (``x``, ``y``, ``z`` m; ``illuminance``, ``direct``, ``indirect``,
        ``caustic`` lux; ``daylight_factor`` % with a sky; ``E_h``, ``melanopic_edi``,
        ``melanopic_der`` where the grid has them), the escape routes' and open areas' points,
        the task areas' zones as ``TASK_ZONE``; for an annual run ``annual/NAME.csv`` (``x``,
        ``y``, ``z``, ``DA``, ``UDI_fell_short``, ``UDI_useful``, ``UDI_exceeded`` %,
        ``sun_hours``)
    folder : the folder it was read from, or None (an analysis into a temporary folder)
    """

    json: dict
    grids: dict = field(default_factory=dict)
    folder: Path | None = None

    @classmethod
    def load(cls, folder, report: dict | None = None, *, keep_folder: bool = True) -> "Report":
        """Read ``folder``'s report.json (or take ``report``, the dict its writer returned) and
        the CSVs of the grids it names. keep_folder False: ``folder`` is left None (a
        temporary folder about to be removed)."""
        out = Path(folder)
        if report is None:
            path = out / "report.json"
            if not path.is_file():
                raise InputError(path, None, "no report here (run `radiosity analyze` first)")
            try:
                report = json.loads(path.read_text())
            except ValueError as exc:
                raise InputError(path, None, f"unreadable report ({exc})") from None
        annual = "weather" in report  # radiosity annual's report.json
        where = out / ("annual" if annual else "grids")
        names = list(report.get("grids", {}))
        if not annual:
            emergency = report.get("emergency") or {}
            names += list(emergency.get("routes", {})) + list(emergency.get("open_areas", {}))
            names += [f"{task}_{zone}" for task in (report.get("compliance") or {}) for zone in TASK_ZONES]
        grids = {}
        for name in names:
            path = where / f"{name}.csv"
            if path.is_file():
                grids[name] = read_columns(path)
        return cls(json=report, grids=grids, folder=out if keep_folder else None)

    def to_csv(self, path, *, grid: str | None = None) -> Path:
        """Write one grid's columns (``grid``; the only grid where there is one) as a CSV, or,
        with ``grid`` None and several grids, all of them stacked under a first column ``grid``
        (a column a grid lacks is left empty in its rows). Returns the path."""
        if grid is not None or len(self.grids) == 1:
            name = grid if grid is not None else next(iter(self.grids))
            if name not in self.grids:
                raise InputError(None, "grid", f"no grid named '{name}' (have: {', '.join(self.grids) or 'none'})")
            tables = {name: self.grids[name]}
            stacked = False
        else:
            tables, stacked = self.grids, True
        columns = []
        for cols in tables.values():
            columns += [c for c in cols if c not in columns]
        lines = [",".join((["grid"] if stacked else []) + columns)]
        for name, cols in tables.items():
            n = len(next(iter(cols.values()))) if cols else 0
            for i in range(n):
                row = [f"{cols[c][i]:.6g}" if c in cols else "" for c in columns]
                lines.append(",".join(([name] if stacked else []) + row))
        target = Path(path)
        atomic_write(target, lambda tmp: Path(tmp).write_text("\n".join(lines) + "\n"))
        return target


def read_columns(path) -> dict:
    """A numeric CSV with a header row as {column: (k,) float64}."""
    path = Path(path)
    lines = path.read_text().splitlines()
    if not lines:
        raise InputError(path, None, "empty CSV (no header row)")
    header = lines[0].split(",")
    rows = [line for line in lines[1:] if line.strip()]
    values = np.array([[float(x) for x in row.split(",")] for row in rows], dtype=np.float64)
    values = values.reshape(len(rows), len(header))
    return {name: values[:, k].copy() for k, name in enumerate(header)}
