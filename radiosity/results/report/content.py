"""What the lighting report says, gathered from an analyzed folder: the one content that the
HTML page (`radiosity.results.report.html`) and the PDF (`radiosity.results.report.pdf`) both
lay out, so the two never disagree.

Sources: OUT/summary.json (settings, solver, energy), OUT/report.json (grid statistics, surfaces,
daylight factors, views' glare), OUT/grids/NAME.csv (points and values for the plans), the scene
file the summary names (room outline, furniture, luminaires), the views' stills that `analyze`
rendered (OUT/views/NAME.png, named by report.json ``views.NAME.still``:
`radiosity.results.report.stills`) and OUT/VIEW.png renders where `radiosity render` wrote them
into the same folder.

A client reads every cell: a table with no rows says what it would hold and why it is empty
(``empty`` of its block), and a value that cannot be computed says why (UGR without a luminaire
in the field of view or without a luminous area, naming them; DGP without a sky; a figure the
summary does not record), never a blank cell.
"""

from __future__ import annotations

import csv
import datetime as _dt
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from radiosity.results.report.blocks import table
from radiosity.scene.errors import InputError

#: EN 17037 daylight provision, minimum level: a daylight factor D_T over 50 % of the reference
#: plane and D_TM over 95 %, from 300 lx and 100 lx at the site's median diffuse horizontal
#: illuminance; without the site's value the report takes this one (lux, mid-European)
EN17037_MEDIAN_DIFFUSE_LUX = 15000.0


@dataclass
class GridSection:
    name: str
    stats: dict  # E_avg, E_min, E_max, U0, U1, points (lux and ratios)
    points: np.ndarray  # (k, 3) metres
    illuminance: np.ndarray  # (k,) lux
    daylight_factor: np.ndarray | None  # (k,) percent, where the scene has a sky
    requirement: list = field(default_factory=list)  # rows (quantity, required, computed, pass)
    daylight: list = field(default_factory=list)  # EN 17037 rows (target, share, required, pass)
    plan_png: bytes = b""


@dataclass
class ViewSection:
    """One ``[[views]]`` entry: its glare figures as (label, text) rows, its still (PNG bytes, or
    None with ``still_note`` saying why) and the still's caption."""

    name: str
    figures: list
    still: bytes | None
    still_note: str
    UGR: str = ""
    E_v: str = ""
    DGP: str = ""
    left_out: str = ""


@dataclass
class ReportContent:
    title: str
    scene_path: str
    date: str
    cover: list  # (label, value) rows
    luminaires: list  # dict rows
    grids: list  # GridSection
    views: list  # ViewSection
    surfaces: list  # dict rows
    renders: dict  # {view name: PNG bytes}
    notes: list = field(default_factory=list)
    no_luminaires: str = ""  # why the luminaire schedule is empty (where it is)
    no_grids: str = ""  # why there is no grid section
    no_views: str = ""  # why there is no glare section
    standards: list = field(default_factory=list)  # blocks: radiosity.results.report.standards


