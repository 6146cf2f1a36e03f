"""IES LM-63 files into a `Photometry`.

Headers of 1986 (none), 1991 (``IESNA91``), 1995, 2002 (``IESNA:LM-63-YYYY``) and 2019
(``IES:LM-63-2019``); ``[KEYWORD]`` lines; ``TILT=NONE``, ``TILT=INCLUDE`` and
``TILT=<file>`` (relative to the IES file; kept as a `Tilt` on the table and applied per
luminaire by `Photometry.mounted`, see radiosity.scene.photometry.tilt); numbers separated
by blanks or commas and wrapped freely across lines; photometric type C (1) with every
lateral symmetry and type B (2). Type A (3) is rejected. A malformed file raises
`radiosity.scene.errors.InputError` ``(path, "line N", what is wrong)``.

IES type B (floodlights). LM-63: "the polar axis of the luminaire coincides with the minor
axis (width), and the 0-180 degree photometric plane coincides with the luminaire's vertical
axis" (its aim). In the luminaire frame the polar axis is +y (width; the length is x as in
type C) and the aim (H = 0, V = 0) is the nadir -z. The vertical angle V turns about the
polar axis (elevation of a floodlight aimed horizontally); the horizontal angle H is the
lateral angle out of the x-z plane, measured in the plane of constant V. So::

    direction(H, V) = (sin V cos H,  sin H,  -cos V cos H)
    H = asin(y),  V = atan2(x, -z)                       (solid angle dOmega = cos H dH dV)

with V > 0 toward +x (C = 0) and H > 0 toward +y (C = 90); these two signs are this
module's choice (LM-63 does not settle them). Which angle is which follows Radiance's
``source.cal`` (``srcB_horiz = asin(Dy)``, ``srcB_vert = atan(-Dx/Dz)``: H is the latitude
about the polar axis y, V the rotation about it), and it is the reading under which LM-63's
"horizontal angles 0..90 for a luminaire laterally symmetric about a vertical plane" holds:
lateral symmetry is I(-H, V) = I(H, V). (The formula ``(sin H cos V, sin V, -cos H cos V)``
swaps the roles of H and V, making H an up/down angle; it is *not* used.) H must lie in
-90..90 (0..90: laterally symmetric); V in
-180..180 (usually -90..90: the front hemisphere only). Directions outside the table give
0 cd. Type B files are resampled at load time onto a regular C/gamma grid whose step is the
file's finest angular step, clipped to 0.25..2.5 deg; the stored C table equals the type B
bilinear interpolant exactly at its nodes.

Units and lumens
----------------
IES: candela = file values x candela multiplier x ballast factor (x the ballast-lamp
photometric factor for files older than LM-63-2002; in 2002 that field is "future use" and
in 2019 it is the file generation type, neither of which is a factor).
``lumens`` = number of lamps x lumens per lamp (the rated lamp flux, before multiplier and
ballast factor), or NaN for absolute photometry (lumens per lamp = -1). IES candela values
are those of the luminaire with its rated lamps, so ``flux()`` of a luminaire with a light
output ratio below 1 is below ``lumens``.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from radiosity.scene.errors import InputError
from radiosity.scene.photometry.luminous import ies_shape
from radiosity.scene.photometry.symmetry import BI0, BI90, FULL, QUAD, ROT, expand_c
from radiosity.scene.photometry.table import ANGLE_TOL_DEG, Photometry, bilinear
from radiosity.scene.photometry.tilt import Tilt
from radiosity.scene.photometry.tokens import (Tokens, check_ascending, check_non_negative,
                                               check_range, read_lines)

#: type B files are resampled onto a C/gamma grid with this step range (deg)
TYPE_B_STEP_RANGE_DEG = (0.25, 2.5)

_TILT_RE = re.compile(r"\s*TILT\s*=\s*(.*?)\s*$", re.IGNORECASE)
_IES_HEADER_RE = re.compile(r"^IES(?:NA)?\s*:\s*LM-63-(\d{4})\s*$", re.IGNORECASE)


def _ies_version(path, first_line: str) -> tuple[int, int]:
    """(year of the LM-63 version, index of the first label line)."""
    s = first_line.strip()
    if s.upper() == "IESNA91":
        return 1991, 1
    m = _IES_HEADER_RE.match(s)
    if m:
        return int(m.group(1)), 1
    if s.upper().startswith(("IESNA", "IES:")):
        raise InputError(
            path,
            "line 1",
            f"unrecognised format line {s!r}: expected IESNA:LM-63-1995, IESNA:LM-63-2002 or IES:LM-63-2019",
        )
    return 1986, 0  # LM-63-1986 files have no format line


def _read_tilt(tok: Tokens) -> Tilt:
    """The four tilt records: geometry, number of pairs, angles, factors."""
    geometry, line = tok.integer("lamp-to-luminaire geometry of the tilt data")
    if geometry not in (1, 2, 3):
        raise tok.error(line, f"lamp-to-luminaire geometry must be 1, 2 or 3, got {geometry}")
    n, line = tok.integer("number of tilt angles")
    if n <= 0:
        raise tok.error(line, f"number of tilt angles must be positive, got {n}")
    angles, alines = tok.array(n, "tilt angles")
    check_ascending(tok, angles, alines, "tilt angles")
    check_range(tok, angles, alines, 0.0, 180.0, "tilt angles")
    factors, flines = tok.array(n, "tilt factors")
    check_non_negative(tok, factors, flines, "tilt factors")
    return Tilt(geometry, angles, factors)


def _c_symmetry(h: np.ndarray) -> str | None:
    """Symmetry kind of an IES type C file from its horizontal angles, None if not allowed."""
    def near(a, b):
        return abs(a - b) <= ANGLE_TOL_DEG

    if h.size == 1:
        return ROT
    h0, hl = h[0], h[-1]
    if near(h0, 0.0) and near(hl, 90.0):
        return QUAD
    if near(h0, 0.0) and near(hl, 180.0):
        return BI0
    if near(h0, 90.0) and near(hl, 270.0):
        return BI90
    if near(h0, 0.0) and 180.0 < hl <= 360.0 + ANGLE_TOL_DEG:
        return FULL
    return None


def read_ies(path) -> Photometry:
    """Read an IES LM-63 file (1986, 1991, 1995, 2002, 2019; type C or B) into a `Photometry`.

    See the module docstring for symmetries, the type B frame, multipliers and ``lumens``.
    Raises InputError ``(path, "line N", ...)`` for a malformed file: missing TILT line,
    non-numeric value, too few or too many values, counts <= 0, angles not ascending or out
    of range, negative candela, an unsupported photometric type (A) or horizontal range.
    """
    lines = read_lines(path)
    if not any(s.strip() for s in lines):
        raise InputError(path, "line 1", "file is empty")
    version, start = _ies_version(path, lines[0])

    tilt_index, tilt_value = None, ""
    for i in range(start, len(lines)):
        m = _TILT_RE.match(lines[i])
        if m:
            tilt_index, tilt_value = i, m.group(1)
            break
    if tilt_index is None:
        last = max(i + 1 for i, s in enumerate(lines) if s.strip())
        raise InputError(
            path, f"line {last}", "file ends without a TILT= line (TILT=NONE, TILT=INCLUDE or TILT=<file>)"
        )

    tok = Tokens(path, lines, tilt_index + 1)
    tilt = None
    if tilt_value.upper() == "INCLUDE":
        tilt = _read_tilt(tok)
    elif tilt_value == "":
        raise InputError(path, f"line {tilt_index + 1}", "TILT= needs NONE, INCLUDE or a file name")
    elif tilt_value.upper() != "NONE":
        tilt_path = Path(path).parent / tilt_value
        if not tilt_path.is_file():
            raise InputError(path, f"line {tilt_index + 1}", f"tilt file {str(tilt_path)!r} not found")
        tilt_tok = Tokens(tilt_path, read_lines(tilt_path), 0)
        tilt = _read_tilt(tilt_tok)
        if tilt_tok.remaining():
            p = tilt_tok.pos
            raise tilt_tok.error(
                tilt_tok.line_of[p], f"unexpected value {tilt_tok.words[p]!r} after the tilt factors"
            )

    n_lamps, line = tok.integer("number of lamps")
    if n_lamps <= 0:
        raise tok.error(line, f"number of lamps must be positive, got {n_lamps}")
    lumens_per_lamp, line = tok.number("lumens per lamp")
    if not (lumens_per_lamp > 0 or lumens_per_lamp == -1):
        raise tok.error(
            line, f"lumens per lamp must be positive, or -1 for absolute photometry, got {lumens_per_lamp:g}"
        )
    multiplier, line = tok.number("candela multiplier")
    if multiplier <= 0:
        raise tok.error(line, f"candela multiplier must be positive, got {multiplier:g}")
    nv, line_nv = tok.integer("number of vertical angles")
    if nv <= 0:
        raise tok.error(line_nv, f"number of vertical angles must be positive, got {nv}")
    nh, line_nh = tok.integer("number of horizontal angles")
    if nh <= 0:
        raise tok.error(line_nh, f"number of horizontal angles must be positive, got {nh}")
    ptype, line_pt = tok.integer("photometric type")
    if ptype == 3:
        raise tok.error(line_pt, "type A photometry (photometric type 3) is not supported")
    if ptype not in (1, 2):
        raise tok.error(line_pt, f"photometric type must be 1 (C), 2 (B) or 3 (A), got {ptype}")
    units, line = tok.integer("units type")
    if units not in (1, 2):
        raise tok.error(line, f"units type must be 1 (feet) or 2 (meters), got {units}")
    dims = [tok.number(what)[0] for what in ("luminous width", "luminous length", "luminous height")]
    feet = 0.3048 if units == 1 else 1.0
    luminous = ies_shape(*(x * feet for x in dims))  # width, length, height in metres
    ballast, line = tok.number("ballast factor")
    if ballast <= 0:
        raise tok.error(line, f"ballast factor must be positive, got {ballast:g}")
    if version < 2002:
        third_name = "ballast-lamp photometric factor"
    else:
        third_name = "file generation type" if version >= 2019 else "future use field"
    third, line = tok.number(third_name)
    if version < 2002 and third <= 0:
        raise tok.error(line, f"ballast-lamp photometric factor must be positive, got {third:g}")
    tok.number("input watts")

    v, vlines = tok.array(nv, "vertical angles")
    h, hlines = tok.array(nh, "horizontal angles")
    values, clines = tok.array(nv * nh, "candela values")
    if tok.remaining():
        p = tok.pos
        raise tok.error(
            tok.line_of[p],
            f"{tok.remaining()} values after the candela table; lines {line_nv}-{line_nh} say "
            f"{nv} vertical x {nh} horizontal angles",
        )
    check_ascending(tok, v, vlines, "vertical angles")
    check_ascending(tok, h, hlines, "horizontal angles")
    check_non_negative(tok, values, clines, "candela values")

    factor = multiplier * ballast * (third if version < 2002 else 1.0)
    table = values.reshape(nh, nv) * factor
    lumens = math.nan if lumens_per_lamp == -1 else n_lamps * lumens_per_lamp

    if ptype == 1:
        if nv < 2:
            raise tok.error(line_nv, "type C photometry needs at least 2 vertical angles")
        check_range(tok, v, vlines, 0.0, 180.0, "vertical angles of type C photometry")
        kind = _c_symmetry(h)
        if kind is None:
            raise tok.error(
                int(hlines[-1]),
                f"horizontal angles run {h[0]:g}..{h[-1]:g}; "
                "type C needs a single angle or 0..90, 0..180, 90..270 or 0..360",
            )
        c_grid, c_table = expand_c(h, table, kind)
        v = np.clip(v, 0.0, 180.0)
    else:
        if nh < 2 or nv < 2:
            raise tok.error(
                line_nh if nh < 2 else line_nv, "type B photometry needs at least 2 horizontal and 2 vertical angles"
            )
        check_range(tok, h, hlines, -90.0, 90.0, "horizontal angles of type B photometry")
        check_range(tok, v, vlines, -180.0, 180.0, "vertical angles of type B photometry")
        c_grid, v, c_table = _type_b_to_c(np.clip(h, -90.0, 90.0), v, table)

    return Photometry(
        vertical_deg=v, horizontal_deg=c_grid, candela=c_table, lumens=lumens, source=str(path), tilt=tilt,
        luminous=luminous,
    )


def _type_b_direction_angles(directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(..., 3) unit vectors in the luminaire frame -> type B (H, V), deg (see module docstring)."""
    x, y, z = directions[..., 0], directions[..., 1], directions[..., 2]
    h = np.degrees(np.arcsin(np.clip(y, -1.0, 1.0)))
    v = np.degrees(np.arctan2(x, -z))
    return h, v


