"""Tests of the closed-form and quadrature form factors (`radiosity.formfactors.analytic`)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate
from scipy.spatial.transform import Rotation

from radiosity.formfactors.analytic import (parallel_rectangles, perpendicular_rectangles,
                                            point_to_parallel_rectangle, point_to_polygon,
                                            polygon_to_polygon)


def rectangle(origin, u, v):
    """(4, 3) rectangle origin, origin + u, origin + u + v, origin + v: front normal along u x v."""
    origin, u, v = (np.asarray(x, float) for x in (origin, u, v))
    return np.array([origin, origin + u, origin + u + v, origin + v])


# --- Howell closed forms -------------------------------------------------------------------------


def test_howell_reference_values():
    assert parallel_rectangles(1.0, 1.0, 1.0) == pytest.approx(0.19982, abs=5e-6)
    assert perpendicular_rectangles(1.0, 1.0, 1.0) == pytest.approx(0.20004, abs=5e-6)
    assert point_to_parallel_rectangle(1.0, 1.0, 1.0) == pytest.approx(0.13853, abs=5e-6)


def test_howell_limits_and_reciprocity():
    # very close parallel plates see each other completely; far ones ~ A / (pi c^2)
    assert parallel_rectangles(1e3, 1e3, 1.0) == pytest.approx(1.0, abs=3e-3)
    assert parallel_rectangles(1.0, 2.0, 1e3) == pytest.approx(2.0 / (np.pi * 1e6), rel=1e-4)
    # perpendicular plates: w F12 = h F21
    assert 2.0 * perpendicular_rectangles(1.5, 2.0, 0.7) == pytest.approx(
        0.7 * perpendicular_rectangles(1.5, 0.7, 2.0), rel=1e-12)
    # a point under the corner of a huge rectangle sees a quarter of the hemisphere
    assert point_to_parallel_rectangle(1e8, 1e8, 1.0) == pytest.approx(0.25, abs=1e-7)


# --- point to polygon ----------------------------------------------------------------------------


def test_point_to_polygon_matches_corner_rectangle_formula():
    rng = np.random.default_rng(21)
    for _ in range(50):
        a, b, c = rng.uniform(0.05, 5.0, size=3)
        rot = Rotation.random(random_state=rng).as_matrix()
        p = rng.uniform(-10, 10, size=3)
        # rectangle at height c above p, one corner on p's normal, facing down towards p
        poly = rectangle([0, 0, c], [0, b, 0], [a, 0, 0]) @ rot.T + p
        f = point_to_polygon(p, rot[:, 2], poly)
        assert f == pytest.approx(point_to_parallel_rectangle(a, b, c), abs=1e-10)


def test_point_to_polygon_is_vectorised_and_uses_superposition():
    rng = np.random.default_rng(22)
    a, b, c = 2.0, 3.0, 1.3
    poly = rectangle([0, 0, c], [0, b, 0], [a, 0, 0])
    x = rng.uniform(0.01, a - 0.01, size=200)
    y = rng.uniform(0.01, b - 0.01, size=200)
    pts = np.stack([x, y, np.zeros_like(x)], axis=1)
    f = point_to_polygon(pts, np.tile([0.0, 0, 1], (200, 1)), poly)
    assert f.shape == (200,)
    # the point's normal cuts the rectangle into four corner rectangles
    expected = sum(point_to_parallel_rectangle(sx, sy, c)
                   for sx in (x, a - x) for sy in (y, b - y))
    np.testing.assert_allclose(f, expected, atol=1e-10)


def test_point_facing_away_or_behind_gets_zero():
    poly = rectangle([0, 0, 1], [0, 1, 0], [1, 0, 0])  # faces -z, at z = 1
    assert point_to_polygon([0, 0, 0], [0, 0, -1], poly) == 0.0  # point faces away
    assert point_to_polygon([0, 0, 2], [0, 0, -1], poly) == 0.0  # point behind the polygon
    # seen from behind, two-sided: same as from the front
    front = point_to_polygon([0, 0, 0], [0, 0, 1], poly)
    back = point_to_polygon([0, 0, 2], [0, 0, -1], poly, two_sided=True)
    assert front == pytest.approx(0.13853160599489298, abs=1e-12)
    assert back == pytest.approx(front, abs=1e-12)
    # a point in the polygon's plane, inside, outside and on a corner
    for q in ([0.5, 0.5, 1], [3, 2, 1], [0, 0, 1]):
        assert point_to_polygon(q, [0, 0, 1], poly, two_sided=True) == 0.0
        assert point_to_polygon(q, [0, 0, -1], poly) == 0.0


def _kernel_integral(p, n, origin, u, v):
    """Reference: integral over the part of the rectangle above p's tangent plane, by dblquad."""
    normal2 = np.cross(u, v) / np.linalg.norm(np.cross(u, v))
    area = np.linalg.norm(np.cross(u, v))

    def f(s, t):
        r = origin + s * u + t * v - p
        d2 = r @ r
        cos1 = max(r @ n, 0.0) / np.sqrt(d2)
        cos2 = max(-(r @ normal2), 0.0) / np.sqrt(d2)
        return cos1 * cos2 / (np.pi * d2) * area

    value, _ = integrate.dblquad(f, 0, 1, 0, 1, epsabs=1e-12, epsrel=1e-11)
    return value