def gather(out_dir) -> ReportContent:
    """The report's content from an analyzed folder ``out_dir``; InputError (naming the file)
    when it is not one."""
    out = Path(out_dir)
    summary = _json(out / "summary.json", "run `radiosity analyze` first")
    report = _json(out / "report.json", "run `radiosity analyze` first")
    scene = _scene_of(summary, out)
    from radiosity.results.report.figures import plan_png

    grids = []
    views_report = report.get("views", {}) or {}
    for name, st in report.get("grids", {}).items():
        pts, e, df = _grid_csv(out / "grids" / f"{name}.csv")
        g = GridSection(name=name, stats=st, points=pts, illuminance=e, daylight_factor=df)
        spec = next((x for x in scene.grids if x.name == name), None) if scene is not None else None
        g.requirement = _requirement_rows(st, spec, views_report)
        if df is not None and len(df):
            g.daylight = _daylight_rows(df)
        g.plan_png = plan_png(scene, spec, pts, e, title=name)
        grids.append(g)
    energy = summary.get("energy", {})
    solver = summary.get("solver", {})
    settings = summary.get("settings", {})
    iterations = solver.get("iterations")
    cover = [("Scene", _or(summary.get("name", ""))), ("Scene file", _or(summary.get("scene", ""))),
             ("Report date", _dt.date.today().isoformat()),
             ("Preset", _or(str(settings.get("preset", "") or ""))),
             ("Elements", _or(str(summary.get("counts", {}).get("elements", "")))),
             ("Form factors", _or(f"{summary.get('form_factors', {}).get('backend', '')}")),
             ("Solver", _or(f"{solver.get('method', '')}, {iterations} sweeps" if solver.get("method") else "")),
             ("Error estimate", _or(_fmt(solver.get("error_estimate"), ".2e"))),
             ("Flux emitted", _or(_fmt(energy.get("emitted_lm"), ".1f", " lm"))),
             ("Flux absorbed", _or(_fmt(energy.get("absorbed_lm"), ".1f", " lm"))),
             ("Energy balance residual", _or(_fmt(100 * energy.get("relative_residual", float("nan")), ".3f", " %")))]
    if "E_h_unobstructed" in report:
        cover.append(("Unobstructed horizontal illuminance", _fmt(report["E_h_unobstructed"], ".0f", " lx")))
    views = [_view_section(out, name, v) for name, v in views_report.items()]
    renders = {p.stem: p.read_bytes() for p in sorted(out.glob("*.png"))}
    surfaces = [s for s in report.get("surfaces", [])]
    notes = [] if scene is not None else [f"the scene file {summary.get('scene')} was not found: plans show the grids only"]
    notes += [f"Warning from loading the scene: {w}" for w in summary.get("warnings", []) or []]
    from radiosity.results.report.standards import standards_blocks

    return ReportContent(title=f"Lighting report: {summary.get('name', out.name)}",
                         scene_path=str(summary.get("scene", "")), date=_dt.date.today().isoformat(),
                         cover=cover, luminaires=_luminaire_rows(scene, summary), grids=grids,
                         views=views, surfaces=surfaces, renders=renders, standards=standards_blocks(report), notes=notes,
                         no_luminaires=_no_luminaires(scene, summary),
                         no_grids=("the scene has no [[grids]] (and no IfcSpace to lay a work plane over), so no "
                                   "illuminance is reported on a plane"),
                         no_views=("the scene has no [[views]], so no glare is rated (UGR, DGP) and no view is "
                                   "rendered"))


def _no_luminaires(scene, summary: dict) -> str:
    """Why the luminaire schedule is empty: the scene's light is daylight or self-luminous
    surfaces only (named)."""
    ran = (summary.get("stages", {}) or {}).get("ran", [])
    light = []
    if (scene is not None and scene.sky is not None) or "sky_light" in ran:
        light.append("daylight from the [sky]")
    if (scene is not None and scene.sun is not None) or "sun_light" in ran:
        light.append("sunlight from the [sun]")
    emitting = (any(np.any(np.asarray(m.emittance) > 0) for m in scene.materials) if scene is not None
                else (summary.get("emitters", {}) or {}).get("method", "none") != "none")
    if emitting:
        light.append("self-luminous surfaces (materials with emittance)")
    what = " and ".join(light) if light else "not recorded"
    return f"No luminaires: the scene has no [[luminaires]]; its light is {what}."


#: what a view's figures say where report.json has no value and no reason
NOT_RECORDED = "not recorded in report.json (analyze again)"


