"""EULUMDAT (.ldt) files into a `Photometry`, symmetry indicators Isym 0..4.

EULUMDAT: values are cd/klm of lamp flux. candela = value x (total lamp flux / 1000) x the
conversion factor of line 24, where the total lamp flux is the sum of the "total luminous
flux of lamps" field (26c) over all lamp sets (that field is already the total of the set;
it is not multiplied by the number of lamps). ``lumens`` = total lamp flux x LOR / 100
(line 23), i.e. the luminaire flux the header claims, which ``flux()`` should match. With a
negative number of lamps (absolute photometry) field 26c is the luminaire flux and the same
formulas apply.

EULUMDAT tilt (line 25, tilt during measurement) is informational and ignored. A malformed
file raises `radiosity.scene.errors.InputError` ``(path, "line N", what is wrong)``.
"""

from __future__ import annotations

import math

import numpy as np

from radiosity.scene.errors import InputError
from radiosity.scene.photometry.luminous import ldt_shape
from radiosity.scene.photometry.symmetry import BI0, BI90, FULL, QUAD, ROT, expand_c
from radiosity.scene.photometry.table import ANGLE_TOL_DEG, Photometry
from radiosity.scene.photometry.tokens import (Tokens, check_ascending, check_non_negative,
                                               check_range, read_lines)

LDT_KINDS = {0: FULL, 1: ROT, 2: BI0, 3: BI90, 4: QUAD}


def ldt_stored_planes(isym: int, mc: int) -> tuple[int, int]:
    """(index of the first stored C plane, number of stored planes) for a symmetry indicator.

    EULUMDAT: Isym 0: Mc1 = 1, Mc2 = Mc; 1: 1, 1; 2: 1, Mc/2 + 1; 3: 3 Mc/4 + 1, Mc1 + Mc/2
    (indices taken modulo Mc: planes C270 .. C360=C0 .. C90); 4: 1, Mc/4 + 1.
    """
    if isym == 0:
        return 0, mc
    if isym == 1:
        return 0, 1
    if isym == 2:
        return 0, mc // 2 + 1
    if isym == 3:
        return 3 * mc // 4, mc // 2 + 1
    return 0, mc // 4 + 1


