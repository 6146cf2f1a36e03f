"""Vertex values for display (radiosity.results.reconstruct): exact for a linear field, on a polygon's
outline and around a box's footprint too; bounded next to a step; no seams at T-vertices, nested
ones included."""

import numpy as np
import pytest

from radiosity.mesh.refine import hanging_vertices, refine_mesh
from radiosity.mesh.build import Mesh, corner_geometry
from radiosity.results.reconstruct import EXTRAPOLATION_MARGIN, outline_vertices, vertex_values


def grid(nx, ny, h=0.1):
    """An nx x ny grid of h-square quads in z = 0: (vertices (nv, 3), corners (ne, 4))."""
    x, y = np.meshgrid(np.arange(nx + 1) * h, np.arange(ny + 1) * h, indexing="ij")
    vertices = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], 1)
    idx = np.arange((nx + 1) * (ny + 1)).reshape(nx + 1, ny + 1)
    corners = np.array([[idx[i, j], idx[i + 1, j], idx[i + 1, j + 1], idx[i, j + 1]]
                        for i in range(nx) for j in range(ny)], dtype=np.int64)
    return vertices, corners


def linear(p):
    return 5.0 + 20.0 * p[:, 0] - 7.0 * p[:, 1]  # > 0 over the grids below


def test_a_linear_field_is_exact_everywhere_outline_included():
    v, c = grid(6, 4)
    centroid, _, area = corner_geometry(v, c)
    hidden = np.zeros(len(c), bool)
    got = vertex_values(v, c, area, hidden, np.zeros((0, 3), np.int64), linear(centroid))
    assert np.allclose(got, linear(v), rtol=0, atol=1e-9)
    # the plain average would show the outline half an element's change off
    on = outline_vertices(c, ~hidden, np.zeros((0, 3), np.int64), len(v))
    assert on.sum() == 2 * (6 + 4)


def test_a_hidden_footprint_is_an_outline_too():
    v, c = grid(6, 6)
    centroid, _, area = corner_geometry(v, c)
    hidden = (np.abs(centroid[:, 0] - 0.3) < 0.1) & (np.abs(centroid[:, 1] - 0.3) < 0.1)
    assert hidden.sum() == 4
    got = vertex_values(v, c, area, hidden, np.zeros((0, 3), np.int64), linear(centroid))
    seen = np.unique(c[~hidden])
    assert np.allclose(got[seen], linear(v[seen]), rtol=0, atol=1e-9)


def test_extrapolation_is_bounded_next_to_a_step():
    v, c = grid(6, 4)
    centroid, _, area = corner_geometry(v, c)
    values = np.where(centroid[:, 0] < 0.1, 1000.0, 1.0)  # a bright column along one edge
    got = vertex_values(v, c, area, np.zeros(len(c), bool), np.zeros((0, 3), np.int64), values)
    span = values.max() - values.min()
    assert got.min() >= 0.0
    assert got.max() <= values.max() + EXTRAPOLATION_MARGIN * span + 1e-9
    assert np.all(np.isfinite(got))


def _mesh(v, c):
    centroid, normal, area = corner_geometry(v, c)
    n = len(c)
    return Mesh(vertices=v, elem_corners=c, elem_area=area, elem_centroid=centroid,
                elem_normal=normal, elem_patch=np.arange(n), patch_corners=c, patch_area=area,
                patch_centroid=centroid, patch_normal=normal, patch_surface=np.zeros(n, np.int64),
                patch_material=np.zeros(n, np.int64), patch_polygon=np.zeros(n, np.int64))


