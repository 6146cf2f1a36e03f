"""Meshing: sizes, shapes, the patch/element hierarchy, imprints of touching furniture."""

import numpy as np
import pytest

from radiosity.mesh.build import build_mesh
from radiosity.scene.load import load_scene
from radiosity.scene.tolerances import MAX_ASPECT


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


def _rotated_block_scene(angle_deg, centre=(2.0, 1.5), half=(0.5, 0.3), height=0.8):
    """A 4 x 3 x 2.5 room and a block turned ``angle_deg`` about the vertical, standing on the floor."""
    a = np.radians(angle_deg)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    foot = (np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * half) @ R.T + centre
    fmt = lambda x, y, z: f"[{x:.9f}, {y:.9f}, {z:.9f}]"  # noqa: E731
    faces = []
    for k in range(4):
        (x0, y0), (x1, y1) = foot[k], foot[(k + 1) % 4]
        faces.append(", ".join([fmt(x0, y0, 0), fmt(x1, y1, 0), fmt(x1, y1, height), fmt(x0, y0, height)]))
    faces.append(", ".join(fmt(x, y, height) for x, y in foot))
    text = """
        [materials.w]
        emittance = 1
        [[surfaces]]
        box = { min = [0, 0, 0], max = [4, 3, 2.5] }
        material = "w"
    """ + "".join(f"""
        [[surfaces]]
        polygon = [{f}]
        material = "w"
    """ for f in faces)
    return text, foot


def _inside_convex(points, outline, tol=1e-9):
    """(m,) bool: points (m, 2) inside or on the counter-clockwise convex outline (k, 2)."""
    ok = np.ones(len(points), dtype=bool)
    for p, q in zip(outline, np.roll(outline, -1, axis=0)):
        e = q - p
        ok &= e[0] * (points[:, 1] - p[1]) - e[1] * (points[:, 0] - p[0]) >= -tol
    return ok


@pytest.mark.parametrize("angle", [17.0, 45.0])
def test_askew_footprint_is_imprinted(write_scene, angle):
    """A block turned on the floor: the floor is triangulated so that its patches and elements
    lie wholly inside or wholly outside the footprint, within the size limits, covering the
    floor exactly and without cracks (every inner element edge is shared by two elements)."""
    text, foot = _rotated_block_scene(angle)
    m = build_mesh(load_scene(write_scene(text)), 0.08, 0.02)
    floor_patch = (m.patch_surface == 0) & (m.patch_normal[:, 2] > 0.5)
    floor = floor_patch[m.elem_patch]
    assert m.elem_area[floor].sum() == pytest.approx(12.0, rel=1e-9)
    assert m.patch_area[floor_patch].max() <= 0.08 * (1 + 1e-9)
    assert m.elem_area[floor].max() <= 0.02 * (1 + 1e-9)
    for corners in (m.patch_corners[floor_patch], m.elem_corners[floor]):
        xy = m.vertices[corners[:, :3]][..., :2]  # triangles: the 4th corner is -1
        inside = _inside_convex(xy.reshape(-1, 2), foot).reshape(-1, 3).all(axis=1)
        outside = np.array([not _inside_convex(t.mean(axis=0)[None], foot)[0] for t in xy])
        # outside ones keep every corner out of the footprint's interior
        strict = _inside_convex(xy.reshape(-1, 2), foot, tol=-1e-9).reshape(-1, 3).any(axis=1)
        assert np.all(inside | (outside & ~strict))
        assert inside.sum() > 0
    assert np.all(m.elem_corners[floor][:, 3] == -1)
    # no cracks: an edge inside the floor belongs to exactly two floor elements
    c = m.elem_corners[floor][:, :3]
    e = np.sort(np.concatenate([c[:, [0, 1]], c[:, [1, 2]], c[:, [2, 0]]]), axis=1)
    edges, count = np.unique(e, axis=0, return_counts=True)
    mid = m.vertices[edges].mean(axis=1)
    on_outline = (np.isclose(mid[:, 0], 0) | np.isclose(mid[:, 0], 4) | np.isclose(mid[:, 1], 0)
                  | np.isclose(mid[:, 1], 3))
    assert np.all(count[on_outline] == 1) and np.all(count[~on_outline] == 2)
    # the triangles are well shaped: 4 sqrt(3) area / sum of squared sides, 1 when equilateral
    t = m.vertices[c]
    sides = (np.linalg.norm(t - np.roll(t, 1, axis=1), axis=2) ** 2).sum(axis=1)
    quality = 4 * np.sqrt(3) * m.elem_area[floor] / sides
    assert quality.min() > 0.4 and np.median(quality) > 0.9


def test_axis_parallel_footprint_keeps_the_grid(write_scene):
    """A block square to the room leaves the floor a tensor grid (quads), as before."""
    text, _ = _rotated_block_scene(0.0)
    m = build_mesh(load_scene(write_scene(text)), 0.08, 0.02)
    floor = ((m.patch_surface == 0) & (m.patch_normal[:, 2] > 0.5))[m.elem_patch]
    assert np.all(m.elem_corners[floor][:, 3] >= 0)