def read_ldt(path) -> Photometry:
    """Read an EULUMDAT (.ldt) file into a `Photometry`.

    Fixed layout: line 1 company, 2 Ityp, 3 Isym, 4 Mc, 5 Dc, 6 Ng, 7 Dg, 8-12 texts,
    13-21 dimensions (mm), 22 downward flux fraction (%), 23 light output ratio LOR (%),
    24 conversion factor for intensities, 25 tilt during measurement, 26 number n of lamp
    sets, then 6 lines per set (number of lamps, type, total flux of the set (lm), colour,
    CRI, wattage), then 10 direct ratios, Mc C angles, Ng gamma angles and the intensities
    (cd/klm) of the stored C planes (see `ldt_stored_planes`), Ng values per plane. From
    the direct ratios on, numbers are read as a stream (one per line as the format says, or
    several); a decimal comma is accepted. Units: see the module docstring.
    """
    lines = read_lines(path)
    n_lines = len(lines)
    while n_lines and not lines[n_lines - 1].strip():
        n_lines -= 1

    def text(index: int, what: str) -> str:
        if index >= n_lines:
            raise InputError(path, f"line {max(n_lines, 1)}", f"file ends before line {index + 1} ({what})")
        return lines[index].strip()

    def number(index: int, what: str) -> float:
        s = text(index, what)
        try:
            value = float(s.replace(",", "."))
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            raise InputError(path, f"line {index + 1}", f"{what}: {s!r} is not a number")
        return value

    def integer(index: int, what: str) -> int:
        value = number(index, what)
        if value != int(value):
            raise InputError(path, f"line {index + 1}", f"{what} must be a whole number, got {value:g}")
        return int(value)

    text(0, "company identification")
    ityp = integer(1, "type indicator Ityp")
    if ityp not in (0, 1, 2, 3):
        raise InputError(path, "line 2", f"type indicator Ityp must be 0..3, got {ityp}")
    isym = integer(2, "symmetry indicator Isym")
    if isym not in LDT_KINDS:
        raise InputError(path, "line 3", f"symmetry indicator Isym must be 0..4, got {isym}")
    mc = integer(3, "number of C planes Mc")
    if mc <= 0:
        raise InputError(path, "line 4", f"number of C planes Mc must be positive, got {mc}")
    if (isym == 2 and mc % 2) or (isym in (3, 4) and mc % 4):
        multiple = 2 if isym == 2 else 4
        raise InputError(
            path, "line 4", f"with Isym={isym} the number of C planes must be a multiple of {multiple}, got {mc}"
        )
    number(4, "distance between C planes Dc")
    ng = integer(5, "number of intensities per C plane Ng")
    if ng <= 0:
        raise InputError(path, "line 6", f"number of intensities per C plane Ng must be positive, got {ng}")
    if ng < 2:
        raise InputError(path, "line 6", "at least 2 gamma angles are needed")
    number(6, "distance between gamma angles Dg")
    texts = ("measurement report number", "luminaire name", "luminaire number", "file name", "date/user")
    for i, what in enumerate(texts):
        text(7 + i, what)
    dims = [number(i, "luminaire dimension") for i in range(12, 21)]
    # lines 16-21: length (or diameter), width (0: round) and the four side heights of the
    # luminous area, mm
    luminous = ldt_shape(dims[3] / 1000.0, dims[4] / 1000.0, [x / 1000.0 for x in dims[5:9]])
    number(21, "downward flux fraction")
    lor = number(22, "light output ratio LOR")
    if lor < 0:
        raise InputError(path, "line 23", f"light output ratio must not be negative, got {lor:g}")
    conversion = number(23, "conversion factor for intensities")
    if conversion <= 0:
        raise InputError(
            path, "line 24", f"conversion factor for intensities must be positive, got {conversion:g}"
        )
    number(24, "tilt of the luminaire during measurement")
    n_sets = integer(25, "number of lamp sets")
    if n_sets <= 0:
        raise InputError(path, "line 26", f"number of lamp sets must be positive, got {n_sets}")
    total_flux = 0.0
    for k in range(n_sets):
        base = 26 + 6 * k
        integer(base, f"number of lamps of set {k + 1}")
        text(base + 1, f"lamp type of set {k + 1}")
        flux = number(base + 2, f"total lamp flux of set {k + 1}")
        if flux < 0:
            raise InputError(path, f"line {base + 3}", f"total lamp flux must not be negative, got {flux:g}")
        total_flux += flux
        text(base + 3, f"colour of set {k + 1}")
        text(base + 4, f"colour rendering of set {k + 1}")
        number(base + 5, f"wattage of set {k + 1}")
    if total_flux <= 0:
        # line 29: the flux of lamp set 1
        raise InputError(path, "line 29", "total lamp flux is 0: intensities in cd/klm cannot be converted to cd")

    tok = Tokens(path, lines[:n_lines], 26 + 6 * n_sets, decimal_comma=True)
    tok.array(10, "direct ratios")
    c_all, c_lines = tok.array(mc, "C angles")
    gamma, g_lines = tok.array(ng, "gamma angles")
    first, n_stored = ldt_stored_planes(isym, mc)
    values, v_lines = tok.array(n_stored * ng, "intensities")
    if tok.remaining():
        p = tok.pos
        raise tok.error(
            tok.line_of[p],
            f"{tok.remaining()} values after the intensities; "
            f"Isym={isym}, Mc={mc} and Ng={ng} give {n_stored * ng}",
        )
    check_ascending(tok, c_all, c_lines, "C angles")
    check_range(tok, c_all, c_lines, 0.0, 360.0, "C angles")
    check_ascending(tok, gamma, g_lines, "gamma angles")
    check_range(tok, gamma, g_lines, 0.0, 180.0, "gamma angles")
    check_non_negative(tok, values, v_lines, "intensities")
    required = {  # index of a C angle -> the angle the symmetry needs there
        0: {0: 0.0},
        1: {},
        2: {0: 0.0, mc // 2: 180.0},
        3: {0: 0.0, mc // 4: 90.0, 3 * mc // 4: 270.0},
        4: {0: 0.0, mc // 4: 90.0},
    }[isym]
    for index, angle in required.items():
        if abs(c_all[index] - angle) > ANGLE_TOL_DEG:
            raise tok.error(
                int(c_lines[index]),
                f"with Isym={isym} C angle number {index + 1} must be {angle:g}, got {c_all[index]:g}",
            )

    stored_c = c_all[(first + np.arange(n_stored)) % mc]
    rows = values.reshape(n_stored, ng) * (total_flux / 1000.0 * conversion)
    c_grid, table = expand_c(stored_c, rows, LDT_KINDS[isym])
    return Photometry(
        vertical_deg=np.clip(gamma, 0.0, 180.0),
        horizontal_deg=c_grid,
        candela=table,
        lumens=total_flux * lor / 100.0,
        source=str(path),
        tilt=None,
        luminous=luminous,
    )


