"""The report's standards sections, from report.json: the maintained state (CIE 97), the
EN 12464-1 compliance table of each task area, the EN 1838 emergency lighting and the melanopic
EDI (CIE S 026, WELL v2 L03). `standards_blocks` returns blocks in the form of
`radiosity.results.report.content.blocks`, which the HTML page and the PDF both lay out."""

from __future__ import annotations

from radiosity.results.report.blocks import table

#: how the compliance table names each quantity
QUANTITY_NAMES = {
    "E_m": "Maintained illuminance E_m (lx)", "U_o": "Uniformity U_o", "E_z": "Cylindrical illuminance E_z (lx)",
    "U_o_z": "Uniformity of E_z", "modelling": "Modelling E_z / E_h", "UGR_L": "UGR", "R_a": "Colour rendering R_a",
    "E_m_wall": "Walls E_m (lx)", "U_o_wall": "Walls U_o", "E_m_ceiling": "Ceiling E_m (lx)",
    "U_o_ceiling": "Ceiling U_o",
}


def _num(v, spec=".0f"):
    if v is None:
        return "n/a"
    try:
        return f"{float(v):{spec}}"
    except (TypeError, ValueError):
        return str(v)


def _spec(quantity):
    return ".2f" if quantity.startswith("U_o") or quantity == "modelling" else ".1f" if quantity == "UGR_L" else ".0f"


def _required(row) -> str:
    q, r = row["quantity"], row["required"]
    if isinstance(r, list):
        return f"{_num(r[0], '.2f')} .. {_num(r[1], '.2f')}"
    return ("<= " if q == "UGR_L" else ">= ") + _num(r, _spec(q))


def standards_blocks(report: dict) -> list:
    """The standards sections of a report.json (empty where it has none of them)."""
    out = []
    mf = report.get("maintenance_factor") or {}
    details = report.get("maintenance") or {}
    if mf:
        parts = details.get("parts") or {}
        text = (f"Electric light in the maintained state (CIE 97:2005): maintenance factor "
                f"{details.get('factor', 1.0):.4g}" + (
                    " = " + " x ".join(f"{k.upper()} {v:g}" for k, v in parts.items()) if parts else "")
                + "; daylight is not maintained.")
        out += [("h", 2, "Maintenance"), ("p", text),
                table(["Luminaire", "Maintenance factor"], [[k, f"{v:.4g}"] for k, v in mf.items()],
                      "no luminaire in the scene: only self-luminous surfaces are maintained")]
    for task, rows in (report.get("compliance") or {}).items():
        out += [("h", 2, f"EN 12464-1: {task}"),
                table(["Quantity", "Area", "Required", "Computed", "Method", "Result"],
                      [[QUANTITY_NAMES.get(r["quantity"], r["quantity"]), r["area"], _required(r),
                        _num(r["value"], _spec(r["quantity"])), r.get("method") or "-", bool(r["pass"])]
                       for r in rows],
                      "the task area names no requirement (requirements = { E_m, U_o, ... })")]
        notes = [f"{QUANTITY_NAMES.get(r['quantity'], r['quantity'])}: {r['note']}" for r in rows if r.get("note")]
        out += [("p", n) for n in notes]
    out += _ugr_tabular_blocks(report.get("ugr_tabular"))
    em = report.get("emergency")
    if em:
        out += [("h", 2, "Emergency lighting (EN 1838)"),
                ("p", "Direct light of the emergency luminaires only (" + ", ".join(em.get("luminaires", []))
                 + "), reflections not counted.")]
        if em.get("routes"):
            out.append(table(["Escape route", "E_min (lx)", "E_min band (lx)", "E_max (lx)", "max / min", "Result"],
                             [[name, _num(r["E_min"], ".2f"), _num(r["E_min_band"], ".2f"), _num(r["E_max"], ".2f"),
                               _num(r["ratio"], ".1f"), bool(r["pass"])] for name, r in em["routes"].items()],
                             "the scene has no [[escape_routes]]"))
        if em.get("open_areas"):
            out.append(table(["Open area", "Area (m2)", "E_min (lx)", "E_max (lx)", "max / min", "Result"],
                             [[name, _num(r.get("area_m2"), ".1f"), _num(r["E_min"], ".2f"), _num(r["E_max"], ".2f"),
                               _num(r["ratio"], ".1f"), bool(r["pass"])] for name, r in em["open_areas"].items()],
                             "the scene has no [[open_areas]]"))
    mel = report.get("melanopic")
    if mel:
        out += [("h", 2, "Melanopic light (CIE S 026)"),
                table(["Grid", "EDI avg (lx)", "EDI min (lx)", "DER avg", "Threshold (lx)", "Points passing",
                       "Result"],
                      [[name, _num(m["EDI_avg"]), _num(m["EDI_min"]), _num(m["DER_avg"], ".3f"),
                        _num(m.get("threshold")) if "threshold" in m else "none set",
                        (f"{m['points_passing']} of {m['points']}" if "threshold" in m else "no threshold"),
                        (bool(m["pass"]) if "pass" in m else "no threshold")] for name, m in mel.items()],
                      "no grid carries melanopic values")]
    return out


