"""The walkthrough window: a pyvista Plotter holding the lit mesh, its false-colour twin, the
sensor grids and the camera bookmarks, with keys and widgets for exposure, tone and false colour.

pyvista (VTK) is imported inside the functions, so importing this module never needs it.
"""

from __future__ import annotations

import contextlib
import ctypes.util
import os
import sys

import numpy as np

from radiosity.scene.errors import InputError
from radiosity.results.solution import Solution
from radiosity.results.viewer.camera import default_view, frame_size, vertical_fov, view_basis
from radiosity.results.viewer.display import (FALSE_COLOR_CMAP, TONE_CURVES, auto_exposure,
                                              display_codes, false_color_range)
from radiosity.scene.model import View

#: exposure controls: one key press changes the exposure by this many stops; slider range
EXPOSURE_STEP_STOPS = 1.0 / 3.0
EXPOSURE_RANGE_STOPS = (-8.0, 8.0)
GRID_CMAP = "viridis"
GRID_POINT_SIZE = 12.0
BACKGROUND = (0.1, 0.1, 0.1)
#: multisample anti-aliasing, fixed (a theme or user setting must not change the images)
MULTI_SAMPLES = 4


@contextlib.contextmanager
def offscreen_context(off_screen: bool):
    """Off-screen, render through EGL wherever libEGL exists (unless the user chose a VTK window
    class): VTK would otherwise try X first, which prints a warning without a display and, with
    one, aborts the process (an X error) once this process has made a GL context of its own, as
    the hemicube backend's probe does."""
    key = "VTK_DEFAULT_OPENGL_WINDOW"
    if off_screen and sys.platform.startswith("linux") and key not in os.environ \
            and ctypes.util.find_library("EGL"):
        os.environ[key] = "vtkEGLRenderWindow"
        try:
            yield
        finally:
            os.environ.pop(key, None)
    else:
        yield


def made_gl_context() -> bool:
    """Whether this process may hold a GL context already (moderngl / glcontext imported)."""
    return any(m in sys.modules for m in ("moderngl", "glcontext", "OpenGL.osmesa"))


