"""numba's compiled kernels are cached (cache=True) and a read-only install still imports and runs:
raytrace/jit_cache.py points NUMBA_CACHE_DIR at a temporary folder when numba finds no writable
place. A read-only place is made with a regular FILE where a folder must be (unwritable even for
root, unlike chmod)."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from raytrace.jit_cache import ensure_numba_cache, user_cache_dir, writable

ROOT = Path(__file__).resolve().parent.parent

KERNEL = textwrap.dedent("""
    import os, sys
    from pathlib import Path
    FIX = os.environ["FIX"] == "1"
    if FIX:
        from raytrace.jit_cache import ensure_numba_cache
        print("SET", ensure_numba_cache([Path(__file__).parent]))
    from numba import njit

    @njit(cache=True)
    def twice(x):
        return 2 * x

    print("VALUE", twice(21), "HITS", sum(twice.stats.cache_hits.values()))
""")


def _read_only_package(tmp_path):
    pkg = tmp_path / "ro"
    pkg.mkdir()
    (pkg / "kernel.py").write_text(KERNEL)
    (pkg / "__pycache__").write_text("a file where numba's in-tree cache folder would go")
    blocked = tmp_path / "blocked"
    blocked.write_text("a file where the user's cache folder would go")
    return pkg, blocked


def _run(pkg, blocked, tmpdir, fix):
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(PYTHONPATH=f"{pkg}{os.pathsep}{ROOT}", XDG_CACHE_HOME=str(blocked / "cache"),
               HOME=str(blocked / "home"), TMPDIR=str(tmpdir), FIX="1" if fix else "0")
    return subprocess.run([sys.executable, "-c", "import kernel"], cwd=pkg, env=env, capture_output=True,
                          text=True, timeout=120)


def test_read_only_install_falls_back_and_the_second_process_loads_the_cache(tmp_path):
    pkg, blocked = _read_only_package(tmp_path)
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    bare = _run(pkg, blocked, tmpdir, fix=False)  # numba alone: no locator, an error at import
    assert bare.returncode != 0 and "no locator available" in bare.stderr
    first = _run(pkg, blocked, tmpdir, fix=True)
    assert first.returncode == 0, first.stderr
    fallback = tmpdir / f"radiosity-numba-{os.getuid()}"
    assert f"SET {fallback}" in first.stdout and "VALUE 42 HITS 0" in first.stdout
    assert list(fallback.rglob("*.nbi")), "nothing was cached"
    second = _run(pkg, blocked, tmpdir, fix=True)
    assert "VALUE 42 HITS 1" in second.stdout, second.stdout + second.stderr  # loaded, not compiled


def test_writable_places_are_left_alone(tmp_path):
    env = {"XDG_CACHE_HOME": str(tmp_path / "cache")}
    assert ensure_numba_cache([tmp_path], env) is None and "NUMBA_CACHE_DIR" not in env
    blocked = tmp_path / "file"
    blocked.write_text("")
    env = {"XDG_CACHE_HOME": str(blocked / "c"), "NUMBA_CACHE_DIR": str(tmp_path / "mine")}
    assert ensure_numba_cache([blocked], env) is None and env["NUMBA_CACHE_DIR"] == str(tmp_path / "mine")
    env = {"XDG_CACHE_HOME": str(blocked / "c"), "NUMBA_CACHE_DIR": str(blocked / "x")}
    assert ensure_numba_cache([blocked], env) is not None  # an unwritable NUMBA_CACHE_DIR replaced
    assert writable(Path(env["NUMBA_CACHE_DIR"]))
    assert user_cache_dir({"XDG_CACHE_HOME": "/x"}) == Path("/x/numba")


def test_the_packages_kernels_are_cached():
    """Every @njit/@jit kernel of ours asks for cache=True (a second cold process loads them)."""
    import re

    missing = []
    for f in [*ROOT.glob("raytrace/**/*.py"), *ROOT.glob("radiosity/**/*.py")]:
        for m in re.finditer(r"^\s*@(?:numba\.|nb\.)?(?:njit|jit)\b(\([^)]*\))?", f.read_text(), re.M):
            if "cache=True" not in (m.group(1) or ""):
                missing.append(f"{f.relative_to(ROOT)}: {m.group(0).strip()}")
    assert not missing, missing