def _type_b_to_c(h: np.ndarray, v: np.ndarray, table: np.ndarray):
    """Resample a type B table (nh, nv) onto a C/gamma grid.

    Returns (c_grid (nc,), gamma_grid (ng,), candela (nc, ng)); at every node the value is
    the type B bilinear interpolant at that node's (H, V) (|H| when H runs 0..90).
    """
    lo, hi = TYPE_B_STEP_RANGE_DEG
    step = float(np.clip(min(np.diff(h).min(), np.diff(v).min()), lo, hi))
    gamma_max = 90.0 if (v[0] >= -90.0 - ANGLE_TOL_DEG and v[-1] <= 90.0 + ANGLE_TOL_DEG) else 180.0
    gamma = np.linspace(0.0, gamma_max, int(math.ceil(gamma_max / step)) + 1)
    c = np.linspace(0.0, 360.0, 4 * int(math.ceil(90.0 / step)) + 1)  # C = 90, 180, 270 are nodes
    cc, gg = np.meshgrid(np.radians(c), np.radians(gamma), indexing="ij")
    d = np.stack([np.sin(gg) * np.cos(cc), np.sin(gg) * np.sin(cc), -np.cos(gg)], axis=-1)
    hq, vq = _type_b_direction_angles(d)
    if abs(h[0]) <= ANGLE_TOL_DEG:  # 0..90: laterally symmetric
        hq = np.abs(hq)
    cd = bilinear(h, v, table, hq, vq)
    cd[-1] = cd[0]
    return c, gamma, cd