def test_polygon_half_behind_the_tangent_plane():
    # a wall x = 1 spanning z in [-1, 1]: only its upper half is above the floor point's plane
    p, n = np.zeros(3), np.array([0.0, 0, 1])
    wall = rectangle([1, 0, -1], [0, 0, 2], [0, 1.5, 0])  # front normal -x, towards p
    upper = rectangle([1, 0, 0], [0, 0, 1], [0, 1.5, 0])
    f = point_to_polygon(p, n, wall)
    assert f == pytest.approx(point_to_polygon(p, n, upper), abs=1e-14)
    # the clipped edge runs along z = 0, where the kernel vanishes, so dblquad is accurate
    assert f == pytest.approx(_kernel_integral(p, n, np.array([1.0, 0, 0]),
                                               np.array([0.0, 0, 1]),
                                               np.array([0.0, 1.5, 0])), abs=1e-9)
    # a tilted point normal and a tilted polygon crossing its plane
    n2 = np.array([0.3, -0.2, 1.0]) / np.linalg.norm([0.3, -0.2, 1.0])
    origin, u, v = np.array([1.0, -0.5, -0.8]), np.array([0.2, 0.1, 2.0]), np.array([0.1, 1.7, 0])
    tilted = rectangle(origin, u, v)
    assert point_to_polygon(p, n2, tilted) == pytest.approx(
        _kernel_integral(p, n2, origin, u, v), abs=1e-7)


def test_non_convex_polygon_clipped_into_two_pieces():
    # a U (legs up) in the plane x = 1, facing -x; the plane z = 0 cuts off its two legs
    p, n = np.zeros(3), np.array([0.0, 0, 1])
    u_shape = np.array([[1, 0, -1], [1, 0, 1], [1, 1, 1], [1, 1, -0.5],
                        [1, 2, -0.5], [1, 2, 1], [1, 3, 1], [1, 3, -1]], float)
    legs = (rectangle([1, 0, 0], [0, 0, 1], [0, 1, 0]),
            rectangle([1, 2, 0], [0, 0, 1], [0, 1, 0]))
    expected = sum(point_to_polygon(p, n, leg) for leg in legs)
    assert point_to_polygon(p, n, u_shape) == pytest.approx(expected, abs=1e-13)


# --- polygon to polygon --------------------------------------------------------------------------


@pytest.mark.parametrize("a,b,c", [(1, 1, 1), (2, 0.5, 1), (0.3, 0.3, 2), (4, 3, 0.5)])
def test_polygon_to_polygon_parallel_rectangles(a, b, c):
    floor = rectangle([0, 0, 0], [a, 0, 0], [0, b, 0])  # faces +z
    ceiling = rectangle([0, 0, c], [0, b, 0], [a, 0, 0])  # faces -z
    assert polygon_to_polygon(floor, ceiling) == pytest.approx(parallel_rectangles(a, b, c),
                                                               rel=1e-4)


@pytest.mark.parametrize("l,w,h", [(1, 1, 1), (2, 1, 0.5), (0.5, 2, 1), (1, 0.2, 3)])
def test_polygon_to_polygon_perpendicular_rectangles(l, w, h):
    # common edge along x from 0 to l; rectangle 1 in z = 0 (y in [0, w]), rectangle 2 in y = 0
    floor = rectangle([0, 0, 0], [l, 0, 0], [0, w, 0])  # faces +z
    wall = rectangle([0, 0, 0], [0, 0, h], [l, 0, 0])  # faces +y
    assert polygon_to_polygon(floor, wall) == pytest.approx(perpendicular_rectangles(l, w, h),
                                                            rel=1e-4)
    assert polygon_to_polygon(wall, floor) == pytest.approx(perpendicular_rectangles(l, h, w),
                                                            rel=1e-4)


def test_polygon_to_polygon_converges_under_refinement():
    floor = rectangle([0, 0, 0], [1, 0, 0], [0, 1, 0])
    wall = rectangle([0, 0, 0], [0, 0, 1], [1, 0, 0])
    exact = perpendicular_rectangles(1, 1, 1)
    coarse = polygon_to_polygon(floor, wall, order=3, rtol=1e-4)
    fine = polygon_to_polygon(floor, wall, order=8, rtol=1e-8)
    assert abs(fine - exact) <= abs(coarse - exact) + 1e-15
    assert fine == pytest.approx(exact, rel=1e-7)