class Walkthrough:
    """A pyvista Plotter holding the lit mesh, its false-colour twin, the sensor grids, and the
    camera bookmarks; `open_viewer`, `screenshot` and `fly_through` are thin wrappers around it.

    solution : Solution; views : sequence of scene Views (bookmarks 1..9; 0 is the overview)
    grids : list of (name, points (k, 3) metres, illuminance (k,) lux) or None
    exposure : 1 / (cd/m2), None = automatic; tone : one of TONE_CURVES
    up : (3,) scene up for the overview camera (default: the first view's up, else z)
    off_screen : render without a window (screenshots, tests)
    """

    def __init__(self, solution: Solution, *, views=(), grids=None, exposure=None, tone="clip",
                 false_color=False, up=None, window_size=None, off_screen=False):
        import pyvista as pv

        from radiosity.results.polydata import to_polydata

        if tone not in TONE_CURVES:
            raise InputError(None, "tone", f"unknown tone curve '{tone}' (use one of {', '.join(TONE_CURVES)})")
        if exposure is not None and not (np.isfinite(exposure) and exposure > 0):
            raise InputError(None, "--exposure", f"{exposure} is not a positive number")
        self.solution = solution
        self.views = list(views)
        if up is None:
            up = self.views[0].up if self.views else (0.0, 0.0, 1.0)
        self.window_size = frame_size(window_size, self.views[0] if self.views else None)
        self.overview = default_view(solution, up=up, window_size=self.window_size)
        self.base_exposure = float(exposure) if exposure is not None else auto_exposure(solution)
        self.stops = 0.0
        self.tone = tone
        self.false_color = bool(false_color)
        self.current = self.overview

        with offscreen_context(off_screen):
            self.plotter = pl = pv.Plotter(off_screen=off_screen, window_size=list(self.window_size))
        pl.set_background(BACKGROUND)
        pl.enable_anti_aliasing("msaa", multi_samples=MULTI_SAMPLES)

        mesh = to_polydata(solution)
        self._linear = solution.vertex_values(solution.radiosity) / np.pi  # (nv, 3) cd/m2
        self.mesh = mesh.copy(deep=False)
        self.mesh.point_data["display"] = display_codes(self._linear, self.exposure, self.tone)
        self.actor = pl.add_mesh(self.mesh, scalars="display", rgb=True, lighting=False,
                                 culling="back", show_scalar_bar=False, name="solution")

        lo, hi = self.false_color_range = false_color_range(solution)
        fc = mesh.copy(deep=False)
        fc.point_data["false_color"] = np.clip(mesh.point_data["luminance"], lo, hi)
        self.fc_actor = pl.add_mesh(
            fc, scalars="false_color", cmap=FALSE_COLOR_CMAP, clim=(lo, hi), log_scale=True,
            lighting=False, culling="back", name="false_color",
            scalar_bar_args=dict(title="luminance (cd/m2)", vertical=True, position_x=0.84,
                                 position_y=0.1, height=0.7, width=0.08, fmt="%.3g", n_labels=4,
                                 color="white", title_font_size=12, label_font_size=11))
        self.fc_bar = pl.scalar_bars["luminance (cd/m2)"]

        self.grid_actors = []
        self.grid_bar = None
        if grids:
            self._add_grids(grids)
        self._show_mode()
        self.set_view(self.views[0] if self.views else self.overview)

    # -- state --------------------------------------------------------------------------------

    @property
    def exposure(self) -> float:
        return self.base_exposure * 2.0 ** self.stops

    def set_exposure_stops(self, stops: float) -> None:
        """Exposure relative to the initial (automatic or given) one, in stops (EV)."""
        lo, hi = EXPOSURE_RANGE_STOPS
        self.stops = float(np.clip(stops, lo, hi))
        self._recolor()

    def set_tone(self, tone: str) -> None:
        if tone not in TONE_CURVES:
            raise InputError(None, "tone", f"unknown tone curve '{tone}'")
        self.tone = tone
        self._recolor()

    def cycle_tone(self) -> None:
        self.set_tone(TONE_CURVES[(TONE_CURVES.index(self.tone) + 1) % len(TONE_CURVES)])

    def set_false_color(self, on: bool) -> None:
        self.false_color = bool(on)
        self._show_mode()

    def toggle_false_color(self) -> None:
        self.set_false_color(not self.false_color)

    def toggle_grids(self) -> None:
        if self.grid_actors:
            on = not self.grid_actors[0].GetVisibility()
            for a in self.grid_actors:
                a.SetVisibility(on)
            self.grid_bar.SetVisibility(on)

    def set_view(self, view: View) -> None:
        """Put the camera at a scene View (eye, look_at, up, horizontal fov)."""
        pl = self.plotter
        w, h = pl.window_size
        _, _, u = view_basis(view)
        pl.camera_position = [tuple(map(float, view.eye)), tuple(map(float, view.look_at)),
                              tuple(map(float, u))]
        pl.camera.view_angle = vertical_fov(float(view.fov), w / h)
        pl.renderer.ResetCameraClippingRange()
        self.current = view

    def bookmark(self, index: int) -> None:
        """Key 0: the overview; 1..9: the scene's views in order (missing ones are ignored)."""
        if index == 0:
            self.set_view(self.overview)
        elif 1 <= index <= len(self.views):
            self.set_view(self.views[index - 1])

    def image(self) -> np.ndarray:
        """(h, w, 3) uint8, the current frame."""
        self.plotter.render()
        return np.asarray(self.plotter.screenshot(return_img=True))[..., :3].copy()

    def close(self) -> None:
        self.plotter.close()

    # -- internals ----------------------------------------------------------------------------

    def _recolor(self) -> None:
        self.mesh.point_data["display"] = display_codes(self._linear, self.exposure, self.tone)
        self.mesh.Modified()

    def _show_mode(self) -> None:
        self.actor.SetVisibility(not self.false_color)
        self.fc_actor.SetVisibility(self.false_color)
        self.fc_bar.SetVisibility(self.false_color)

    def _add_grids(self, grids) -> None:
        import pyvista as pv

        values = [np.asarray(e, float).ravel() for _, _, e in grids]
        allv = np.concatenate(values) if values else np.zeros(0)
        lo, hi = (float(allv.min()), float(allv.max())) if allv.size else (0.0, 1.0)
        if not hi > lo:
            hi = lo + 1.0
        for (name, points, _), e in zip(grids, values):
            pts = np.asarray(points, float).reshape(-1, 3)
            if len(pts) != len(e):
                raise InputError(None, f"grids.{name}", f"{len(pts)} points but {len(e)} illuminance values")
            if not len(pts):
                continue
            cloud = pv.PolyData(pts)
            cloud.point_data["illuminance"] = e
            first = self.grid_bar is None
            actor = self.plotter.add_mesh(
                cloud, scalars="illuminance", cmap=GRID_CMAP, clim=(lo, hi), style="points",
                point_size=GRID_POINT_SIZE, render_points_as_spheres=True, lighting=False,
                name=f"grid:{name}", show_scalar_bar=first,
                scalar_bar_args=dict(title="illuminance (lx)", vertical=True, position_x=0.02,
                                     position_y=0.1, height=0.7, width=0.08, fmt="%.0f",
                                     n_labels=4, color="white", title_font_size=12,
                                     label_font_size=11))
            if first:
                self.grid_bar = self.plotter.scalar_bars["illuminance (lx)"]
            self.grid_actors.append(actor)

    # -- interactive --------------------------------------------------------------------------

    def key_actions(self) -> dict:
        """{keysym: action} of the interactive window (also what `help_text` lists)."""
        step = EXPOSURE_STEP_STOPS
        keys = {
            "plus": lambda: self.set_exposure_stops(self.stops + step),
            "equal": lambda: self.set_exposure_stops(self.stops + step),
            "bracketright": lambda: self.set_exposure_stops(self.stops + step),
            "minus": lambda: self.set_exposure_stops(self.stops - step),
            "bracketleft": lambda: self.set_exposure_stops(self.stops - step),
            "a": lambda: self.set_exposure_stops(0.0),
            "t": self.cycle_tone,
            "l": self.toggle_false_color,
            "g": self.toggle_grids,
            "r": lambda: self.bookmark(0),
        }
        for i in range(10):
            keys[str(i)] = (lambda i=i: self.bookmark(i))
        return keys

    def help_text(self) -> str:
        names = ", ".join(f"{i} {v.name}" for i, v in enumerate(self.views[:9], start=1))
        lines = ["+ / - or ] / [  exposure +-1/3 EV,  a  automatic exposure",
                 "t  tone curve (clip / reinhard),  l  false-colour luminance",
                 "0 or r  overview" + (f",  {names}" if names else "")]
        if self.grid_actors:
            lines.append("g  sensor grids on / off")
        lines.append("q  quit")
        return "\n".join(lines)

    def status_text(self) -> str:
        mode = "false colour (luminance, cd/m2)" if self.false_color else f"tone {self.tone}"
        return (f"{self.current.name}   exposure {self.exposure:.3g} /(cd/m2) "
                f"({self.stops:+.2f} EV)   {mode}")

    def show(self) -> None:
        """Open the interactive window (blocks until it is closed)."""
        pl = self.plotter
        # VTK's own single-letter keys ('3' stereo, 'w' wireframe, 'f' fly-to, ...) would fire
        # on the same key presses as the bookmarks: drop them; pyvista's key events stay.
        if pl.iren is not None:
            pl.iren.interactor.RemoveObservers("CharEvent")
            for key in ("q", "e"):  # VTK's quit keys went with them
                pl.add_key_event(key, pl.iren.terminate_app)
        for key in ("plus", "minus"):
            pl.clear_events_for_key(key)

        def after(action):
            def run():
                action()
                self._update_overlay()
                pl.render()
            return run

        for key, action in self.key_actions().items():
            pl.add_key_event(key, after(action))
        self._slider = pl.add_slider_widget(
            lambda v: (self.set_exposure_stops(v), self._update_overlay(update_slider=False)),
            rng=list(EXPOSURE_RANGE_STOPS), value=self.stops, title="exposure (EV)",
            pointa=(0.55, 0.92), pointb=(0.95, 0.92), style="modern", fmt="%+.1f",
            interaction_event="always", color="white")
        w, _ = pl.window_size
        self._checkbox = pl.add_checkbox_button_widget(
            lambda on: (self.set_false_color(on), self._update_overlay()), value=self.false_color,
            position=(w - 40, 10), size=30, color_on="orange")
        pl.add_text("false colour (l)", position=(w - 150, 18), font_size=8, color="white",
                    shadow=True, name="checkbox_label")
        pl.add_text(self.help_text(), position="lower_left", font_size=8, color="white",
                    shadow=True, name="help")
        self._update_overlay()
        pl.show(title=f"radiosity: {self.solution.summary.get('name', 'solution')}")

    def _update_overlay(self, *, update_slider=True) -> None:
        pl = self.plotter
        if update_slider and getattr(self, "_slider", None) is not None:
            self._slider.GetRepresentation().SetValue(self.stops)
        if getattr(self, "_checkbox", None) is not None:
            self._checkbox.GetRepresentation().SetState(int(self.false_color))
        pl.add_text(self.status_text(), position="upper_left", font_size=10, color="white",
                    shadow=True, name="status")


