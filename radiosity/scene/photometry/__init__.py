"""Photometry: the candela table of a luminaire, read from IES LM-63 or EULUMDAT files.

One in-memory form, `Photometry` (table.py), holds a candela table on a (C, gamma) grid in
the luminaire's own frame, expanded by symmetry (symmetry.py) to the full 0..360 deg of
azimuth, with bilinear interpolation in both angles and exact integration of that
interpolant for the total flux.

Modules
-------
table.py     `Photometry`: the table, interpolation, flux, `mounted` (tilt applied)
symmetry.py  lateral symmetry kinds and the expansion of stored C planes
tokens.py    lines and numbers of a file, with the line of each for messages
tilt.py      `Tilt`: IES tilt factors and the mounting rule per lamp-to-luminaire geometry
ies.py       `read_ies`: IES LM-63 (1986..2019), type C and B, TILT
ldt.py       `read_ldt`: EULUMDAT, Isym 0..4
luminous.py  `LuminousShape`: the luminous opening (IES/LDT dimensions), projected areas
`load_photometry` (here) dispatches on the suffix (``.ies`` / ``.ldt``, any case).

A malformed file raises `radiosity.scene.errors.InputError` ``(path, "line N", what is wrong)``.
(Writers of IES and EULUMDAT files from a known table live with the tests:
tests/photometry_files.py.)
"""

from __future__ import annotations

from pathlib import Path

from radiosity.scene.errors import InputError
from radiosity.scene.photometry.ies import read_ies
from radiosity.scene.photometry.ldt import read_ldt
from radiosity.scene.photometry.luminous import LuminousShape
from radiosity.scene.photometry.table import Photometry
from radiosity.scene.photometry.tilt import Tilt

__all__ = ["LuminousShape", "Photometry", "Tilt", "load_photometry", "read_ies", "read_ldt"]


def load_photometry(path) -> Photometry:
    """Read a photometry file, by its suffix: ``.ies`` (IES LM-63) or ``.ldt`` (EULUMDAT), any case."""
    suffix = Path(path).suffix.lower()
    if suffix == ".ies":
        return read_ies(path)
    if suffix == ".ldt":
        return read_ldt(path)
    raise InputError(
        path,
        None,
        f"unknown photometry file type {Path(path).suffix or '(no suffix)'!r}: expected .ies or .ldt",
    )