def ugr_text(v: dict) -> str:
    """A view's UGR (report.json ``views.NAME``), or why there is none: no luminaire in the
    scene, none in the field of view (named), none with a luminous area (named), no
    background luminance, or the view's own error."""
    if v.get("UGR") is not None:
        return f"{float(v['UGR']):.1f}"
    if v.get("error"):
        return f"not computed: {v['error']}"
    if "UGR" not in v:
        return NOT_RECORDED
    left, outside, rated = (list(v.get(k) or []) for k in ("left_out", "outside", "sources"))
    if not (left or outside or rated):
        return "not computed: no luminaire in the scene (UGR rates luminaires; daylight glare is DGP)"
    if rated:
        return "not computed: the background luminance L_b is 0 (no indirect light reaches the eye)"
    why = []
    if outside:
        why.append(f"no luminaire in the field of view ({', '.join(outside)}: outside the position "
                   "index's field or hidden from the eye)")
    if left:
        why.append(f"no luminous area for {', '.join(left)} (give luminous_size = [w, l], or photometry "
                   "with luminous dimensions)")
    return "not computed: " + "; ".join(why)


def left_out_text(v: dict) -> str:
    """The luminaires a view's UGR leaves out and why; 'none' says why there is none to leave out."""
    if v.get("error"):
        return f"not rated: {v['error']}"
    left, outside, rated = (list(v.get(k) or []) for k in ("left_out", "outside", "sources"))
    parts = []
    if left:
        parts.append(f"{', '.join(left)} (no luminous area)")
    if outside:
        parts.append(f"{', '.join(outside)} (outside the field of view or hidden from the eye)")
    if parts:
        return "; ".join(parts)
    if "UGR" not in v:
        return NOT_RECORDED
    return "none: every luminaire is rated" if rated else "none: there is no luminaire in the scene"


def dgp_text(v: dict) -> str:
    """A view's DGP, or why there is none (no [sky], the view's error)."""
    if v.get("DGP") is not None:
        return f"{float(v['DGP']):.2f}"
    why = (v.get("skipped") or {}).get("DGP") or v.get("error")
    if why == "the scene has no [sky]":
        why += " (DGP rates daylight glare)"
    return f"not computed: {why}" if why else NOT_RECORDED


def _view_section(out: Path, name: str, v: dict) -> ViewSection:
    e_v = _fmt(v.get("E_v"), ".0f", " lx") or (f"not computed: {v['error']}" if v.get("error") else NOT_RECORDED)
    figures = [("UGR (CIE 117)", ugr_text(v)), ("Left out of UGR", left_out_text(v)),
               ("E_v at the eye", e_v), ("DGP", dgp_text(v))]
    if v.get("L_b") is not None:
        figures.insert(3, ("Background luminance L_b", _fmt(v["L_b"], ".1f", " cd/m2")))
    if v.get("DGP") is not None:
        figures.append(("Glare sources (DGP)", str(len(v.get("glare_sources") or []))))
    still, note = None, ""
    rec = v.get("still")
    if isinstance(rec, dict):
        path = out / rec.get("png", "")
        if path.is_file():
            still = path.read_bytes()
            w, h = rec.get("resolution", ["?", "?"])
            note = f"{name}: {w} x {h} px, {rec.get('samples')} samples per pixel, the solution as rendered"
        else:
            note = f"no still: {rec.get('png')} is missing from {out} (analyze again)"
    elif (v.get("skipped") or {}).get("still"):
        note = f"no still: {v['skipped']['still']}"
    else:
        note = "no still: this folder was analyzed before the report rendered stills (analyze again)"
    return ViewSection(name=name, figures=figures, still=still, still_note=note, UGR=figures[0][1],
                       E_v=e_v, DGP=dgp_text(v), left_out=figures[1][1])


def _json(path: Path, hint: str) -> dict:
    if not path.is_file():
        raise InputError(path, None, f"not found ({hint})")
    try:
        return json.loads(path.read_text())
    except (ValueError, OSError) as exc:
        raise InputError(path, None, f"unreadable ({exc})") from None


def _scene_of(summary: dict, out: Path):
    from radiosity.scene.load import load_scene

    path = summary.get("scene")
    if not path or not Path(path).is_file():
        return None
    return load_scene(path)


