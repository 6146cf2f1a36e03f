"""The thin-lens camera and the shutter of the ray-tracing pass.

Image coordinates: pixel (x, y) with x to the right and y down; the continuous position
``(x + 0.5, y + 0.5)`` is the centre of pixel (x, y), the image spans ``[0, W) x [0, H)``.
The field of view is horizontal. World lengths are metres.

Thin lens (Cook, Porter and Carpenter 1984; Potmesil and Chakravarty 1981): a primary ray starts
at a point of the lens disk (radius ``aperture`` around the eye, in the plane spanned by the
camera's right and up vectors) and passes through the point its image position maps to on the
focal plane, the plane perpendicular to the view axis at ``focus_distance``. Points on the focal
plane are sharp; a point at depth ``d`` (along the view axis) is spread over a disk whose radius,
measured on the focal plane, is ``aperture * |d - f| / d`` (the circle of confusion projected to
the focal plane; in pixels divide by `Camera.pixel_size_at` ``(f)``). ``aperture = 0`` is a
pinhole.

Angular fisheye (``projection="angular"``, Radiance's ``-vta``): the angle of a ray from the
view axis grows linearly with the distance of its image position from the image centre,
theta = (r / (W / 2)) * fov / 2, with r in pixels and the same angular scale vertically, so a
square image with ``fov = 180`` holds the whole hemisphere in front of the eye in the inscribed
circle (the corners look behind the eye; `Camera.inside` tells the pixels of the circle).
Direction = cos(theta) forward + sin(theta) (cos(phi) right + sin(phi) up), phi the polar angle
of the image position (x right, y up on screen). It is always a pinhole (no lens).
`Camera.pixel_solid_angles` gives each pixel's solid angle (the spherical quadrilateral of its
corner directions), for any projection.

Shutter: a sample's time is drawn from the shutter function over ``[open, close]``: ``box``
(uniform) or ``gaussian`` (a normal centred on the interval with sigma = width / 6, truncated to
the interval). A moving surface is displaced by ``motion * time`` (see `raytrace.integrator`).

This module never imports `radiosity`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from raytrace.optics.frame import look_at_basis
from raytrace.sampling import disk_point
from raytrace.spherical import solid_angles

SHUTTER_FUNCTIONS = ("box", "gaussian")
PROJECTIONS = ("perspective", "angular")
#: the gaussian shutter's sigma is the interval width divided by this (so +-3 sigma fills it)
GAUSSIAN_SHUTTER_SIGMAS = 6.0


@numba.njit(cache=True, nogil=True)
def camera_ray(params, x, y, lu, lv):  # pragma: no cover - compiled
    """One primary ray. params : (18,) or (19,) float64 from `Camera.params`; (x, y) the image
    position in pixels; (lu, lv) the lens sample. Returns ox, oy, oz, dx, dy, dz (unit direction)."""
    # params: eye 0:3, forward 3:6, right 6:9, up 9:12, tx, ty, width, height, aperture, focus,
    # [projection: 0 perspective, 1 angular fisheye, whose tx, ty are half angles in radians]
    if params.shape[0] > 18 and params[18] > 0.5:
        ax = (2.0 * x / params[14] - 1.0) * params[12]
        ay = (1.0 - 2.0 * y / params[15]) * params[13]
        theta = np.sqrt(ax * ax + ay * ay)
        c = np.cos(theta)
        k = np.sin(theta) / theta if theta > 1e-12 else 1.0
        dx = c * params[3] + k * (ax * params[6] + ay * params[9])
        dy = c * params[4] + k * (ax * params[7] + ay * params[10])
        dz = c * params[5] + k * (ax * params[8] + ay * params[11])
        ln = np.sqrt(dx * dx + dy * dy + dz * dz)
        return params[0], params[1], params[2], dx / ln, dy / ln, dz / ln
    sx = (2.0 * x / params[14] - 1.0) * params[12]
    sy = (1.0 - 2.0 * y / params[15]) * params[13]
    dx = params[3] + sx * params[6] + sy * params[9]
    dy = params[4] + sx * params[7] + sy * params[10]
    dz = params[5] + sx * params[8] + sy * params[11]
    ox, oy, oz = params[0], params[1], params[2]
    if params[16] > 0.0 and params[17] > 0.0:
        a, b = disk_point(lu, lv)
        a *= params[16]
        b *= params[16]
        lx = a * params[6] + b * params[9]
        ly = a * params[7] + b * params[10]
        lz = a * params[8] + b * params[11]
        f = params[17]
        dx, dy, dz = f * dx - lx, f * dy - ly, f * dz - lz  # focal-plane point minus lens point
        ox, oy, oz = ox + lx, oy + ly, oz + lz
    ln = np.sqrt(dx * dx + dy * dy + dz * dz)
    return ox, oy, oz, dx / ln, dy / ln, dz / ln


@numba.njit(cache=True, nogil=True)
def _rays_kernel(params, xy, lens, o, d):  # pragma: no cover - compiled
    for i in range(xy.shape[0]):
        o[i, 0], o[i, 1], o[i, 2], d[i, 0], d[i, 1], d[i, 2] = camera_ray(
            params, xy[i, 0], xy[i, 1], lens[i, 0], lens[i, 1])


@dataclass(frozen=True)
class Camera:
    """A thin-lens perspective camera with a shutter.

    eye, look_at, up : (3,) float64, metres (up need not be perpendicular to the view)
    fov : float, degrees, horizontal field of view (0 < fov < 180; angular: 0 < fov <= 360)
    resolution : (width, height) pixels
    aperture : float, metres, lens radius (0 = pinhole)
    focus_distance : float, metres along the view axis to the sharp plane (<= 0: pinhole)
    shutter_open, shutter_close : float, the shutter interval (scene time units; surfaces move by
        ``motion * time``), open <= close
    shutter_function : "box" | "gaussian"
    projection : "perspective" (a thin lens) or "angular" (an angular fisheye, Radiance's -vta;
        see the module docstring)
    """

    eye: np.ndarray
    look_at: np.ndarray
    up: np.ndarray
    fov: float
    resolution: tuple
    aperture: float = 0.0
    focus_distance: float = 1.0
    shutter_open: float = 0.0
    shutter_close: float = 1.0
    shutter_function: str = "box"
    projection: str = "perspective"

    def __post_init__(self):
        eye = np.asarray(self.eye, dtype=np.float64)
        look = np.asarray(self.look_at, dtype=np.float64)
        up = np.asarray(self.up, dtype=np.float64)
        if not np.linalg.norm(look - eye) > 0:
            raise ValueError("look_at must differ from eye")
        forward, right, true_up = look_at_basis(look - eye, up)  # ValueError where up is parallel
        w, h = (int(v) for v in self.resolution)
        if w < 1 or h < 1:
            raise ValueError(f"resolution must be positive, got {self.resolution}")
        if self.projection not in PROJECTIONS:
            raise ValueError(f"projection must be one of {PROJECTIONS}, got {self.projection!r}")
        if self.projection == "angular":
            if not 0.0 < self.fov <= 360.0:
                raise ValueError(f"an angular fisheye's fov must lie in (0, 360] degrees, got {self.fov}")
        elif not 0.0 < self.fov < 180.0:
            raise ValueError(f"fov must lie in (0, 180) degrees, got {self.fov}")
        if self.shutter_close < self.shutter_open:
            raise ValueError("shutter_close must not precede shutter_open")
        if self.shutter_function not in SHUTTER_FUNCTIONS:
            raise ValueError(f"shutter_function must be one of {SHUTTER_FUNCTIONS}")
        object.__setattr__(self, "eye", eye)
        object.__setattr__(self, "look_at", look)
        object.__setattr__(self, "up", up)
        object.__setattr__(self, "resolution", (w, h))
        object.__setattr__(self, "_forward", forward)
        object.__setattr__(self, "_right", right)
        object.__setattr__(self, "_true_up", true_up)

    # -----------------------------------------------------------------------------------------

    @property
    def width(self) -> int:
        return self.resolution[0]

    @property
    def height(self) -> int:
        return self.resolution[1]

    @property
    def forward(self) -> np.ndarray:
        """(3,) unit view direction."""
        return self._forward

    @property
    def right(self) -> np.ndarray:
        """(3,) unit vector to the image's +x."""
        return self._right

    @property
    def true_up(self) -> np.ndarray:
        """(3,) unit vector to the image's -y (up on screen), perpendicular to the view."""
        return self._true_up

    @property
    def tan_half_fov(self) -> tuple[float, float]:
        """(horizontal, vertical) tangents of the half field of view."""
        tx = float(np.tan(np.radians(self.fov) / 2.0))
        return tx, tx * self.height / self.width

    def pixel_size_at(self, depth: float) -> float:
        """Metres covered by one pixel on the plane perpendicular to the view at ``depth`` m."""
        return 2.0 * depth * self.tan_half_fov[0] / self.width

    @property
    def is_pinhole(self) -> bool:
        return self.projection == "angular" or not (self.aperture > 0.0 and self.focus_distance > 0.0)

    # -----------------------------------------------------------------------------------------

    def rays(self, pixel_xy: np.ndarray, lens_u: np.ndarray | None = None):
        """Primary rays through continuous image positions.

        Parameters
        ----------
        pixel_xy : (m, 2) float64, image positions in pixels (x right, y down)
        lens_u : (m, 2) float64 in [0, 1)^2, lens samples (ignored for a pinhole)

        Returns
        -------
        origins : (m, 3) float64, metres (on the lens)
        directions : (m, 3) float64, unit
        """
        xy = np.ascontiguousarray(pixel_xy, dtype=np.float64).reshape(-1, 2)
        lens = (np.full((len(xy), 2), 0.5) if lens_u is None
                else np.ascontiguousarray(lens_u, dtype=np.float64).reshape(-1, 2))
        params = self.params
        if lens_u is None:
            params = params.copy()
            params[16:18] = 0.0
        o = np.empty((len(xy), 3))
        d = np.empty((len(xy), 3))
        _rays_kernel(params, xy, lens, o, d)
        return o, d

    @property
    def params(self) -> np.ndarray:
        """(18,) float64 for `camera_ray`: eye, forward, right, up, tan half fov x and y, width,
        height, aperture, focus distance (the last two 0 for a pinhole); an angular fisheye
        gives (19,): the half angles in radians instead of the tangents, and a last 1."""
        if self.projection == "angular":
            hx = float(np.radians(self.fov) / 2.0)
            return np.concatenate([self.eye, self._forward, self._right, self._true_up,
                                   [hx, hx * self.height / self.width, float(self.width),
                                    float(self.height), 0.0, 0.0, 1.0]])
        tx, ty = self.tan_half_fov
        lens = (0.0, 0.0) if self.is_pinhole else (float(self.aperture), float(self.focus_distance))
        return np.concatenate([self.eye, self._forward, self._right, self._true_up,
                               [tx, ty, float(self.width), float(self.height), *lens]])

    def pixel_directions(self) -> np.ndarray:
        """(h, w, 3) float64 unit directions through the pixel centres (row 0 at the top)."""
        w, h = self.resolution
        y, x = np.mgrid[0:h, 0:w]
        _, d = self.rays(np.stack([x.ravel() + 0.5, y.ravel() + 0.5], axis=1))
        return d.reshape(h, w, 3)

    def inside(self) -> np.ndarray:
        """(h, w) bool: pixels whose centre direction lies within the field of view (an angular
        fisheye: within fov / 2 of the view axis, the inscribed circle; perspective: all)."""
        w, h = self.resolution
        if self.projection != "angular":
            return np.ones((h, w), dtype=bool)
        cos_t = self.pixel_directions() @ self._forward
        return cos_t >= np.cos(min(np.radians(self.fov) / 2.0, np.pi))

    def pixel_solid_angles(self) -> np.ndarray:
        """(h, w) float64, sr: the solid angle of each pixel, the spherical quadrilateral spanned
        by the directions through its four corners (two spherical triangles, Van Oosterom and
        Strackee 1983: `raytrace.spherical`)."""
        w, h = self.resolution
        y, x = np.mgrid[0:h + 1, 0:w + 1]
        _, c = self.rays(np.stack([x.ravel(), y.ravel()], axis=1).astype(np.float64))
        c = c.reshape(h + 1, w + 1, 3)
        a, b, cc, d = c[:-1, :-1], c[:-1, 1:], c[1:, 1:], c[1:, :-1]
        return np.abs(solid_angles(a, b, cc, unit=True)) + np.abs(solid_angles(a, cc, d, unit=True))

    def shutter_times(self, u: np.ndarray) -> np.ndarray:
        """Sample times from the shutter function. u : (m,) float64 in [0, 1). Returns (m,)."""
        return shutter_times(u, self.shutter_open, self.shutter_close, self.shutter_function)


