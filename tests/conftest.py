"""Shared fixtures: scene files written into tmp_path, an isolated form-factor cache."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(autouse=True)
def _isolated_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("RADIOSITY_CACHE", str(tmp_path / "cache"))


@pytest.fixture
def write_scene(tmp_path):
    """write_scene(text, name="scene.toml") -> Path of a scene file in tmp_path."""

    def write(text: str, name: str = "scene.toml") -> Path:
        path = tmp_path / name
        path.write_text(textwrap.dedent(text))
        return path

    return write


def run_cli(*args, env=None, cwd=None):
    """Run the `radiosity` command in a subprocess; returns CompletedProcess (text)."""
    full_env = dict(os.environ)
    full_env.update(env or {})
    return subprocess.run([sys.executable, "-m", "cli.main", *map(str, args)], capture_output=True,
                          text=True, env=full_env, cwd=cwd or ROOT, timeout=600)


def surface_form_factors(mesh, ff):
    """Surface-to-surface form factors (ns, ns) from element rows: F_ij = sum A_e F_eq / A_i."""
    ns = int(mesh.patch_surface.max()) + 1
    F = ff.matrix.tocoo()
    src = mesh.elem_surface[F.row]
    dst = mesh.patch_surface[F.col]
    flux = np.zeros((ns, ns))
    np.add.at(flux, (src, dst), mesh.elem_area[F.row] * F.data)
    area = np.bincount(mesh.elem_surface, weights=mesh.elem_area, minlength=ns)
    return flux / area[:, None]
