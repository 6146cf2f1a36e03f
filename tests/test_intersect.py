"""Tests of the ray engine's intersector (`raytrace.intersect`) and samplers (`.sampling`)."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from scipy import stats

from raytrace.intersect import Hits, Intersector
from raytrace.sampling import (cosine_hemisphere, frame_from_normal, sample_parallelogram,
                               sample_triangle, stratified_2d)


def box_triangles(lo, hi) -> np.ndarray:
    """(12, 3, 3) triangles of an axis-aligned box, right-hand normals pointing outwards."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    corners = lo + corners * (hi - lo)  # index = 4 x + 2 y + z
    quads = [(0, 1, 3, 2), (4, 6, 7, 5),  # x = lo, x = hi
             (0, 4, 5, 1), (2, 3, 7, 6),  # y = lo, y = hi
             (0, 2, 6, 4), (1, 5, 7, 3)]  # z = lo, z = hi
    tris = []
    for a, b, c, d in quads:
        tris += [(a, b, c), (a, c, d)]
    tris = corners[np.array(tris)]
    # sanity: outward orientation
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    assert np.all(np.einsum("ij,ij->i", n, tris.mean(axis=1) - 0.5 * (lo + hi)) > 0)
    return tris


def distance_to_box_from_inside(o, d, lo, hi):
    """(m,) exact distance along unit d from o (inside the box) to the box boundary."""
    with np.errstate(divide="ignore"):
        t = np.where(d > 0, (hi - o) / d, np.where(d < 0, (lo - o) / d, np.inf))
    return t.min(axis=1)


