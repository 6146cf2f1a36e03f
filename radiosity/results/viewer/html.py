"""The lit mesh as a self-contained web page (vtk.js), through trame-vtk's serializer."""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np

from radiosity.scene.errors import InputError
from radiosity.results.solution import Solution
from radiosity.results.viewer.camera import default_view, frame_size, vertical_fov, view_basis
from radiosity.results.viewer.display import auto_exposure, display_codes
from radiosity.results.viewer.walkthrough import BACKGROUND, offscreen_context
from radiosity.scene.model import View
from raytrace.atomic import atomic_write


HTML_NEEDS = ("HTML export needs trame-vtk (pip install trame-vtk, or the project's [web] extra); "
              "use .glb for the web")


def export_html(solution: Solution, path, *, view: View | None = None, exposure=None,
                tone="clip", up=None) -> Path:
    """A self-contained web page (vtk.js, no network needed) of the lit mesh with its vertex
    colours, lighting off, opening at ``view`` (or the overview). Written atomically.

    Needs trame-vtk (its vtk.js scene serializer and offline viewer page; no trame server is
    started); without it raises InputError(path, ...) pointing to glTF (.glb) instead.
    """
    path = Path(path)
    try:
        from trame_vtk.modules.vtk.serializers import (SynchronizationContext, extract_array_hash,
                                                       initialize_serializers, reference_id,
                                                       serialize)
        from trame_vtk.tools.vtksz2html import write_html
    except ImportError:
        raise InputError(path, None, HTML_NEEDS) from None
    import pyvista as pv

    from radiosity.results.polydata import to_polydata

    views = [view] if view is not None else []
    size = frame_size(None, view)
    with offscreen_context(True):
        pl = pv.Plotter(off_screen=True, window_size=list(size))
    try:
        pl.set_background(BACKGROUND)
        full = to_polydata(solution)
        mesh = pv.PolyData(full.points.copy(), faces=full.faces.copy())  # only what the page needs
        expo = float(exposure) if exposure is not None else auto_exposure(solution)
        mesh.point_data["display"] = display_codes(solution.vertex_values(solution.radiosity) / np.pi,
                                              expo, tone)
        pl.add_mesh(mesh, scalars="display", rgb=True, lighting=False, culling="back",
                    show_scalar_bar=False)
        cam = views[0] if views else default_view(solution, up=up, window_size=size)
        _, _, u = view_basis(cam)
        pl.camera_position = [tuple(map(float, cam.eye)), tuple(map(float, cam.look_at)),
                              tuple(map(float, u))]
        pl.camera.view_angle = vertical_fov(float(cam.fov), size[0] / size[1])
        pl.render()
        initialize_serializers()
        context = SynchronizationContext()
        rw = pl.render_window
        camera = pl.renderer.GetActiveCamera()
        scene = serialize(None, rw, "1", context, 1)
        scene["extra"] = {"vtkRefId": reference_id(rw), "centerOfRotation": camera.GetFocalPoint(),
                          "camera": reference_id(camera)}
        hashes = {}
        for entry in extract_array_hash(scene):
            h = entry.get("hash")
            hashes[h] = dict(**entry, content=context.get_cached_data_array(h, False))
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w") as z:
            z.writestr("index.json", json.dumps({"hashes": hashes, "scene": scene}),
                       compress_type=zipfile.ZIP_DEFLATED)
    finally:
        pl.close()
    data = buf.getvalue()

    def write(tmp):
        with open(tmp, "w", encoding="utf-8") as fh:
            write_html(data, fh)

    atomic_write(path, write)
    return path
