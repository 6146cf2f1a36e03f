"""The reader of one TOML table: `Table` knows the file and the key path, so every error is one
precise line (`radiosity.scene.errors.InputError` naming the file and the key), and it keeps count of the
keys read so that the rest can be rejected (`Table.finish`: every key nobody reads is an error).

Every reader of a scene table (`radiosity.scene.load`, `radiosity.scene.photons`,
`radiosity.scene.medium`, `radiosity.scene.daylight_tables`, `radiosity.scene.exchange.surfaces`)
takes a `Table`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from radiosity.scene.errors import InputError

class Table:
    """A TOML table being read; remembers which keys were read so the rest can be rejected."""

    def __init__(self, file: Path, key: str, data):
        if not isinstance(data, dict):
            raise InputError(file, key or None, f"expected a table, got {_describe(data)}")
        self.file, self.key, self.data, self.read = file, key, data, set()
        self.named = False  # True once `names` says its keys are the user's names

    def names(self) -> list[str]:
        """The keys of a table whose keys are the user's own names, not the format's
        (``[materials.NAME]``, a surface's ``materials = { NAME = "..." }``); the table is
        marked ``named``, and its entries are read by `raw` each."""
        self.named = True
        return list(self.data)

    def sub(self, name: str) -> str:
        return f"{self.key}.{name}" if self.key else name

    def has(self, name: str) -> bool:
        return name in self.data

    def raw(self, name: str, default=None):
        self.read.add(name)
        return self.data.get(name, default)

    def error(self, name: str | None, message: str) -> InputError:
        return InputError(self.file, self.sub(name) if name else (self.key or None), message)

    def string(self, name, default=None, choices=None) -> str | None:
        value = self.raw(name, default)
        if value is None:
            return None
        if not isinstance(value, str):
            raise self.error(name, f"expected a string, got {_describe(value)}")
        if choices is not None and value not in choices:
            raise self.error(name, f"'{value}' is not one of {', '.join(choices)}")
        return value

    def number(self, name, default=None, *, minimum=None, maximum=None, below=None,
               integer=False) -> float | None:
        value = self.raw(name, default)
        if value is None:
            return None
        return _number(self, name, value, minimum=minimum, maximum=maximum, below=below,
                       integer=integer)

    def vector(self, name, n=3, default=None) -> np.ndarray | None:
        value = self.raw(name, default)
        if value is None:
            return None
        return _vector(self, name, value, n)

    def color(self, name, default, *, minimum=0.0, below=None, maximum=None) -> np.ndarray:
        """Scalar or [r, g, b]; returns (3,) float64."""
        value = self.raw(name, default)
        if isinstance(value, (list, tuple)):
            rgb = _vector(self, name, value, 3)
            values = list(rgb)
        else:
            values = [_number(self, name, value)] * 3
        for v in values:
            if v < minimum or (below is not None and v >= below) or (maximum is not None and v > maximum):
                bound = f" and < {below:g}" if below is not None else (
                    f" and <= {maximum:g}" if maximum is not None else "")
                raise self.error(name, f"{v:g} is out of range (must be >= {minimum:g}{bound})")
        return np.array(values, dtype=np.float64)

    def finish(self):
        unknown = sorted(set(self.data) - self.read)
        if unknown:
            raise self.error(unknown[0], "unknown key")


def named_entries(top: Table, key: str, default: str, what: str):
    """(index, Table, name) of each entry of the array of tables ``[[key]]`` of ``top`` (an
    error naming ``key`` where it is not one); ``name`` the entry's, ``f"{default}-{index}"`` by
    default, a second entry of the same name an error naming it (``what``: "escape route")."""
    raw = top.raw(key, [])
    if not isinstance(raw, list):
        raise top.error(key, f"expected an array of tables [[{key}]]")
    names = set()
    for i, entry in enumerate(raw):
        t = Table(top.file, f"{key}[{i}]", entry)
        name = t.string("name", f"{default}-{i}")
        if name in names:
            raise t.error("name", f"duplicate {what} name '{name}'")
        names.add(name)
        yield i, t, name


def _missing(t: Table, key: str):
    """Raise the one-line error of a required key that ``t`` lacks."""
    raise t.error(key, "is required")


def _describe(value) -> str:
    return f"{type(value).__name__} {value!r}"[:60]


def _number(table: Table, name, value, *, minimum=None, maximum=None, below=None, integer=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise table.error(name, f"expected a number, got {_describe(value)}")
    if not math.isfinite(value):
        raise table.error(name, f"{value} is not a finite number")
    if integer and int(value) != value:
        raise table.error(name, f"expected an integer, got {value}")
    if minimum is not None and value < minimum:
        raise table.error(name, f"{value:g} is below the minimum {minimum:g}")
    if maximum is not None and value > maximum:
        raise table.error(name, f"{value:g} is above the maximum {maximum:g}")
    if below is not None and value >= below:
        raise table.error(name, f"{value:g} must be below {below:g}")
    return int(value) if integer else float(value)


def _vector(table: Table, name, value, n) -> np.ndarray:
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise table.error(name, f"expected a list of {n} numbers, got {_describe(value)}")
    return np.array([_number(table, name, v) for v in value], dtype=np.float64)


def _points(table: Table, name, value) -> np.ndarray:
    if not isinstance(value, (list, tuple)) or len(value) < 3:
        raise table.error(name, "expected a list of at least 3 points [x, y, z]")
    return np.array([_vector(table, name, p, 3) for p in value], dtype=np.float64)