def unit_directions(rng, m):
    d = rng.normal(size=(m, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


@pytest.fixture(scope="module")
def cube():
    return Intersector(box_triangles([0, 0, 0], [1, 1, 1]))


# --- Intersector ---------------------------------------------------------------------------------


def test_every_ray_from_the_centre_hits_a_back_face(cube):
    rng = np.random.default_rng(1)
    d = unit_directions(rng, 20_000)
    o = np.full_like(d, 0.5)
    hits = cube.intersect(o, d)
    assert isinstance(hits, Hits)
    assert cube.triangle_count == 12
    assert hits.triangle.dtype == np.int64 and hits.t.dtype == np.float64
    assert np.all(hits.hit)
    np.testing.assert_allclose(hits.t, distance_to_box_from_inside(o, d, 0.0, 1.0), atol=1e-6)
    assert np.all(hits.backface)
    # the hit point lies on the reported triangle's face plane
    p = o + hits.t[:, None] * d
    face = hits.triangle // 2  # faces x-, x+, y-, y+, z-, z+
    axis, side = face // 2, (face % 2).astype(float)
    np.testing.assert_allclose(p[np.arange(len(p)), axis], side, atol=1e-6)


def test_interior_points_and_unnormalised_directions(cube):
    rng = np.random.default_rng(2)
    o = rng.uniform(0.05, 0.95, size=(5000, 3))
    d = unit_directions(rng, 5000)
    scale = rng.uniform(1e-3, 1e3, size=(5000, 1))
    hits = cube.intersect(o, d * scale)  # t is in metres whatever |d|
    np.testing.assert_allclose(hits.t, distance_to_box_from_inside(o, d, 0.0, 1.0), atol=1e-6)
    assert np.all(hits.backface)


def test_rays_from_outside_hit_front_faces(cube):
    rng = np.random.default_rng(3)
    target = rng.uniform(0.1, 0.9, size=(5000, 3))
    d = unit_directions(rng, 5000)
    o = target - 3.0 * d  # start outside, aim at an interior point
    hits = cube.intersect(o, d)
    assert np.all(hits.hit)
    assert not np.any(hits.backface)
    # exit distance backwards from the target gives the entry distance
    entry = 3.0 - distance_to_box_from_inside(target, -d, 0.0, 1.0)
    np.testing.assert_allclose(hits.t, entry, atol=1e-6)


def test_misses_are_minus_one_and_inf(cube):
    rng = np.random.default_rng(4)
    d = unit_directions(rng, 1000)
    o = 0.5 + 2.0 * d  # outside, pointing away
    hits = cube.intersect(o, d)
    assert np.all(hits.triangle == -1)
    assert np.all(np.isinf(hits.t))
    assert not np.any(hits.backface)
    assert not np.any(cube.occluded(o, d, np.inf))


def test_tmin_and_tmax_are_respected():
    inner = box_triangles([0, 0, 0], [1, 1, 1])
    outer = box_triangles([-1, -1, -1], [2, 2, 2])  # the inner box scaled 3x about its centre
    scene = Intersector(np.concatenate([inner, outer]))
    rng = np.random.default_rng(5)
    d = unit_directions(rng, 4000)
    o = np.full_like(d, 0.5)
    t1 = distance_to_box_from_inside(o, d, 0.0, 1.0)

    first = scene.intersect(o, d)
    assert np.all(first.triangle < 12)
    np.testing.assert_allclose(first.t, t1, atol=1e-6)

    beyond = scene.intersect(o, d, tmin=t1 + 1e-3)  # per-ray tmin skips the inner box
    assert np.all(beyond.triangle >= 12)
    np.testing.assert_allclose(beyond.t, 3.0 * t1, atol=1e-6)

    short = scene.intersect(o, d, tmax=t1 - 1e-3)
    assert not np.any(short.hit)
    scalar = scene.intersect(o, d, tmin=0.1, tmax=0.45)  # t1 >= 0.5 everywhere
    assert not np.any(scalar.hit)
    window = scene.intersect(o, d, tmin=t1 + 1e-3, tmax=3.0 * t1 - 1e-3)
    assert not np.any(window.hit)


def test_occluded_agrees_with_intersect():
    rng = np.random.default_rng(6)
    boxes = []
    for _ in range(30):
        lo = rng.uniform(-2, 2, size=3)
        boxes.append(box_triangles(lo, lo + rng.uniform(0.1, 1.0, size=3)))
    scene = Intersector(np.concatenate(boxes))
    o = rng.uniform(-3, 3, size=(20_000, 3))
    d = rng.normal(size=(20_000, 3))
    tmax = rng.uniform(0.0, 6.0, size=20_000)
    hits = scene.intersect(o, d)
    blocked = scene.occluded(o, d, tmax)
    clear_cut = np.abs(hits.t - tmax) > 1e-4  # away from float32 ties at tmax
    assert np.array_equal(blocked[clear_cut], (hits.t < tmax)[clear_cut])
    assert 0.1 < blocked.mean() < 0.9  # the test is not vacuous
    # scalar tmax and tmin
    assert np.array_equal(scene.occluded(o, d, np.inf), hits.hit)
    lo = scene.occluded(o, d, np.inf, tmin=0.5)
    assert np.array_equal(lo, scene.intersect(o, d, tmin=0.5).hit)


def test_precision_far_from_the_origin():
    shift = np.array([4000.0, -2500.0, 1200.0])
    scene = Intersector(box_triangles(shift, shift + 1.0))
    rng = np.random.default_rng(7)
    d = unit_directions(rng, 5000)
    o = shift + rng.uniform(0.1, 0.9, size=(5000, 3))
    hits = scene.intersect(o, d)
    assert np.all(hits.hit)
    np.testing.assert_allclose(hits.t, distance_to_box_from_inside(o, d, shift, shift + 1.0),
                               atol=1e-6)


def test_bad_input_and_empty_scene(cube):
    with pytest.raises(ValueError):
        Intersector(np.zeros((4, 3)))
    with pytest.raises(ValueError):
        cube.intersect(np.zeros((2, 3)), np.zeros((2, 3)))
    empty = Intersector(np.zeros((0, 3, 3)))
    hits = empty.intersect(np.zeros((3, 3)), np.ones((3, 3)))
    assert empty.triangle_count == 0 and np.all(hits.triangle == -1)
    assert not np.any(empty.occluded(np.zeros((3, 3)), np.ones((3, 3)), 1.0))


def test_missing_embreex_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "embreex", None)
    monkeypatch.setitem(sys.modules, "embreex.rtcore_scene", None)
    monkeypatch.setitem(sys.modules, "embreex.mesh_construction", None)
    with pytest.raises(RuntimeError, match="pip install embreex"):
        Intersector(box_triangles([0, 0, 0], [1, 1, 1]))


# --- samplers ------------------------------------------------------------------------------------


def test_cosine_hemisphere_moments_and_density():
    rng = np.random.default_rng(11)
    m = 200_000
    w = cosine_hemisphere(rng.random(m), rng.random(m))
    assert w.shape == (m, 3)
    np.testing.assert_allclose(np.linalg.norm(w, axis=1), 1.0, atol=1e-12)
    assert np.all(w[:, 2] >= 0)
    # pdf = cos / pi: E[cos] = 2/3, E[cos^2] = 1/2, E[x] = E[y] = 0
    assert abs(w[:, 2].mean() - 2.0 / 3.0) < 3e-3
    assert abs((w[:, 2] ** 2).mean() - 0.5) < 3e-3
    assert abs(w[:, 0].mean()) < 3e-3 and abs(w[:, 1].mean()) < 3e-3
    # under pdf = cos / pi, cos^2(theta) and phi are independent and uniform: chi-square on a grid
    c2 = w[:, 2] ** 2
    phi = np.arctan2(w[:, 1], w[:, 0]) % (2 * np.pi)
    counts, _, _ = np.histogram2d(c2, phi, bins=[10, 8], range=[[0, 1], [0, 2 * np.pi]])
    assert stats.chisquare(counts.ravel()).pvalue > 1e-3


def test_stratified_2d_puts_one_sample_per_cell():
    rng = np.random.default_rng(12)
    s = stratified_2d(7, 5, rng)
    assert s.shape == (35, 2)
    assert np.all((s >= 0) & (s < 1))
    cells = np.floor(s * [7, 5]).astype(int)
    assert len({tuple(c) for c in cells}) == 35


def test_frame_from_normal_is_orthonormal():
    rng = np.random.default_rng(13)
    n = unit_directions(rng, 10_000)
    n = np.concatenate([n, [[0, 0, 1], [0, 0, -1], [0, 0, -1 + 1e-12], [1, 0, 0], [0, -1, 0]]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    t, b = frame_from_normal(n)
    for v in (t, b):
        np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-9)
    for u, v in ((t, b), (t, n), (b, n)):
        np.testing.assert_allclose(np.einsum("ij,ij->i", u, v), 0.0, atol=1e-9)
    np.testing.assert_allclose(np.cross(t, b), n, atol=1e-9)


def test_surface_samplers_are_uniform():
    rng = np.random.default_rng(14)
    m = 100_000
    v0, v1, v2 = np.array([0.0, 0, 0]), np.array([2.0, 0, 0]), np.array([0.0, 1, 0])
    p = sample_triangle(v0, v1, v2, rng.random(m), rng.random(m))
    assert p.shape == (m, 3)
    assert np.all(p[:, 0] >= 0) and np.all(p[:, 1] >= 0) and np.all(p[:, 0] / 2 + p[:, 1] <= 1)
    np.testing.assert_allclose(p.mean(axis=0), (v0 + v1 + v2) / 3, atol=5e-3)
    # uniform: the sub-triangle at the v0 corner with half the legs holds a quarter of the points
    assert abs(np.mean(p[:, 0] / 2 + p[:, 1] < 0.5) - 0.25) < 5e-3
    # per-row triangles broadcast
    many = sample_triangle(np.zeros((m, 3)), np.tile(v1, (m, 1)), v2, rng.random(m), rng.random(m))
    assert many.shape == (m, 3)

    o, a, b = np.array([1.0, 1, 1]), np.array([2.0, 0, 0]), np.array([0.5, 1, 0])
    q = sample_parallelogram(o, a, b, rng.random(m), rng.random(m))
    np.testing.assert_allclose(q.mean(axis=0), o + 0.5 * (a + b), atol=1e-2)
    np.testing.assert_allclose(q[:, 2], 1.0)


def test_grazing_hits_get_a_finite_distance():
    # rays at |cos| ~ 1e-10 to a triangle in z = 0, crossing its plane inside it at t = 1
    scene = Intersector(np.array([[[-1.0, -1, 0], [1, -1, 0], [0, 1, 0]]]))
    y = np.linspace(-0.5, 0.5, 11)
    o = np.stack([np.full_like(y, -1.0), y, np.full_like(y, -1e-10)], axis=1)
    d = np.tile([1.0, 0.0, 1e-10], (11, 1))
    hits = scene.intersect(o, d)
    assert np.all(hits.hit)
    np.testing.assert_allclose(hits.t, 1.0, atol=1e-5)  # Embree's float32 distance
    assert np.all(hits.backface)  # from below: against the triangle's +z normal


def test_threads_give_the_same_answers():
    tri = np.concatenate([box_triangles([0, 0, 0], [1, 1, 1]), box_triangles([2, 0, 0], [3, 1, 2])])
    one, two = Intersector(tri, threads=1), Intersector(tri, threads=2)
    assert one.threads == 1 and two.threads == 2
    rng = np.random.default_rng(8)
    o = rng.uniform(-1, 4, size=(50_000, 3))
    d = rng.normal(size=(50_000, 3))
    a, b = one.intersect(o, d), two.intersect(o, d)
    assert np.array_equal(a.triangle, b.triangle) and np.array_equal(a.t, b.t)
    assert np.array_equal(a.backface, b.backface)
    assert np.array_equal(one.occluded(o, d, 1.0), two.occluded(o, d, 1.0))