@pytest.mark.parametrize("split_again", [False, True])
def test_t_vertices_nested_or_not_leave_no_seam(split_again):
    """Two quads; the right one split, then (optionally) its child on the shared edge split
    again: every midpoint on the unsplit quad's edge is a T-vertex, and the display along the
    edge is the same from both sides (linear between the unsplit quad's corners)."""
    v, c = grid(2, 1)
    mesh = _mesh(v, c)
    midpoints = {}
    right = mesh.elem_centroid[:, 0] > 0.1
    mesh, _ = refine_mesh(mesh, right, midpoints)
    if split_again:
        touching = (mesh.elem_centroid[:, 0] > 0.1) & (mesh.elem_centroid[:, 0] < 0.15) & (mesh.elem_centroid[:, 1] < 0.05)
        assert touching.sum() == 1
        mesh, _ = refine_mesh(mesh, touching, midpoints)
    hanging = hanging_vertices(mesh.elem_corners, midpoints)
    on_edge = np.flatnonzero((np.abs(mesh.vertices[:, 0] - 0.1) < 1e-12)
                             & (mesh.vertices[:, 1] > 1e-12) & (mesh.vertices[:, 1] < 0.1 - 1e-12))
    assert set(on_edge.tolist()) <= set(hanging[:, 0].tolist())
    assert len(on_edge) == (2 if split_again else 1)
    rng = np.random.default_rng(1)
    values = rng.uniform(1.0, 2.0, mesh.n_elements)
    got = vertex_values(mesh.vertices, mesh.elem_corners, mesh.elem_area, np.zeros(mesh.n_elements, bool),
                        hanging, values)
    a, b = [int(np.flatnonzero(np.all(np.abs(mesh.vertices - p) < 1e-12, axis=1))[0])
            for p in ([0.1, 0.0, 0.0], [0.1, 0.1, 0.0])]
    y = mesh.vertices[on_edge, 1] / 0.1
    assert np.allclose(got[on_edge], (1 - y) * got[a] + y * got[b], rtol=1e-12)


def test_a_linear_field_is_exact_on_a_refined_mesh():
    """Split a patch of a grid twice over (large elements beside small ones, T-vertices): every
    vertex still shows a linear field exactly. The area-weighted average would not: around a
    vertex where a large element meets small ones it is the value at their weighted centroid,
    a fraction of an element away."""
    v, c = grid(6, 6)
    mesh = _mesh(v, c)
    midpoints = {}
    centre = (np.abs(mesh.elem_centroid[:, 0] - 0.3) < 0.1) & (np.abs(mesh.elem_centroid[:, 1] - 0.3) < 0.1)
    mesh, _ = refine_mesh(mesh, centre, midpoints)
    corner = (mesh.elem_centroid[:, 0] < 0.25) & (mesh.elem_centroid[:, 1] < 0.25) & (mesh.elem_area < 0.005)
    mesh, _ = refine_mesh(mesh, corner, midpoints)
    hanging = hanging_vertices(mesh.elem_corners, midpoints)
    assert len(hanging) > 0
    hidden = np.zeros(mesh.n_elements, bool)
    got = vertex_values(mesh.vertices, mesh.elem_corners, mesh.elem_area, hidden, hanging,
                        linear(mesh.elem_centroid))
    assert np.allclose(got, linear(mesh.vertices), rtol=0, atol=1e-9)
    plain = np.zeros(len(mesh.vertices))
    weight = np.zeros(len(mesh.vertices))
    for k in range(4):
        np.add.at(plain, mesh.elem_corners[:, k], linear(mesh.elem_centroid) * mesh.elem_area)
        np.add.at(weight, mesh.elem_corners[:, k], mesh.elem_area)
    assert np.abs(plain / weight - linear(mesh.vertices)).max() > 0.05  # what this test guards


def test_interior_vertices_stay_within_their_ring():
    """Next to a step the plane is clipped to its ring's values: no overshoot inside a polygon."""
    v, c = grid(6, 6)
    centroid, _, area = corner_geometry(v, c)
    values = np.where(centroid[:, 0] + 0.3 * centroid[:, 1] < 0.3, 1000.0, 1.0)
    got = vertex_values(v, c, area, np.zeros(len(c), bool), np.zeros((0, 3), np.int64), values)
    on = outline_vertices(c, np.ones(len(c), bool), np.zeros((0, 3), np.int64), len(v))
    assert got[~on].min() >= 1.0 - 1e-9 and got[~on].max() <= 1000.0 + 1e-9


def _extrapolate_loop(out, outline, vertices, corners, visible, flat):
    """The per-vertex loop `reconstruct._extrapolate` was before it was vectorised (kept here
    as the reference: an SVD and `np.linalg.lstsq` per outline vertex)."""
    from radiosity.results.reconstruct import _corner_means

    ne = len(corners)
    rows = np.repeat(np.arange(ne), 4)
    cols = corners.ravel()
    ok = (cols >= 0) & np.repeat(visible, 4)
    rows, cols = rows[ok], cols[ok]
    order = np.argsort(cols, kind="stable")
    v_sorted, e_sorted = cols[order], rows[order]
    start = np.searchsorted(v_sorted, np.arange(len(vertices) + 1))
    centroid = _corner_means(vertices, corners)
    for v in np.flatnonzero(outline):
        ring = e_sorted[start[v]:start[v + 1]]
        if len(ring) == 0:
            continue
        verts = corners[ring].ravel()
        verts = np.unique(verts[verts >= 0])
        stencil = np.unique(np.concatenate([e_sorted[start[u]:start[u + 1]] for u in verts]))
        if len(stencil) < 3:
            continue
        x = centroid[stencil] - vertices[v]
        _, s, vt = np.linalg.svd(x - x.mean(0), full_matrices=False)
        if s[1] <= 1e-9 * max(s[0], 1e-300):
            continue
        A = np.column_stack([np.ones(len(stencil)), x @ vt[0], x @ vt[1]])
        y = flat[stencil]
        coef, *_ = np.linalg.lstsq(A, y, rcond=None)
        lo, hi = y.min(0), y.max(0)
        margin = EXTRAPOLATION_MARGIN * (hi - lo)
        value = np.clip(coef[0], lo - margin, hi + margin)
        out[v] = np.where(lo >= 0, np.maximum(value, 0.0), value)


