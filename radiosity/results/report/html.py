"""The report as one self-contained HTML page: images inline (base64 PNG), no external file,
so it opens offline and can be mailed as it is."""

from __future__ import annotations

import base64
import html
import io

import numpy as np

from radiosity.results.report.content import ReportContent

STYLE = """body{font-family:Helvetica,Arial,sans-serif;margin:24px;color:#222}
table{border-collapse:collapse;margin:8px 0 16px}td,th{border:1px solid #bbb;padding:3px 8px;text-align:left}
th{background:#eee}.pass{color:#080;font-weight:bold}.fail{color:#b00;font-weight:bold}
h1{margin-bottom:4px}h2{border-bottom:2px solid #444;padding-bottom:2px;margin-top:28px}"""

#: the page marks on <body> how many of its images the browser decoded (for checks and for
#: anyone who wants to know the page is whole)
LOAD_SCRIPT = """window.addEventListener('load',function(){var im=document.images,n=0;
for(var i=0;i<im.length;i++){if(im[i].complete&&im[i].naturalWidth>0)n++;}
document.body.setAttribute('data-images-loaded',n);document.body.setAttribute('data-images-total',im.length);});"""


def _img(png: bytes, alt: str) -> str:
    from PIL import Image

    w, h = Image.open(io.BytesIO(png)).size
    data = base64.b64encode(png).decode()
    return f'<img alt="{html.escape(alt)}" width="{w}" height="{h}" src="data:image/png;base64,{data}">'


def _table(head, rows) -> str:
    out = ["<table>" + ("<tr>" + "".join(f"<th>{html.escape(str(h))}</th>" for h in head) + "</tr>" if any(head) else "")]
    for r in rows:
        cells = []
        for v in r:
            if v is True or v is False:
                cells.append(f'<td class="{"pass" if v else "fail"}">{"pass" if v else "fail"}</td>')
            else:
                cells.append(f"<td>{html.escape('' if v is None else str(v))}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    return "".join(out) + "</table>"


def render_html(c: ReportContent) -> str:
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(c.title)}</title>",
             f"<style>{STYLE}</style><script>{LOAD_SCRIPT}</script></head><body>",
             f"<h1>{html.escape(c.title)}</h1><p>{html.escape(c.scene_path)}, {c.date}</p>",
             "<h2>Cover</h2>", _table([], c.cover)]
    for n in c.notes:
        parts.append(f"<p><em>{html.escape(n)}</em></p>")
    parts += ["<h2>Luminaire schedule</h2>",
              _table(["Name", "Photometry", "Flux (lm)", "Count of type", "Dimming", "Position (m)"],
                     [[r["name"], r["photometry"], "" if r["flux"] is None else f"{r['flux']:.0f}", r["count"],
                       r["dimming"], r["position"]] for r in c.luminaires])]
    for g in c.grids:
        st = g.stats
        parts += [f"<h2>Grid: {html.escape(g.name)}</h2>", _img(g.plan_png, f"plan of {g.name}"),
                  _table(["E_avg (lx)", "E_min (lx)", "E_max (lx)", "U0", "U1", "Points"],
                         [[f"{st['E_avg']:.0f}", f"{st['E_min']:.0f}", f"{st['E_max']:.0f}", f"{st['U0']:.2f}",
                           f"{st['U1']:.2f}", st["points"]]])]
        if g.requirement:
            parts += ["<h3>EN 12464-1</h3>", _table(["Quantity", "Required", "Computed", "Result"], g.requirement)]
        if g.daylight:
            df = g.daylight_factor
            parts += ["<h3>Daylight factor</h3>",
                      _table(["DF_avg (%)", "DF_min (%)", "DF_max (%)", "DF_median (%)"],
                             [[f"{st.get('DF_avg', df.mean()):.2f}", f"{st.get('DF_min', df.min()):.2f}",
                               f"{st.get('DF_max', df.max()):.2f}", f"{st.get('DF_median', float(np.median(df))):.2f}"]]),
                      "<h3>EN 17037 (minimum level)</h3>", _table(["Target", "Required", "Achieved", "Result"], g.daylight)]
    if c.views:
        parts += ["<h2>Glare</h2>", _table(["View", "UGR", "E_v (lx)", "DGP", "Left out of UGR"],
                                           [[v["name"], _num(v["UGR"], ".1f"), _num(v["E_v"], ".0f"),
                                             _num(v["DGP"], ".2f"), v["left_out"]] for v in c.views])]
    if c.renders:
        parts.append("<h2>Renders</h2>")
        for name, png in c.renders.items():
            parts += [f"<h3>{html.escape(name)}</h3>", _img(png, f"render {name}")]
    parts += ["<h2>Surfaces</h2>", _table(["Surface", "Area (m2)", "E_avg (lx)", "L_avg (cd/m2)"],
                                          [[s["surface"], f"{s['area_m2']:.2f}", f"{s['E_avg']:.0f}", f"{s['L_avg']:.1f}"]
                                           for s in c.surfaces])]
    parts.append("</body></html>")
    return "\n".join(parts)


def _num(v, spec):
    return "" if v is None else f"{float(v):{spec}}"
