"""The report as a PDF, by fpdf2: pure Python (no system libraries, unlike weasyprint's Pango
and cairo), maintained, with tables and PNG images; the same content as the HTML page."""

from __future__ import annotations

import io

import numpy as np

from radiosity.results.report.content import ReportContent


def _latin(text) -> str:
    """fpdf2's core fonts are Latin-1: anything else is replaced."""
    return str(text).encode("latin-1", "replace").decode("latin-1")


def render_pdf(c: ReportContent) -> bytes:
    from fpdf import FPDF

    pdf = FPDF(format="A4")
    pdf.set_auto_page_break(auto=True, margin=15)
    pdf.add_page()
    pdf.set_font("helvetica", "B", 18)
    pdf.multi_cell(0, 9, _latin(c.title), new_x="LMARGIN", new_y="NEXT")
    pdf.set_font("helvetica", "", 9)
    pdf.multi_cell(0, 5, _latin(f"{c.scene_path}, {c.date}"), new_x="LMARGIN", new_y="NEXT")

    def heading(text, size=14):
        pdf.ln(3)
        pdf.set_font("helvetica", "B", size)
        pdf.multi_cell(0, 7, _latin(text), new_x="LMARGIN", new_y="NEXT")
        pdf.set_font("helvetica", "", 9)

    def table(head, rows):
        with pdf.table(text_align="LEFT", line_height=5, first_row_as_headings=bool(head)) as t:
            if head:
                r = t.row()
                for h in head:
                    r.cell(_latin(h))
            for row in rows:
                r = t.row()
                for v in row:
                    r.cell(_latin("pass" if v is True else "fail" if v is False else ("" if v is None else v)))
        pdf.ln(2)

    def image(png):
        from PIL import Image

        w, h = Image.open(io.BytesIO(png)).size
        width = min(170.0, pdf.epw)
        if pdf.get_y() + width * h / w > pdf.h - 20:
            pdf.add_page()
        pdf.image(io.BytesIO(png), w=width)
        pdf.ln(2)

    heading("Cover")
    table([], [(a, b) for a, b in c.cover])
    for n in c.notes:
        pdf.multi_cell(0, 5, _latin(n), new_x="LMARGIN", new_y="NEXT")
    heading("Luminaire schedule")
    table(["Name", "Photometry", "Flux (lm)", "Count of type", "Dimming", "Position (m)"],
          [[r["name"], r["photometry"], "" if r["flux"] is None else f"{r['flux']:.0f}", str(r["count"]),
            r["dimming"], r["position"]] for r in c.luminaires])
    for g in c.grids:
        st = g.stats
        heading(f"Grid: {g.name}")
        image(g.plan_png)
        table(["E_avg (lx)", "E_min (lx)", "E_max (lx)", "U0", "U1", "Points"],
              [[f"{st['E_avg']:.0f}", f"{st['E_min']:.0f}", f"{st['E_max']:.0f}", f"{st['U0']:.2f}",
                f"{st['U1']:.2f}", str(st["points"])]])
        if g.requirement:
            heading("EN 12464-1", 11)
            table(["Quantity", "Required", "Computed", "Result"], g.requirement)
        if g.daylight:
            df = g.daylight_factor
            heading("Daylight factor", 11)
            table(["DF_avg (%)", "DF_min (%)", "DF_max (%)", "DF_median (%)"],
                  [[f"{st.get('DF_avg', df.mean()):.2f}", f"{st.get('DF_min', df.min()):.2f}",
                    f"{st.get('DF_max', df.max()):.2f}", f"{st.get('DF_median', float(np.median(df))):.2f}"]])
            heading("EN 17037 (minimum level)", 11)
            table(["Target", "Required", "Achieved", "Result"], g.daylight)
    if c.views:
        heading("Glare")
        table(["View", "UGR", "E_v (lx)", "DGP", "Left out of UGR"],
              [[v["name"], "" if v["UGR"] is None else f"{v['UGR']:.1f}", "" if v["E_v"] is None else f"{v['E_v']:.0f}",
                "" if v["DGP"] is None else f"{v['DGP']:.2f}", v["left_out"]] for v in c.views])
    if c.renders:
        heading("Renders")
        for name, png in c.renders.items():
            pdf.multi_cell(0, 5, _latin(name), new_x="LMARGIN", new_y="NEXT")
            image(png)
    heading("Surfaces")
    table(["Surface", "Area (m2)", "E_avg (lx)", "L_avg (cd/m2)"],
          [[s["surface"], f"{s['area_m2']:.2f}", f"{s['E_avg']:.0f}", f"{s['L_avg']:.1f}"] for s in c.surfaces])
    return bytes(pdf.output())
