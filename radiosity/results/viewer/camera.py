"""Cameras of the walkthrough: a scene `View`'s frame size and basis, the overview camera, and
the smooth camera path of a fly-through."""

from __future__ import annotations

import dataclasses

import numpy as np

from radiosity.scene.errors import InputError
from radiosity.results.solution import Solution
from radiosity.scene.model import View

#: window when neither the call nor the view gives a resolution; fov of the overview camera
DEFAULT_WINDOW = (1024, 768)
DEFAULT_FOV = 60.0


def vertical_fov(fov_horizontal: float, aspect: float) -> float:
    """Vertical field of view (degrees) of a pinhole with the given horizontal one and aspect
    ratio width / height (VTK's ``view_angle`` is vertical, a scene View's ``fov`` horizontal)."""
    half = np.radians(fov_horizontal) / 2.0
    return float(np.degrees(2.0 * np.arctan(np.tan(half) / aspect)))


def frame_size(window_size, view: View | None) -> tuple[int, int]:
    """(width, height) pixels: ``window_size`` if given, else the view's resolution, else
    DEFAULT_WINDOW; InputError for a size below one pixel."""
    if window_size is not None:
        w, h = (int(v) for v in window_size)
    elif view is not None and view.resolution:
        w, h = (int(v) for v in view.resolution)
    else:
        w, h = DEFAULT_WINDOW
    if w < 1 or h < 1:
        raise InputError(None, "window_size", f"{w} x {h} is not a window size")
    return w, h


def default_view(sol: Solution, *, up=None, window_size=None) -> View:
    """An overview camera: from above a corner of the bounding box, looking at its centre, far
    enough for the whole box to fit (a closed room is seen into, its near walls being culled).

    up : (3,) the scene's up direction (default z)."""
    up = _unit(np.asarray((0.0, 0.0, 1.0) if up is None else up, dtype=np.float64))
    lo, hi = sol.vertices.min(axis=0), sol.vertices.max(axis=0)
    centre = (lo + hi) / 2.0
    radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-6)
    # two horizontal directions: the world axis least aligned with up, made orthogonal to it
    axis = np.eye(3)[int(np.argmin(np.abs(up)))]
    h1 = _unit(axis - up * (axis @ up))
    h2 = np.cross(up, h1)
    direction = _unit(-1.0 * h1 - 1.3 * h2 + 1.0 * up)
    w, h = frame_size(window_size, None)
    half = np.radians(min(DEFAULT_FOV, vertical_fov(DEFAULT_FOV, w / h))) / 2.0
    dist = 1.05 * radius / np.sin(half)
    return View(name="overview", eye=centre + direction * dist, look_at=centre, up=up,
                fov=DEFAULT_FOV, resolution=(w, h), aperture=0.0, focus_distance=float(dist),
                samples=1)


def view_basis(view: View):
    """(forward, right, up) unit (3,) vectors of a view's camera."""
    f = _unit(np.asarray(view.look_at, float) - np.asarray(view.eye, float))
    r = _unit(np.cross(f, np.asarray(view.up, float)))
    return f, r, np.cross(r, f)


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v)
    if not n > 0:
        raise InputError(None, "view", "a camera direction or up vector has zero length")
    return v / n


def camera_path(views, frames: int) -> list[View]:
    """``frames`` cameras along a smooth path through ``views``, in order.

    eye and look_at follow a natural cubic spline (scipy CubicSpline) over the cumulative path
    length (eye and look_at displacement; turning in place counts through the view distance), so
    the camera moves at about constant speed and passes exactly through every view; up follows
    the same spline and is made unit and orthogonal to the view direction; fov is interpolated
    linearly. The first and last frames are the first and last views.
    """
    from scipy.interpolate import CubicSpline

    views = list(views)
    if not views:
        raise InputError(None, "--path", "a fly-through needs at least one view")
    if int(frames) < 1:
        raise InputError(None, "--frames", f"{frames} frames: need at least 1")
    frames = int(frames)
    eye = np.array([v.eye for v in views], dtype=np.float64)
    look = np.array([v.look_at for v in views], dtype=np.float64)
    up = np.array([_unit(np.asarray(v.up, float)) for v in views])
    fov = np.array([float(v.fov) for v in views])
    scale = max(float(np.linalg.norm(look - eye, axis=1).max()), 1e-9)
    seg = (np.linalg.norm(np.diff(eye, axis=0), axis=1) + np.linalg.norm(np.diff(look, axis=0), axis=1)
           + scale * (np.linalg.norm(np.diff(up, axis=0), axis=1) + np.radians(np.abs(np.diff(fov)))))
    keep = np.concatenate([[True], seg > 1e-12 * scale])  # drop repeated views
    eye, look, up, fov = eye[keep], look[keep], up[keep], fov[keep]
    s = np.concatenate([[0.0], np.cumsum(seg[keep[1:]])])
    base = views[0]
    if len(s) == 1:
        t = np.zeros(frames)
        E, L, U, F = (np.repeat(a[:1], frames, axis=0) for a in (eye, look, up, fov))
    else:
        t = np.linspace(0.0, s[-1], frames)
        E = CubicSpline(s, eye, bc_type="natural")(t)
        L = CubicSpline(s, look, bc_type="natural")(t)
        U = CubicSpline(s, up, bc_type="natural")(t)
        F = np.interp(t, s, fov)
        E[0], L[0], U[0] = eye[0], look[0], up[0]  # exact ends, whatever the rounding
        E[-1], L[-1], U[-1] = eye[-1], look[-1], up[-1]
    out = []
    prev_up = up[0]
    for k in range(frames):
        d = L[k] - E[k]
        if not np.linalg.norm(d) > 0:
            raise InputError(None, "--path", "the interpolated camera's eye meets its look_at")
        d = d / np.linalg.norm(d)
        u = U[k] - d * (U[k] @ d)
        u = u / np.linalg.norm(u) if np.linalg.norm(u) > 1e-9 else prev_up
        prev_up = u
        out.append(dataclasses.replace(base, name=f"{base.name}+{k}", eye=E[k], look_at=L[k], up=u,
                                       fov=float(F[k])))
    return out
