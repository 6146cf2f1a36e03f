"""Reading the numbers of a photometry file: lines (any line ending, UTF-8 or Latin-1), a
token stream that remembers each number's line, and checks that name the line at fault.

Every failure is a `radiosity.scene.errors.InputError` ``(path, "line N", what is wrong)``.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from radiosity.scene.errors import InputError
from radiosity.scene.photometry.table import ANGLE_TOL_DEG

_TOKEN_RE = re.compile(r"[^\s,]+")


def read_lines(path) -> list[str]:
    """Lines of a text file (CR LF, LF or CR), UTF-8 or else Latin-1; InputError if unreadable."""
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise InputError(path, None, "file not found") from None
    except OSError as e:
        raise InputError(path, None, f"cannot read the file: {e.strerror or e}") from None
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    text = text.replace("\x1a", "")  # DOS end-of-file mark
    return re.split(r"\r\n|\r|\n", text)


class Tokens:
    """The numbers of a file from a given line on, each with its 1-based line number."""

    def __init__(self, path, lines: list[str], first_index: int, decimal_comma: bool = False):
        self.path = path
        self.words: list[str] = []
        self.line_of: list[int] = []
        for i in range(first_index, len(lines)):
            text = lines[i]
            if decimal_comma:
                words = [w.replace(",", ".") for w in text.split()]
            else:
                words = _TOKEN_RE.findall(text)
            self.words.extend(words)
            self.line_of.extend([i + 1] * len(words))
        self.pos = 0
        self.end_line = self.line_of[-1] if self.line_of else max(1, min(first_index, len(lines)))

    def error(self, line: int, message: str) -> InputError:
        return InputError(self.path, f"line {line}", message)

    def remaining(self) -> int:
        return len(self.words) - self.pos

    def _parse(self, word: str, line: int) -> float:
        try:
            value = float(word)
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            raise self.error(line, f"{word!r} is not a number")
        return value

    def number(self, what: str) -> tuple[float, int]:
        if self.pos >= len(self.words):
            raise self.error(self.end_line, f"file ends before the {what}")
        word, line = self.words[self.pos], self.line_of[self.pos]
        self.pos += 1
        return self._parse(word, line), line

    def integer(self, what: str) -> tuple[int, int]:
        value, line = self.number(what)
        if value != int(value):
            raise self.error(line, f"the {what} must be a whole number, got {value:g}")
        return int(value), line

    def array(self, n: int, what: str) -> tuple[np.ndarray, np.ndarray]:
        """n numbers -> (values (n,), line numbers (n,))."""
        got = self.remaining()
        if got < n:
            raise self.error(self.end_line, f"file ends after {got} of {n} {what}")
        words = self.words[self.pos : self.pos + n]
        lines = np.asarray(self.line_of[self.pos : self.pos + n], dtype=int)
        try:
            values = np.array(words, dtype=float)
            ok = bool(np.all(np.isfinite(values)))
        except ValueError:
            ok = False
        if not ok:
            for word, line in zip(words, lines):
                self._parse(word, int(line))
        self.pos += n
        return values, lines


def check_ascending(tok: Tokens, values: np.ndarray, lines: np.ndarray, what: str) -> None:
    bad = np.nonzero(np.diff(values) <= 0)[0]
    if bad.size:
        k = bad[0] + 1
        raise tok.error(int(lines[k]), f"{what} must increase: {values[k]:g} follows {values[k - 1]:g}")


def check_range(tok: Tokens, values, lines, lo: float, hi: float, what: str) -> None:
    bad = np.nonzero((values < lo - ANGLE_TOL_DEG) | (values > hi + ANGLE_TOL_DEG))[0]
    if bad.size:
        k = bad[0]
        raise tok.error(int(lines[k]), f"{what} must lie in {lo:g}..{hi:g}, got {values[k]:g}")


def check_non_negative(tok: Tokens, values, lines, what: str) -> None:
    bad = np.nonzero(values < 0)[0]
    if bad.size:
        k = bad[0]
        raise tok.error(int(lines[k]), f"{what} must not be negative, got {values[k]:g}")


