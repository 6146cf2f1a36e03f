"""Where numba keeps the compiled kernels (``@njit(cache=True)``), so that a second process loads
them instead of compiling again (issue 21, part 4: a CLI that answers at once).

numba looks, per kernel, in ``NUMBA_CACHE_DIR``, then next to the source (``__pycache__``), then
the user's cache (``$XDG_CACHE_HOME/numba``, default ``~/.cache/numba``), and raises ``RuntimeError
("cannot cache function ...: no locator available")`` at import when none is writable, as with a
read-only install under a read-only home (a container, a CI image). `ensure_numba_cache` makes that
case a working one: it points ``NUMBA_CACHE_DIR`` at a per-user folder under the temporary
directory (``radiosity-numba-<uid>``) when numba would find nowhere to write. It runs when
``raytrace`` (and so every package of ours) is imported, before any kernel is decorated; a cheap
probe (a temporary file in each candidate folder), no numba import.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

_FALLBACK = "radiosity-numba"


def writable(folder: Path) -> bool:
    """Whether numba could keep its cache in ``folder`` (created if missing): numba's own test,
    `_CacheLocator.ensure_cache_path`."""
    try:
        os.makedirs(folder, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
        return True
    except OSError:
        return False


def user_cache_dir(env=os.environ) -> Path:
    """numba's user-wide cache folder on POSIX (``appdirs.user_cache_dir("numba")``)."""
    base = env.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "numba"


def ensure_numba_cache(source_dirs, env=os.environ) -> str | None:
    """Set ``NUMBA_CACHE_DIR`` in ``env`` to a temporary per-user folder when numba finds no
    writable cache for kernels in ``source_dirs`` (package folders; their ``__pycache__`` is
    numba's in-tree place), and reload numba's configuration if numba is already imported.
    Returns the folder set, or None when numba's own places will do (nothing changed). When not
    even the temporary folder is writable, nothing is changed and numba compiles as it can."""
    given = env.get("NUMBA_CACHE_DIR")
    if given and writable(Path(given)):
        return None
    if all(writable(Path(d) / "__pycache__") for d in source_dirs) or writable(user_cache_dir(env)):
        return None
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    folder = Path(tempfile.gettempdir()) / f"{_FALLBACK}-{uid}"
    if not writable(folder):
        return None
    env["NUMBA_CACHE_DIR"] = str(folder)
    import sys

    config = sys.modules.get("numba.core.config")
    if config is not None and env is os.environ:
        config.reload_config()  # numba read the environment when it was imported
    return str(folder)
