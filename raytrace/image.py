"""Images of the ray-tracing pass: OpenEXR (linear, photometric) and PNG (tone-mapped).

* EXR: float32 R, G, B, linear, Rec. 709 primaries, photometric: the luminance of a pixel,
  ``Y = 0.2126 R + 0.7152 G + 0.0722 B``, is in cd/m2. The header says so with the standard
  attributes ``whiteLuminance = 1.0`` (cd/m2 of RGB = (1, 1, 1)) and ``chromaticities``
  (Rec. 709 / sRGB primaries, D65 white). Written through the ``OpenEXR`` package, imported
  lazily (a clear error says how to install it where it is missing).
* PNG: 8-bit sRGB after tone mapping: ``exposure`` (display units per cd/m2) times the image,
  then Reinhard's global operator on luminance with a white point (the 99.5th percentile of
  the exposed luminance, at least 1), then the sRGB curve. Automatic exposure (``exposure=None``) puts the
  log-average luminance at the key 0.18 (Reinhard et al. 2002).
* Every file is written to a temporary name beside its target and renamed (``os.replace``), so
  an interrupted render never leaves a half-written image under the final name.

Images are (h, w, 3) arrays, row 0 at the top. This module never imports `radiosity`.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

#: luminous weights of linear Rec. 709 RGB (the project's photometric convention)
LUMINOUS = np.array([0.2126, 0.7152, 0.0722])
#: Reinhard's key: the log-average luminance maps to this display value
AUTO_KEY = 0.18
#: the exposed luminance at this percentile becomes display white under automatic exposure
AUTO_WHITE_PERCENTILE = 99.5
#: luminance floor (cd/m2) of the log average, so black pixels do not drive it to zero
LOG_AVERAGE_FLOOR = 1e-4
_REC709 = (0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290)


def luminance(rgb: np.ndarray) -> np.ndarray:
    """(..., 3) linear RGB -> (...) luminance (Y)."""
    return np.asarray(rgb, dtype=np.float64) @ LUMINOUS


def _atomic(path: Path, write) -> Path:
    """Call ``write(tmp_path)`` for a temporary file beside ``path``, then rename it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp" + path.suffix, dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def _openexr():
    try:
        import OpenEXR
    except ImportError as exc:  # pragma: no cover - depends on the machine
        raise RuntimeError("writing EXR images needs the OpenEXR package: pip install OpenEXR") from exc
    return OpenEXR


def write_exr(path, rgb: np.ndarray) -> Path:
    """Write ``rgb`` (h, w, 3), linear cd/m2-scaled RGB, as a float32 EXR (ZIP), atomically."""
    OpenEXR = _openexr()
    img = np.ascontiguousarray(np.asarray(rgb, dtype=np.float32))
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"rgb must be (h, w, 3), got {img.shape}")
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage,
              "whiteLuminance": 1.0, "chromaticities": _REC709}

    def write(tmp):
        with OpenEXR.File(header, {"RGB": img}) as f:
            f.write(str(tmp))

    return _atomic(Path(path), write)


def read_exr(path) -> np.ndarray:
    """Read an RGB EXR back: (h, w, 3) float32."""
    OpenEXR = _openexr()
    with OpenEXR.File(str(path)) as f:
        channels = f.channels()
        if "RGB" in channels:
            return np.array(channels["RGB"].pixels, dtype=np.float32)
        return np.stack([np.asarray(channels[c].pixels, dtype=np.float32) for c in "RGB"], axis=-1)


def auto_exposure(rgb: np.ndarray) -> float:
    """Display units per cd/m2 that put the log-average luminance at `AUTO_KEY`."""
    y = luminance(rgb)
    y = y[np.isfinite(y)]
    if y.size == 0 or not np.any(y > 0):
        return 1.0
    log_avg = float(np.exp(np.mean(np.log(np.maximum(y, LOG_AVERAGE_FLOOR)))))
    return AUTO_KEY / log_avg


def tone_map(rgb: np.ndarray, exposure: float | None = None, white: float | None = None) -> np.ndarray:
    """Linear (h, w, 3) cd/m2 -> (h, w, 3) uint8 sRGB.

    exposure : display units per cd/m2 (None: `auto_exposure`)
    white : exposed luminance shown as white (None: the `AUTO_WHITE_PERCENTILE` percentile of
        the exposed luminance, at least 1); Reinhard's ``Ld = L (1 + L / white^2) / (1 + L)`` on luminance,
        the colour scaled with it
    """
    img = np.nan_to_num(np.asarray(rgb, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    img = np.maximum(img, 0.0)
    k = auto_exposure(img) if exposure is None else float(exposure)
    x = img * k
    y = luminance(x)
    if white is None:
        white = max(float(np.percentile(y, AUTO_WHITE_PERCENTILE)) if y.size else 1.0, 1.0)
    white = max(float(white), 1e-12)
    scale = np.where(y > 0, (1.0 + y / white**2) / (1.0 + y), 1.0)
    d = np.clip(x * scale[..., None], 0.0, 1.0)
    srgb = np.where(d <= 0.0031308, 12.92 * d, 1.055 * np.power(d, 1.0 / 2.4) - 0.055)
    return (srgb * 255.0 + 0.5).astype(np.uint8)


def write_png(path, rgb8: np.ndarray) -> Path:
    """Write an (h, w, 3) uint8 image as PNG (Pillow), atomically."""
    from PIL import Image

    arr = np.ascontiguousarray(rgb8, dtype=np.uint8)

    def write(tmp):
        Image.fromarray(arr, mode="RGB").save(tmp, format="PNG")

    return _atomic(Path(path), write)


def write_images(out_dir, name: str, rgb: np.ndarray, *, exposure: float | None = None) -> list[Path]:
    """``OUT/NAME.exr`` (linear cd/m2) and ``OUT/NAME.png`` (tone-mapped). Returns both paths."""
    out = Path(out_dir)
    return [write_exr(out / f"{name}.exr", rgb), write_png(out / f"{name}.png", tone_map(rgb, exposure))]