def test_polygon_to_polygon_reciprocity():
    rng = np.random.default_rng(31)
    checked = 0
    while checked < 8:
        # a random triangle below z = -0.1 and a random rectangle above z = 0.1 (their planes
        # may cut the other polygon, which puts a kink in the integrand)
        tri = rng.uniform(-1, 1, size=(3, 3))
        tri[:, 2] -= tri[:, 2].max() + 0.1
        rot = Rotation.random(random_state=rng).as_matrix()
        quad = rectangle(rng.uniform(-1, 0, 3), rng.uniform(0.2, 1.5) * rot[:, 0],
                         rng.uniform(0.2, 1.5) * rot[:, 1])
        quad[:, 2] += 0.1 - quad[:, 2].min()
        f12, f21 = polygon_to_polygon(tri, quad), polygon_to_polygon(quad, tri)
        if f12 < 1e-3:
            continue
        a1 = 0.5 * np.linalg.norm(np.cross(tri[1] - tri[0], tri[2] - tri[0]))
        a2 = np.linalg.norm(np.cross(quad[1] - quad[0], quad[3] - quad[0]))
        assert a1 * f12 == pytest.approx(a2 * f21, rel=1e-5)
        checked += 1


def test_polygon_to_polygon_non_convex_and_back_facing():
    # an L-shaped floor = two rectangles, under a parallel ceiling
    ceiling = rectangle([-1, -1, 1], [0, 4, 0], [4, 0, 0])  # faces -z
    l_shape = np.array([[0, 0, 0], [2, 0, 0], [2, 1, 0], [1, 1, 0], [1, 2, 0], [0, 2, 0]], float)
    parts = (rectangle([0, 0, 0], [2, 0, 0], [0, 1, 0]), rectangle([0, 1, 0], [1, 0, 0], [0, 1, 0]))
    f_parts = [polygon_to_polygon(part, ceiling) for part in parts]
    expected = (2 * f_parts[0] + 1 * f_parts[1]) / 3  # area-weighted
    assert polygon_to_polygon(l_shape, ceiling) == pytest.approx(expected, rel=1e-6)
    # polygons facing away from each other
    assert polygon_to_polygon(l_shape, ceiling[::-1]) == 0.0
    assert polygon_to_polygon(l_shape[::-1], ceiling) == 0.0


def test_bad_polygons_are_rejected():
    with pytest.raises(ValueError):
        point_to_polygon([0, 0, 0], [0, 0, 1], np.zeros((2, 3)))
    with pytest.raises(ValueError, match="planar"):
        point_to_polygon([0, 0, 0], [0, 0, 1], [[0, 0, 1], [1, 0, 1], [1, 1, 1.5], [0, 1, 1]])
    with pytest.raises(ValueError, match="degenerate"):
        polygon_to_polygon([[0, 0, 0], [1, 0, 0], [2, 0, 0]], rectangle([0, 0, 1], [1, 0, 0],
                                                                          [0, 1, 0]))


def test_polygon_to_polygon_when_one_plane_cuts_the_other_polygon():
    # a wall standing through the floor at y = y0: only the floor strip in front of the wall sees
    # it, and only the wall's part above the floor is seen; that is a pair sharing an edge
    floor = rectangle([0, 0, 0], [1, 0, 0], [0, 1, 0])  # faces +z
    y0 = 0.4321
    wall = rectangle([0, y0, -0.5], [0, 0, 1], [1, 0, 0])  # faces +y
    expected = (1 - y0) * perpendicular_rectangles(1, 1 - y0, 0.5)  # strip area (1 - y0) of 1
    assert polygon_to_polygon(floor, wall) == pytest.approx(expected, rel=1e-5)
    # a tilted pair whose planes cut each other's polygons: reciprocity still holds
    tilted = rectangle([0.2, 0.3, -0.3], [0.8, 0.1, 0.9], [-0.2, 0.7, 0.1])[::-1] + [0.9, 0, 0.2]
    n2 = np.cross(tilted[1] - tilted[0], tilted[3] - tilted[0])
    a2 = np.linalg.norm(n2)
    heights_2 = (floor - tilted[0]) @ (n2 / a2)
    assert heights_2.min() < 0 < heights_2.max() and tilted[:, 2].min() < 0 < tilted[:, 2].max()
    f12, f21 = polygon_to_polygon(floor, tilted), polygon_to_polygon(tilted, floor)
    assert f12 > 0.005
    assert 1.0 * f12 == pytest.approx(a2 * f21, rel=1e-5)
