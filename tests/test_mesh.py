"""Meshing: sizes, shapes, the patch/element hierarchy, imprints of touching furniture."""

import numpy as np
import pytest

from radiosity.mesh import build_mesh
from radiosity.scene import load_scene
from radiosity.tolerances import MAX_ASPECT


@pytest.fixture
def office():
    from conftest import ROOT

    return load_scene(ROOT / "sample_rooms" / "office" / "scene.toml")


@pytest.mark.parametrize("patch,element", [(0.25, 0.0625), (0.1, 0.1), (1.0, 0.05)])
def test_sizes_and_hierarchy(office, patch, element):
    m = build_mesh(office, patch, element)
    assert m.patch_area.max() <= patch * (1 + 1e-9)
    assert m.elem_area.max() <= element * (1 + 1e-9)
    # elements tile their patch exactly, and lie in its plane
    assert np.allclose(np.bincount(m.elem_patch, m.elem_area, minlength=m.n_patches), m.patch_area)
    assert np.allclose(m.elem_normal, m.patch_normal[m.elem_patch])
    total = sum(abs(np.linalg.norm(0.5 * np.cross(p, np.roll(p, -1, 0)).sum(0))) for s in office.surfaces for p in s.polygons)
    assert m.elem_area.sum() == pytest.approx(total, rel=1e-9)
    # elements are created patch by patch
    assert np.all(np.diff(m.elem_patch) >= 0)


def test_quads_are_well_shaped(office):
    m = build_mesh(office, 0.25, 0.0625)
    quad = m.elem_corners[:, 3] >= 0
    v = m.vertices[m.elem_corners[quad]]
    a = np.linalg.norm(v[:, 1] - v[:, 0], axis=1)
    b = np.linalg.norm(v[:, 3] - v[:, 0], axis=1)
    aspect = np.maximum(a, b) / np.minimum(a, b)
    # imprint lines may leave strips, but never slivers
    assert np.percentile(aspect, 99) <= MAX_ASPECT * 1.5
    assert aspect.max() < 8


def test_furniture_footprint_is_imprinted(write_scene):
    scene = load_scene(write_scene("""
        [materials.w]
        emittance = 1
        [[surfaces]]
        box = { min = [0, 0, 0], max = [4, 3, 2.5] }
        material = "w"
        [[surfaces]]
        box = { min = [1.13, 0.97, 0], max = [2.21, 1.6, 0.8] }
        facing = "outward"
        material = "w"
    """))
    m = build_mesh(scene, 0.4, 0.1)
    floor = (m.patch_surface == 0) & (m.patch_normal[:, 2] > 0.5)
    corners = m.vertices[m.patch_corners[floor]]
    lo, hi = corners.min(axis=1), corners.max(axis=1)
    # every floor patch lies wholly inside or wholly outside the footprint
    inside = (lo[:, 0] >= 1.13 - 1e-9) & (hi[:, 0] <= 2.21 + 1e-9) & (lo[:, 1] >= 0.97 - 1e-9) & (hi[:, 1] <= 1.6 + 1e-9)
    outside = (hi[:, 0] <= 1.13 + 1e-9) | (lo[:, 0] >= 2.21 - 1e-9) | (hi[:, 1] <= 0.97 + 1e-9) | (lo[:, 1] >= 1.6 - 1e-9)
    assert np.all(inside | outside)
    assert inside.sum() > 0


def test_triangles_and_general_polygons(write_scene):
    scene = load_scene(write_scene("""
        [materials.w]
        emittance = 1
        [[surfaces]]
        polygon = [[0, 0, 0], [2, 0, 0], [2, 1, 0], [1, 2, 0], [0, 1, 0]]
        material = "w"
        [[surfaces]]
        polygon = [[0, 0, 1], [0, 3, 1], [3, 0, 1]]
        material = "w"
    """))
    m = build_mesh(scene, 0.2, 0.05)
    assert m.elem_area.sum() == pytest.approx(3.0 + 4.5)
    assert m.patch_area.max() <= 0.2 + 1e-9 and m.elem_area.max() <= 0.05 + 1e-9
    assert np.allclose(m.elem_normal[m.patch_surface[m.elem_patch] == 0], [0, 0, 1])
    assert np.allclose(m.elem_normal[m.patch_surface[m.elem_patch] == 1], [0, 0, -1])
