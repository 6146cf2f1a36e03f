"""The lighting report a designer hands a client: `write_report_file(OUT, FILE)` writes
FILE.html (self-contained) or FILE.pdf from one content (`content.gather`)."""

from __future__ import annotations

from pathlib import Path

from radiosity.scene.errors import InputError


def write_report_file(out_dir, target) -> Path:
    """Write the report of analyzed folder ``out_dir`` to ``target`` (.html or .pdf), atomically."""
    from raytrace.atomic import atomic_write

    target = Path(target)
    suffix = target.suffix.lower()
    if suffix not in (".html", ".pdf"):
        raise InputError(target, None, "the report is written as .html or .pdf")
    from radiosity.results.report.content import gather

    content = gather(out_dir)
    if suffix == ".html":
        from radiosity.results.report.html import render_html

        data = render_html(content).encode("utf-8")
    else:
        from radiosity.results.report.pdf import render_pdf

        data = render_pdf(content)
    target.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(target, lambda tmp: Path(tmp).write_bytes(data))
    return target