def _ugr_tabular_blocks(tab) -> list:
    """The room's tabular UGR (CIE 190) and each luminaire type's standard UGR table."""
    if not tab:
        return []
    out = [("h", 2, "UGR by the tabular method (CIE 190)")]
    refl = tab.get("room_reflectances") or {}
    used = tab.get("table_reflectances") or {}
    text = (f"Eye at {tab.get('eye_height', 1.2):g} m, luminaire spacing {tab.get('spacing_to_height', 0.25):g} H; "
            "the room's reflectances (ceiling / walls / floor) "
            + "/".join(_num(refl.get(k), ".2f") for k in ("ceiling", "walls", "floor"))
            + (", the nearest table combination " + "/".join(_num(used.get(k), ".1f")
                                                              for k in ("ceiling", "walls", "floor")) if used else "")
            + "; X/H and Y/H interpolated between the table's rooms; the worse of crosswise and endwise.")
    out.append(("p", text))
    rows = []
    for t in tab.get("types", []):
        lines = t.get("sight_lines") or {}
        rated = [v for v in lines.values() if v.get("UGR") is not None]
        worst = max(rated, key=lambda v: v["UGR"]) if rated else {}
        rows.append([t["type"], _num(t.get("H"), ".2f"), _num(worst.get("X_H"), ".2f"), _num(worst.get("Y_H"), ".2f"),
                     _num(t.get("flux"), ".0f"), _num(t.get("flux_correction"), ".2f"), _num(t.get("crosswise"), ".1f"),
                     _num(t.get("endwise"), ".1f"), _num(t.get("UGR"), ".1f")])
    out.append(table(["Luminaire type", "H (m)", "X/H", "Y/H", "Flux (lm)", "Flux correction", "Crosswise",
                      "Endwise", "UGR"], rows, tab.get("note") or "no luminaire type to rate"))
    if tab.get("note"):
        out.append(("p", tab["note"]))
    for name, std in (tab.get("tables") or {}).items():
        combos = ["/".join(f"{100 * x:.0f}" for x in r) for r in std["reflectances"]]
        out.append(("h", 3, f"UGR table: {name} ({_num(std.get('flux'), '.0f')} lm)"))
        for orientation in ("crosswise", "endwise"):
            body = [[f"{x:g}H", f"{y:g}H"] + [_num(v, ".1f") for v in std[orientation][i]]
                    for i, (x, y) in enumerate(std["rooms"])]
            out += [("p", f"Viewed {orientation}; reflectances ceiling/walls/floor (%):"),
                    table(["X", "Y"] + combos, body, "no standard room could be rated")]
    return out