def _meshes():
    """Outlined meshes: a jittered tilted grid with hidden elements and triangles, a refined one
    (T-vertices), a thin strip (near-collinear stencils), and the office's balanced mesh."""
    from radiosity.mesh.build import build_mesh
    from radiosity.scene import load_scene
    from radiosity.pipeline import scene_settings

    rng = np.random.default_rng(7)
    v, c = grid(9, 7)
    v = v + rng.uniform(-0.02, 0.02, v.shape) * [1, 1, 0]
    rot = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    v = v @ rot.T + [3.0, -2.0, 1.5]  # off the origin, in a tilted plane
    tri = rng.random(len(c)) < 0.3
    c = np.concatenate([c[~tri], np.c_[c[tri][:, :3], -np.ones(tri.sum(), np.int64)],
                        np.c_[c[tri][:, [0, 2, 3]], -np.ones(tri.sum(), np.int64)]])
    yield "jittered", v, c, rng.random(len(c)) < 0.15, np.zeros((0, 3), np.int64)
    v2, c2 = grid(6, 6)
    mesh = _mesh(v2, c2)
    midpoints = {}
    centre = (np.abs(mesh.elem_centroid[:, 0] - 0.3) < 0.1) & (mesh.elem_centroid[:, 1] < 0.2)
    mesh, _ = refine_mesh(mesh, centre, midpoints)
    yield ("refined", mesh.vertices, mesh.elem_corners, np.zeros(mesh.n_elements, bool),
           hanging_vertices(mesh.elem_corners, midpoints))
    v3, c3 = grid(12, 1, h=0.05)
    yield "strip", v3 * [1, 1e-3, 1], c3, np.zeros(len(c3), bool), np.zeros((0, 3), np.int64)
    from pathlib import Path

    scene = load_scene(Path(__file__).resolve().parents[1] / "sample_rooms/office/scene.toml")
    s = scene_settings(scene)
    m = build_mesh(scene, s.max_patch_area, s.max_element_area)
    hidden = np.random.default_rng(3).random(m.n_elements) < 0.05
    yield "office", m.vertices, m.elem_corners, hidden, np.zeros((0, 3), np.int64)


def test_vectorised_extrapolation_equals_the_loop():
    """`_extrapolate` against the per-vertex SVD + lstsq loop it replaced, on every outline
    vertex of four meshes, for a linear field, a smooth one, a step and signed random values
    (3 channels): within 1e-12 of the values' scale (the two solve the same least squares in
    other bases, so they differ by rounding only)."""
    from radiosity.results.reconstruct import _extrapolate

    rng = np.random.default_rng(11)
    checked = 0
    for name, v, c, hidden, hanging in _meshes():
        visible = ~hidden
        outline = outline_vertices(c, visible, hanging, len(v))
        from radiosity.results.reconstruct import _corner_means

        p = _corner_means(v, c)
        fields = np.stack([linear(p), np.exp(np.sin(7 * p[:, 0]) + p[:, 1] ** 2),
                           np.where(p[:, 0] + p[:, 2] < np.median(p[:, 0] + p[:, 2]), 100.0, 1.0)], 1)
        for flat in (fields, rng.normal(size=(len(c), 3))):
            start = rng.normal(size=(len(v), 3))
            new, old = start.copy(), start.copy()
            _extrapolate(new, outline, v, c, visible, flat)
            _extrapolate_loop(old, outline, v, c, visible, flat)
            scale = np.abs(flat).max(0)
            assert np.all(np.abs(new - old) <= 1e-12 * scale), name
            changed = np.any(old != start, axis=1)
            checked += changed.sum()
            assert np.array_equal(changed, np.any(new != start, axis=1)), name
    assert checked > 500
