"""The walkthrough, rendered off-screen (Mesa llvmpipe through EGL in CI, no display): a
screenshot of the Cornell box is not blank, its left wall is red and its right wall green, the
pixel at an element's centroid is that element's luminance through the tone curve; false colour
changes the image; a fly-through writes the frames asked for (and an MP4 of them, or none and
says what to install); the interactive controls act; HTML export embeds the lit mesh."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT
from radiosity.results import viewer
from radiosity.scene.errors import InputError
from radiosity.results.reconstruct import EXTRAPOLATION_MARGIN
from radiosity.results.export import display_colors
from raytrace.optics.colour import LUMINOUS
from raytrace.optics.tonemap import from_srgb8

CORNELL = ROOT / "sample_rooms" / "cornell_box" / "scene.toml"

#: a screenshot is "not blank" when its pixel values spread at least this much (0..255 codes)
MIN_PIXEL_STD = 20.0
#: how much redder (greener) than the other channels the red (green) wall's strip must be
WALL_MARGIN = 40.0
#: the pixel at an element's centroid is the Gouraud interpolation of the tone-mapped colours of
#: its corners (VTK interpolates the 8-bit sRGB codes); it may differ from that by this many codes
#: (rounding, and the gradient over the half pixel between the centroid and the pixel centre)
PIXEL_CODES = 2
#: averaged over a wall, the luminance decoded from those pixels is that decoded from the tone
#: curve of the display's vertex interpolation at those points within this fraction
DECODED_REL = 0.03
#: and that of the wall's elements within this one: the display is smooth where the elements
#: step, and on a wall's outline it extrapolates the falloff into the corner (the top rows of
#: the draft back wall, 0.44-0.55 m, fall from 950 to 250 lux in the converged solution)
WALL_LUMINANCE_REL = 0.3


def _gl_available() -> bool:
    """One off-screen render in a child process: a machine with no GL context at all crashes VTK
    rather than raising, which must not take the test session with it."""
    code = ("import pyvista as pv\n"
            "from radiosity.results.viewer import offscreen_context\n"
            "with offscreen_context(True):\n"
            "    pl = pv.Plotter(off_screen=True, window_size=[16, 16])\n"
            "pl.add_mesh(pv.Sphere())\n"
            "assert pl.screenshot(return_img=True).shape[:2] == (16, 16)\n")
    try:
        return subprocess.run([sys.executable, "-c", code], capture_output=True, cwd=ROOT,
                              timeout=120).returncode == 0
    except subprocess.TimeoutExpired:
        return False


@pytest.fixture(scope="module")
def cornell(tmp_path_factory):
    if not _gl_available():
        pytest.skip("no OpenGL context for off-screen VTK rendering")
    from radiosity.pipeline import scene_settings, solve_scene
    from radiosity.scene.load import load_scene

    mp = pytest.MonkeyPatch()
    mp.setenv("RADIOSITY_CACHE", str(tmp_path_factory.mktemp("cache")))
    try:
        scene = load_scene(CORNELL)
        sol = solve_scene(scene, scene_settings(scene, preset="draft"), workers=1)
    finally:
        mp.undo()
    return scene, sol


def _read(path) -> np.ndarray:
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


@pytest.fixture(scope="module")
def camera_shot(cornell, tmp_path_factory):
    scene, sol = cornell
    path = viewer.screenshot(sol, tmp_path_factory.mktemp("shots") / "camera.png", view=scene.views[0])
    return path, _read(path)


def _closer(view):
    """A second view: a step into the box, looking a little left and down."""
    return dataclasses.replace(view, name="closer", eye=view.eye + np.array([0.0, 0.0, 0.45]),
                               look_at=view.look_at + np.array([0.05, -0.05, 0.0]))


def _srgb_codes(x):
    """The sRGB (IEC 61966-2-1) 8-bit code of display-linear x, written out as the closed form."""
    x = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    return np.round(255 * np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)).astype(int)


def test_viewer_tone_curve_and_export_colours_are_the_closed_form():
    k = 0.01  # display units per cd/m2
    # clip: a grey of 50 cd/m2 shows as linear 0.5 (code 188), 80 cd/m2 as 0.8 (code 231)
    np.testing.assert_array_equal(viewer.display_codes(np.array([[50.0] * 3, [80.0] * 3]), k),
                                  [[188] * 3, [231] * 3])
    colours = np.array([[10.0, 40.0, 90.0], [0.2, 5.0, 300.0]])
    np.testing.assert_array_equal(viewer.display_codes(colours, k), _srgb_codes(colours * k))
    # reinhard (white 4): L (1 + L / 16) / (1 + L) on the luminance, the colour scaled with it
    L = 2.0
    d = L * (1 + L / 16) / (1 + L)
    np.testing.assert_array_equal(viewer.display_codes(np.full(3, L / k), k, "reinhard"), _srgb_codes(np.full(3, d)))
    bright = np.full(3, 2.0 / k)  # twice what the clip curve shows as white
    assert np.all(viewer.display_codes(bright, k) == 255)
    assert np.all(viewer.display_codes(bright, k, "reinhard") < 255)  # highlights keep detail
    with pytest.raises(InputError):
        viewer.display_codes(colours, k, "filmic")


def test_export_colours_of_the_cornell_box_are_the_closed_form(cornell):
    _, sol = cornell
    linear = sol.vertex_values(sol.radiosity) / np.pi
    lum = sol.luminance[~sol.hidden]
    auto = 0.8 / np.percentile(lum, 95)  # the 95th percentile of the visible luminance at 0.8
    assert viewer.auto_exposure(sol) == pytest.approx(auto, rel=1e-12)
    np.testing.assert_array_equal(display_colors(sol)[:, :3], _srgb_codes(linear * auto))
    np.testing.assert_array_equal(display_colors(sol, 0.01)[:, :3], _srgb_codes(linear * 0.01))
    assert np.all(display_colors(sol)[:, 3] == 255)


def test_vertical_fov():
    assert viewer.vertical_fov(39.3, 1.0) == pytest.approx(39.3)
    assert viewer.vertical_fov(90.0, 2.0) == pytest.approx(np.degrees(2 * np.arctan(0.5)))


def test_screenshot_is_not_blank_and_walls_are_coloured(camera_shot, cornell):
    path, img = camera_shot
    scene, _ = cornell
    assert path.is_file() and not list(path.parent.glob(".*.tmp"))
    h, w = img.shape[:2]
    assert (w, h) == tuple(scene.views[0].resolution)
    assert img.std() > MIN_PIXEL_STD
    rows = slice(int(0.3 * h), int(0.7 * h))
    # the camera looks along +z with y up, so the red wall (x = 556 mm) is on the image's left
    left = img[rows, int(0.05 * w):int(0.15 * w)].reshape(-1, 3).mean(axis=0)
    right = img[rows, int(0.85 * w):int(0.95 * w)].reshape(-1, 3).mean(axis=0)
    assert left[0] > left[1] + WALL_MARGIN and left[0] > left[2] + WALL_MARGIN, left
    assert right[1] > right[0] + WALL_MARGIN and right[1] > right[2] + WALL_MARGIN, right


def _neighbours(sol, e):
    """Elements sharing a vertex with element e (itself included)."""
    corners = sol.elem_corners
    mine = corners[e][corners[e] >= 0]
    return np.flatnonzero(np.isin(corners, mine).any(axis=1) & ~sol.hidden)


def _project(view, points, window_size):
    """Pixel positions of world points seen by ``view`` (pinhole, horizontal fov), as the
    viewer's camera should place them: (k, 2) float (column, row), row 0 at the top and pixel
    centres at integers, and (k,) depth along the view direction (metres; <= 0 behind)."""
    w, h = window_size
    f, r, u = viewer.view_basis(view)
    d = np.asarray(points, dtype=np.float64) - view.eye
    z = d @ f
    tx = np.tan(np.radians(view.fov) / 2.0)
    ty = np.tan(np.radians(viewer.vertical_fov(view.fov, w / h)) / 2.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        nx = (d @ r) / (z * tx)
        ny = (d @ u) / (z * ty)
    return np.stack([(nx + 1.0) / 2.0 * w - 0.5, (1.0 - ny) / 2.0 * h - 0.5], axis=-1), z


def test_pixel_at_a_centroid_is_the_tone_curve_of_its_luminance(cornell, tmp_path):
    scene, sol = cornell
    size = (480, 320)  # not square: the horizontal fov of the view must survive VTK's vertical one
    img = _read(viewer.screenshot(sol, tmp_path / "wide.png", view=scene.views[0], window_size=size))
    assert img.shape[:2] == (size[1], size[0])
    surface = {n: i for i, n in enumerate(sol.summary["surfaces"])}
    walls = {"back": [surface["back wall"]],
             "red": [surface["left wall (red) a"], surface["left wall (red) b"]],
             "green": [surface["right wall (green)"]]}
    c = sol.centroid
    # elements no block can hide from this camera: the back wall above the tall block, the side
    # walls above the short block
    visible = ~sol.hidden & (((sol.surface_id == surface["back wall"]) & (c[:, 1] > 0.40))
                             | (np.isin(sol.surface_id, walls["red"] + walls["green"]) & (c[:, 1] > 0.20)))
    pix, depth = _project(scene.views[0], c, size)
    col, row = np.rint(pix[:, 0]).astype(int), np.rint(pix[:, 1]).astype(int)
    inside = (depth > 0) & (col >= 2) & (col < size[0] - 2) & (row >= 2) & (row < size[1] - 2)
    chosen = np.flatnonzero(visible & inside)
    assert len(chosen) >= 20
    exposure = viewer.auto_exposure(sol)
    linear = sol.radiosity / np.pi
    vertex = viewer.display_codes(sol.vertex_values(sol.radiosity) / np.pi, exposure).astype(float)
    got = np.zeros((len(c), 3), int)
    got[chosen] = img[row[chosen], col[chosen]]
    for e in chosen:
        corners = sol.elem_corners[e]
        # VTK draws a quad as the triangles (0, 1, 2), (0, 2, 3): the centroid of these
        # parallelograms lies on the diagonal 0-2; a triangle's centroid weighs its corners 1/3 each
        at = corners[[0, 2]] if corners[3] >= 0 else corners[:3]
        expected = vertex[at].mean(axis=0)
        assert np.all(np.abs(got[e] - expected) <= PIXEL_CODES), (e, got[e], expected)
        # and so within the tone curve of the elements around it, widened on a wall's outline
        # by the extrapolation its vertices may take there (radiosity.results.reconstruct)
        near = np.unique(np.concatenate([_neighbours(sol, n) for n in _neighbours(sol, e)]))
        lo, hi = linear[near].min(axis=0), linear[near].max(axis=0)
        margin = EXTRAPOLATION_MARGIN * (hi - lo)
        lo = viewer.display_codes(np.maximum(lo - margin, 0.0), exposure).astype(int)
        hi = viewer.display_codes(hi + margin, exposure).astype(int)
        assert np.all(got[e] >= lo - PIXEL_CODES) and np.all(got[e] <= hi + PIXEL_CODES), (e, got[e], lo, hi)
    assert np.all(got[chosen] < 250)  # nothing clipped: the luminance comes back through the curve
    pixel_lum = (from_srgb8(got) @ LUMINOUS) / exposure
    for name, ids in walls.items():
        sel = chosen[np.isin(sol.surface_id[chosen], ids)]
        assert len(sel) >= 5, name
        shown = np.array([(vertex[sol.elem_corners[e][[0, 2]]] if sol.elem_corners[e][3] >= 0
                           else vertex[sol.elem_corners[e][:3]]).mean(axis=0) for e in sel])
        shown = (from_srgb8(np.rint(shown)) @ LUMINOUS) / exposure
        seen = np.average(pixel_lum[sel], weights=sol.area[sel])
        assert seen == pytest.approx(np.average(shown, weights=sol.area[sel]), rel=DECODED_REL), name
        wall = np.average(sol.luminance[sel], weights=sol.area[sel])
        assert seen == pytest.approx(wall, rel=WALL_LUMINANCE_REL), name


def test_false_colour_differs(cornell, camera_shot, tmp_path):
    scene, sol = cornell
    fc = _read(viewer.screenshot(sol, tmp_path / "fc.png", view=scene.views[0], false_color=True))
    _, true = camera_shot
    assert fc.shape == true.shape
    assert np.abs(fc.astype(int) - true.astype(int)).mean() > 10


def test_fly_through_writes_the_frames(cornell, camera_shot, tmp_path):
    scene, sol = cornell
    out = tmp_path / "fly"
    out.mkdir()
    (out / "frame_0007.png").write_bytes(b"stale")  # from an earlier, longer run
    frames = viewer.fly_through(sol, [scene.views[0], _closer(scene.views[0])], 5, out)
    assert [p.name for p in frames] == [f"frame_{k:04d}.png" for k in range(5)]
    assert sorted(p.name for p in out.glob("frame_*.png")) == [p.name for p in frames]
    images = [_read(p) for p in frames]
    assert all(im.shape == camera_shot[1].shape for im in images)
    # the first frame is the first view; then the camera moves
    assert np.abs(images[0].astype(int) - camera_shot[1].astype(int)).mean() < 1.0
    assert all(np.abs(a.astype(int) - b.astype(int)).mean() > 1.0 for a, b in zip(images, images[1:]))


def _without_video_modules(monkeypatch):
    """Make `import imageio` / `import imageio_ffmpeg` fail as on a machine without them."""
    for name in ("imageio", "imageio.v2", "imageio_ffmpeg"):
        monkeypatch.setitem(sys.modules, name, None)


def test_without_imageio_ffmpeg_no_mp4_and_the_reason_names_what_to_install(cornell, tmp_path, monkeypatch):
    scene, sol = cornell
    _without_video_modules(monkeypatch)
    assert viewer.video_support() == ("no MP4: needs imageio and imageio-ffmpeg "
                                      "(ModuleNotFoundError: import of imageio.v2 halted; None in sys.modules)")
    out = tmp_path / "fly"
    frames = viewer.fly_through(sol, [scene.views[0], _closer(scene.views[0])], 3, out)
    assert len(frames) == 3 and all(p.is_file() for p in frames)
    assert not (out / viewer.VIDEO_NAME).exists()
    assert not list(out.glob(".*tmp*"))  # no half-written video left behind


def test_fly_through_mp4_holds_the_frames(cornell, tmp_path):
    """With imageio-ffmpeg installed (the [video] extra), the MP4 decodes to the frames asked
    for, each of the PNGs' size, and its first frame is the first PNG (within the codec's loss)."""
    pytest.importorskip("imageio_ffmpeg", reason="the MP4 needs the [video] extra (imageio-ffmpeg)")
    import imageio.v2 as imageio

    scene, sol = cornell
    assert viewer.video_support() is None
    out = tmp_path / "fly"
    frames = viewer.fly_through(sol, [scene.views[0], _closer(scene.views[0])], 6, out, fps=12.0)
    video = out / viewer.VIDEO_NAME
    assert video.is_file()
    decoded = [np.asarray(f) for f in imageio.get_reader(video, format="FFMPEG")]
    assert len(decoded) == len(frames) == 6
    first = _read(frames[0])
    h, w = first.shape[:2]
    assert all(f.shape[0] >= h and f.shape[1] >= w for f in decoded)
    assert np.abs(decoded[0][:h, :w].astype(int) - first.astype(int)).mean() < 8.0


def test_camera_path_is_smooth_and_passes_through_the_views(cornell):
    scene, _ = cornell
    a = scene.views[0]
    b = _closer(a)
    c = dataclasses.replace(a, name="turn", eye=b.eye + [0.1, 0.05, 0.1], look_at=[0.0, 0.2, 0.5],
                            up=[0.1, 1.0, 0.0], fov=50.0)
    path = viewer.camera_path([a, b, b, c], 41)  # a repeated view is skipped, not a kink
    assert len(path) == 41
    assert np.allclose(path[0].eye, a.eye) and np.allclose(path[-1].eye, c.eye)
    assert np.allclose(path[-1].look_at, c.look_at) and path[-1].fov == pytest.approx(50.0)
    assert any(np.allclose(p.eye, b.eye, atol=0.02) for p in path)
    for p in path:
        d = (p.look_at - p.eye) / np.linalg.norm(p.look_at - p.eye)
        assert np.linalg.norm(p.up) == pytest.approx(1.0) and abs(p.up @ d) < 1e-9
    steps = np.linalg.norm(np.diff([p.eye for p in path], axis=0), axis=1)
    assert steps.max() < 4 * np.median(steps)  # about constant speed
    assert len(viewer.camera_path([a], 3)) == 3
    with pytest.raises(InputError):
        viewer.camera_path([a, b], 0)
    with pytest.raises(InputError):
        viewer.camera_path([], 5)


def test_walkthrough_controls(cornell):
    """What the keys of the interactive window do, on an off-screen plotter."""
    scene, sol = cornell
    a, b = scene.views[0], _closer(scene.views[0])
    pts = np.array([[x, 0.3, z] for x in (0.2, 0.3, 0.4) for z in (0.1, 0.2)])
    grids = [("test", pts, np.linspace(10, 200, len(pts)))]
    w = viewer.Walkthrough(sol, views=[a, b], grids=grids, off_screen=True, window_size=(200, 200))
    try:
        keys = w.key_actions()
        base = w.image()
        keys["plus"]()
        assert w.exposure == pytest.approx(viewer.auto_exposure(sol) * 2 ** viewer.EXPOSURE_STEP_STOPS)
        assert w.image().mean() > base.mean()
        keys["a"]()
        assert np.array_equal(w.image(), base)
        keys["g"]()
        no_grid = w.image()
        assert not np.array_equal(no_grid, base)
        keys["g"]()
        keys["t"]()
        assert w.tone == "reinhard" and not np.array_equal(w.image(), base)
        keys["t"]()
        keys["l"]()
        assert w.false_color and not np.array_equal(w.image(), base)
        keys["l"]()
        keys["2"]()
        assert w.current is b and not np.array_equal(w.image(), base)
        keys["9"]()  # no ninth view: nothing happens
        assert w.current is b
        keys["0"]()
        assert w.current is w.overview
        keys["1"]()
        assert np.array_equal(w.image(), base)
        assert "2 closer" in w.help_text() and "EV" in w.status_text()
    finally:
        w.close()


def test_overview_sees_the_room(cornell, tmp_path):
    scene, sol = cornell
    img = _read(viewer.screenshot(sol, tmp_path / "overview.png", up=scene.up, window_size=(256, 192)))
    assert img.shape == (192, 256, 3) and img.std() > MIN_PIXEL_STD


def test_bad_input(cornell, tmp_path):
    scene, sol = cornell
    with pytest.raises(InputError, match="exposure"):
        viewer.screenshot(sol, tmp_path / "x.png", exposure=0.0)
    with pytest.raises(InputError, match="frames"):
        viewer.fly_through(sol, scene.views, 0, tmp_path / "fly")
    assert not (tmp_path / "x.png").exists()


def _page_arrays(text: str):
    """The vtk.js scene embedded in a page written by `export_html`: (scene dict, arrays by
    type: 'Float64Array' points, 'Int32Array' cells, 'Uint8Array' colours)."""
    import base64
    import io
    import json
    import re
    import zipfile

    b64 = re.search(r'const base64Str = "([^"]+)"', text).group(1)
    index = json.loads(zipfile.ZipFile(io.BytesIO(base64.b64decode(b64))).read("index.json"))
    kinds = {"Float64Array": np.float64, "Int32Array": np.int32, "Uint8Array": np.uint8}
    arrays = {e["type"]: np.frombuffer(base64.b64decode(e["content"]), dtype=kinds[e["type"]])
              for e in index["hashes"].values() if e["type"] in kinds}
    return index["scene"], arrays


def _find(node, kind):
    if isinstance(node, dict):
        if node.get("type") == kind:
            yield node
        for v in node.values():
            yield from _find(v, kind)
    elif isinstance(node, list):
        for v in node:
            yield from _find(v, kind)


def test_export_html_page_holds_the_lit_mesh(cornell, tmp_path):
    """trame-vtk comes with [dev], so the page must be written; it embeds the solution's mesh
    (every vertex of `to_polydata`), the tone-mapped vertex colours of its luminance, lighting
    off, and the camera of the view asked for."""
    from radiosity.results.polydata import to_polydata

    scene, sol = cornell
    path = tmp_path / "room.html"
    assert viewer.export_html(sol, path, view=scene.views[0]) == path
    text = path.read_text()
    assert "<html" in text.lower() and "OfflineLocalView.load" in text
    tree, arrays = _page_arrays(text)
    points = to_polydata(sol).points
    np.testing.assert_allclose(arrays["Float64Array"].reshape(-1, 3), points, rtol=0, atol=1e-9)
    colours = arrays["Uint8Array"].reshape(-1, 3)
    # the closed form: clip, then the sRGB encoding, of the exposed vertex luminance
    x = np.clip(sol.vertex_values(sol.radiosity) / np.pi * viewer.auto_exposure(sol), 0.0, 1.0)
    want = np.round(255 * np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055))
    assert colours.shape == (len(points), 3)
    assert np.abs(colours.astype(int) - np.asarray(want).astype(int)).max() <= 1
    assert colours.max() > 100  # lit, not black
    (camera,) = list(_find(tree, "vtkOpenGLCamera"))
    np.testing.assert_allclose(camera["properties"]["position"], scene.views[0].eye, atol=1e-9)
    np.testing.assert_allclose(camera["properties"]["focalPoint"], scene.views[0].look_at, atol=1e-9)
    (prop,) = list(_find(tree, "vtkOpenGLProperty"))
    assert prop["properties"]["lighting"] == 0


def test_export_html_without_trame_names_what_to_install(cornell, tmp_path, monkeypatch):
    scene, sol = cornell
    for name in ("trame_vtk", "trame_vtk.modules.vtk.serializers", "trame_vtk.tools.vtksz2html"):
        monkeypatch.setitem(sys.modules, name, None)
    path = tmp_path / "room.html"
    with pytest.raises(InputError) as info:
        viewer.export_html(sol, path, view=scene.views[0])
    assert str(path) in str(info.value) and viewer.HTML_NEEDS in str(info.value)
    assert not path.exists()
