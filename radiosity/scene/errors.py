"""Errors the tool reports to users.

`InputError` is bad input: the command line prints its one-line message and exits with code 2.
Everything else is a bug or an environment problem (exit code 1).
"""

from __future__ import annotations


class InputError(Exception):
    """Bad input, reported as one line: ``FILE: KEY: what is wrong``.

    Parameters
    ----------
    file : str or path-like or None
        The file the problem is in (scene file, mesh, photometry file, solution folder).
    key : str or None
        The key or location in that file (``materials.wall.reflectance``, ``line 12``).
    message : str
        What is wrong, in words a user understands.
    """

    def __init__(self, file, key, message: str):
        self.file = None if file is None else str(file)
        self.key = key
        self.message = message
        super().__init__(self.one_line())

    def one_line(self) -> str:
        parts = [p for p in (self.file, self.key) if p]
        text = ": ".join(parts + [self.message])
        return " ".join(text.split())  # always a single line


class BackendUnavailable(RuntimeError):
    """A form-factor or rendering backend cannot run on this machine (no GL context, no Embree)."""