def open_viewer(solution: Solution, *, views=(), grids=None, exposure=None, tone="clip",
                false_color=False, up=None, window_size=None, isolate=None) -> None:
    """Open an interactive walkthrough window (needs a display); returns when it is closed.

    views : scene Views, bookmarks on keys 1..9 (0 / r: overview); grids : list of
    (name, points (k, 3) m, illuminance (k,) lx) shown as coloured points (key g);
    exposure : 1/(cd/m2), None = automatic; keys + - ] [ a change it, and so does the slider;
    t cycles the tone curve, l (or the checkbox) toggles false-colour luminance with its bar.
    isolate : run the window in a fresh process (spawned; the arrays travel through a pipe).
    None = only when this process has made a GL context already (a solve that probed the
    hemicube): VTK's on-screen window aborts the process (an X error) beside one.
    """
    kwargs = dict(views=list(views), grids=grids, exposure=exposure, tone=tone,
                  false_color=false_color, up=up, window_size=window_size)
    if isolate is None:
        isolate = made_gl_context()
    if isolate:
        import multiprocessing

        proc = multiprocessing.get_context("spawn").Process(target=_open_viewer_here,
                                                            args=(solution,), kwargs=kwargs)
        proc.start()
        proc.join()
        if proc.exitcode != 0:
            raise RuntimeError(f"the viewer process failed (exit code {proc.exitcode})")
        return
    _open_viewer_here(solution, **kwargs)


def _open_viewer_here(solution, **kwargs) -> None:
    w = Walkthrough(solution, off_screen=False, **kwargs)
    try:
        w.show()
    finally:
        w.close()