def _grid_csv(path: Path):
    if not path.is_file():
        raise InputError(path, None, "grid file missing (analyze again)")
    with path.open() as f:
        rows = list(csv.DictReader(f))
    pts = np.array([[float(r["x"]), float(r["y"]), float(r["z"])] for r in rows]).reshape(-1, 3)
    e = np.array([float(r["illuminance"]) for r in rows])
    df = np.array([float(r["daylight_factor"]) for r in rows]) if rows and "daylight_factor" in rows[0] else None
    return pts, e, df


def _requirement_rows(st: dict, spec, views: dict) -> list:
    """EN 12464-1 rows (quantity, required, computed, pass) of a grid that names its task."""
    rows = []
    if spec is None:
        return rows
    req = spec.required or {}
    if "E_m" in req:
        rows.append(("Maintained illuminance E_m (lx)", f">= {req['E_m']:g}", f"{st['E_avg']:.0f}", st["E_avg"] >= req["E_m"]))
    if "U_o" in req:
        rows.append(("Uniformity U_o", f">= {req['U_o']:.2f}", f"{st['U0']:.2f}", st["U0"] >= req["U_o"]))
    if spec.ugr_limit is not None:
        ugr = [v["UGR"] for v in views.values() if v.get("UGR") is not None]
        if ugr:
            worst = max(ugr)
            rows.append(("UGR (worst view)", f"<= {spec.ugr_limit:g}", f"{worst:.1f}", worst <= spec.ugr_limit))
        elif views:
            rows.append(("UGR (worst view)", f"<= {spec.ugr_limit:g}", ugr_text(next(iter(views.values()))), None))
        else:
            rows.append(("UGR (worst view)", f"<= {spec.ugr_limit:g}", "not computed: the scene has no [[views]]", None))
    return rows


def _daylight_rows(df: np.ndarray) -> list:
    """EN 17037 minimum level as daylight factors: D >= D_T over 50 % of the plane (300 lx) and
    D >= D_TM over 95 % (100 lx), at EN17037_MEDIAN_DIFFUSE_LUX."""
    rows = []
    for lux, share in ((300.0, 0.5), (100.0, 0.95)):
        target = 100.0 * lux / EN17037_MEDIAN_DIFFUSE_LUX
        achieved = float(np.mean(df >= target))
        rows.append((f"D >= {target:.2f} % ({lux:.0f} lx)", f"{100 * share:.0f} % of the plane",
                     f"{100 * achieved:.0f} %", achieved >= share))
    return rows


def _luminaire_rows(scene, summary: dict) -> list:
    lumens = {l["name"]: l for l in summary.get("luminaires", [])}
    rows = []
    if scene is None:
        return [{"name": n, "photometry": "", "flux": l.get("lumens"), "count": 1, "dimming": "",
                 "position": ""} for n, l in lumens.items()]
    keys = [str(lum.photometry.name) if lum.photometry is not None else (
        "spot table" if lum.distribution is not None else f"{lum.intensity:g} cd point") for lum in scene.luminaires]
    counts = {k: keys.count(k) for k in keys}
    for lum, key in zip(scene.luminaires, keys):
        rec = lumens.get(lum.name, {})
        rows.append({"name": lum.name, "photometry": key, "flux": rec.get("lumens"), "count": counts[key],
                     "dimming": f"{lum.dimming:g}",
                     "position": "(" + ", ".join(f"{x:.2f}" for x in lum.position) + ")"})
    return rows


def _fmt(v, spec, unit=""):
    """``v`` formatted, or "" where it is no number (callers say why instead)."""
    try:
        return f"{float(v):{spec}}{unit}"
    except (TypeError, ValueError):
        return ""


def _or(text: str, why: str = "not recorded in summary.json") -> str:
    return text if text not in ("", None) else why