def shutter_times(self, u: np.ndarray) -> np.ndarray:
        """Sample times from the shutter function. u : (m,) float64 in [0, 1). Returns (m,)."""
        return shutter_times(u, self.shutter_open, self.shutter_close, self.shutter_function)


def _triangle_solid_angle(a, b, c) -> np.ndarray:
    """Solid angle (sr) of spherical triangles with unit corner vectors a, b, c (..., 3)."""
    num = np.abs(np.einsum("...i,...i", a, np.cross(b, c)))
    den = 1.0 + np.einsum("...i,...i", a, b) + np.einsum("...i,...i", b, c) + np.einsum("...i,...i", c, a)
    return 2.0 * np.arctan2(num, den)


def shutter_times(u, open_, close, function="box") -> np.ndarray:
    """Times over ``[open_, close]`` distributed by the shutter function, by inversion of its CDF
    (so stratified u give stratified times).

    u : (m,) float64 in [0, 1); function : "box" (uniform) or "gaussian" (normal, mean the middle
    of the interval, sigma = width / 6, truncated to the interval). Returns (m,) float64.
    """
    u = np.asarray(u, dtype=np.float64)
    width = close - open_
    if width <= 0:
        return np.full(u.shape, float(open_))
    if function == "box":
        return open_ + width * u
    if function == "gaussian":
        from scipy.special import ndtr, ndtri

        k = GAUSSIAN_SHUTTER_SIGMAS / 2.0
        lo, hi = ndtr(-k), ndtr(k)
        z = ndtri(lo + u * (hi - lo))
        return np.clip(0.5 * (open_ + close) + z * width / GAUSSIAN_SHUTTER_SIGMAS, open_, close)
    raise ValueError(f"unknown shutter function '{function}' (use one of {SHUTTER_FUNCTIONS})")