def blocks(c: ReportContent) -> list:
    """The report in reading order, as the HTML page and the PDF both lay it out:
    ("h", level 2|3, text), ("p", text), ("table", header row or [], rows, empty) (`table`),
    ("image", PNG bytes, alt text) and ("view", name, PNG bytes or None, caption, table block):
    a view's still beside its glare figures (the caption says why where there is no still)."""
    out = [("h", 2, "Cover"), table([], [list(r) for r in c.cover], "the summary records nothing of the run")]
    out += [("p", n) for n in c.notes]
    out += [("h", 2, "Luminaire schedule"),
            table(["Name", "Photometry", "Flux (lm)", "Count of type", "Dimming", "Position (m)"],
                  [[r["name"], r["photometry"], _or(_fmt(r["flux"], ".0f")), str(r["count"]), _or(r["dimming"], "1"),
                    _or(r["position"], "not in the scene file")] for r in c.luminaires],
                  c.no_luminaires or "No luminaires in the scene.")]
    if not c.grids:
        out += [("h", 2, "Grids"), ("p", f"No sensor grids: {c.no_grids}.")]
    for g in c.grids:
        st = g.stats
        if not st.get("points"):
            stat_rows = []
            why = (f"The grid '{g.name}' has no points left: every point fell inside a solid or outside the room "
                   f"({st.get('dropped_points', 'all')} dropped), so it has no illuminance statistics.")
        else:
            stat_rows = [[_fmt(st["E_avg"], ".0f"), _fmt(st["E_min"], ".0f"), _fmt(st["E_max"], ".0f"),
                          _fmt(st["U0"], ".2f") if st["E_avg"] > 0 else "undefined: E_avg is 0 lx",
                          _fmt(st["U1"], ".2f") if st["E_max"] > 0 else "undefined: E_max is 0 lx", str(st["points"])]]
            why = "the grid's statistics are not in report.json (analyze again)"
        out += [("h", 2, f"Grid: {g.name}"), ("image", g.plan_png, f"plan of {g.name}"),
                table(["E_avg (lx)", "E_min (lx)", "E_max (lx)", "U0", "U1", "Points"], stat_rows, why)]
        if g.requirement:
            out += [("h", 3, "EN 12464-1"),
                    table(["Quantity", "Required", "Computed", "Result"],
                          [[q, req, val, "not rated" if ok is None else ok] for q, req, val, ok in g.requirement],
                          "the grid names no requirement")]
        if g.daylight:
            df = g.daylight_factor
            out += [("h", 3, "Daylight factor"),
                    table(["DF_avg (%)", "DF_min (%)", "DF_max (%)", "DF_median (%)"],
                          [[_fmt(st.get("DF_avg", df.mean()), ".2f"), _fmt(st.get("DF_min", df.min()), ".2f"),
                            _fmt(st.get("DF_max", df.max()), ".2f"), _fmt(st.get("DF_median", np.median(df)), ".2f")]],
                          "the grid has no daylight factors (the scene has no [sky])"),
                    ("h", 3, "EN 17037 (minimum level)"),
                    table(["Target", "Required", "Achieved", "Result"], g.daylight,
                          "the grid has no daylight factors (the scene has no [sky])")]
    out.append(("h", 2, "Glare"))
    if not c.views:
        out.append(("p", f"No views: {c.no_views}."))
    else:
        out.append(table(["View", "UGR", "E_v", "DGP", "Left out of UGR"],
                         [[v.name, v.UGR, v.E_v, v.DGP, v.left_out] for v in c.views], c.no_views))
        for v in c.views:
            out += [("h", 3, f"View: {v.name}"),
                    ("view", v.name, v.still, v.still_note,
                     table(["Quantity", "Value"], [list(r) for r in v.figures], NOT_RECORDED))]
    out += c.standards  # maintenance, EN 12464-1 task areas, EN 1838, melanopic
    if c.renders:
        out.append(("h", 2, "Renders"))
        for name, png in c.renders.items():
            out += [("h", 3, name), ("image", png, f"render {name}")]
    out += [("h", 2, "Surfaces"),
            table(["Surface", "Area (m2)", "E_avg (lx)", "L_avg (cd/m2)"],
                  [[s["surface"], _fmt(s["area_m2"], ".2f"), _fmt(s["E_avg"], ".0f"), _fmt(s["L_avg"], ".1f")]
                   for s in c.surfaces],
                  "report.json lists no surfaces (analyze again)")]
    return out
