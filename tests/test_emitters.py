"""Direct light from emitting surfaces by shadow rays (radiosity.transport.emitting_surfaces): flux onto a floor and
into a blocker against Lambert's closed forms; the system then carries only reflected light,
and a scene with a mirror keeps its emitters in the extended form factors."""

import math

import numpy as np
import pytest

from radiosity.transport import emitting_surfaces as emitters
from radiosity.pipeline import scene_settings, solve_scene
from radiosity.scene.load import load_scene

#: flux landing on a surface against its closed form (4 points per 10 cm element, 64
#: visibility targets on the emitter)
FLUX_TOLERANCE = 0.005


def coaxial_square(half_side, distance):
    """Form factor from a differential area to a coaxial parallel square (Howell C-4 by
    quarters): 4 (1 / 2 pi) 2 A / sqrt(1 + A^2) atan(A / sqrt(1 + A^2)), A = half_side / d."""
    a = half_side / distance
    r = a / math.sqrt(1 + a * a)
    return 4 / (2 * math.pi) * 2 * r * math.atan(r)


SCENE = """
[materials.black]
reflectance = 0.0
[materials.panel]
reflectance = 0.0
emittance = 10000
[[surfaces]]
name = "floor"
polygon = [[-2, -2, 0], [2, -2, 0], [2, 2, 0], [-2, 2, 0]]
material = "black"
[[surfaces]]
name = "panel"
polygon = [[-0.025, -0.025, 1], [-0.025, 0.025, 1], [0.025, 0.025, 1], [0.025, -0.025, 1]]
material = "panel"
"""
BLOCKER = """
[[surfaces]]
name = "blocker"
polygon = [[-0.25, -0.25, 0.5], [0.25, -0.25, 0.5], [0.25, 0.25, 0.5], [-0.25, 0.25, 0.5]]
material = "black"
"""


def flux(sol, name):
    sid = sol.summary["surfaces"].index(name)
    m = (sol.surface_id == sid) & ~sol.hidden
    return float((sol.area[m] * sol.illuminance[m]).sum())


@pytest.mark.parametrize("backend", ["raycast", "hemicube"])
def test_flux_onto_a_floor_and_into_a_blocker(write_scene, backend):
    """A 5 cm panel 1 m above a 4 m floor, then a 0.5 m blocker half way: the floor takes
    E A F(floor) without it and E A (F(floor) - F(blocker)) with it; the blocker E A F(blocker)."""
    emitted = 10000 * 0.05**2
    settings = dict(backend=backend, max_patch_area=0.04, max_element_area=0.01)
    scene = load_scene(write_scene(SCENE))
    sol = solve_scene(scene, scene_settings(scene, **settings), workers=1, use_cache=False)
    assert "emitter_light" in sol.summary["stages"]["ran"]
    assert sol.summary["emitters"]["method"] == "shadow_rays"
    f_floor = coaxial_square(2, 1)
    assert flux(sol, "floor") == pytest.approx(emitted * f_floor, rel=FLUX_TOLERANCE)

    scene = load_scene(write_scene(SCENE + BLOCKER, "blocked.toml"))
    sol = solve_scene(scene, scene_settings(scene, **settings), workers=1, use_cache=False)
    f_block = coaxial_square(0.25, 0.5)
    assert flux(sol, "blocker") == pytest.approx(emitted * f_block, rel=FLUX_TOLERANCE)
    assert flux(sol, "floor") == pytest.approx(emitted * (f_floor - f_block), rel=FLUX_TOLERANCE)


def test_point_factors_clip_to_the_hemisphere():
    """A unit square standing on the tangent plane, and the same square reaching as far below
    it: the part below is not seen, so both give the same factor."""
    up = emitters.EmittingPolygon(np.array([[0.5, 0.5, 0], [0.5, -0.5, 0], [0.5, -0.5, 1], [0.5, 0.5, 1.0]]),
                                  np.array([-1.0, 0, 0]), np.ones(3), np.zeros((0, 3)), np.zeros(0))
    through = emitters.EmittingPolygon(np.array([[0.5, 0.5, -1], [0.5, -0.5, -1], [0.5, -0.5, 1], [0.5, 0.5, 1.0]]),
                                       np.array([-1.0, 0, 0]), np.ones(3), np.zeros((0, 3)), np.zeros(0))
    x, n = np.zeros((1, 3)), np.array([[0, 0, 1.0]])
    # the defining integral, cos1 cos2 / (pi r^2) = 0.5 z / (pi r^4), by a fine trapezoid rule
    y, z = np.linspace(-0.5, 0.5, 2001), np.linspace(0.0, 1.0, 2001)
    Y, Z = np.meshgrid(y, z)
    exact = np.trapezoid(np.trapezoid(0.5 * Z / (math.pi * (0.25 + Y**2 + Z**2) ** 2), y, axis=1), z)
    assert exact == pytest.approx(0.190136, rel=1e-5)
    assert emitters.point_factors(x, n, up)[0] == pytest.approx(exact, rel=1e-6)
    assert emitters.point_factors(x, n, through)[0] == pytest.approx(exact, rel=1e-6)


def test_mirror_scene_casts_emitters_and_their_images(write_scene):
    """With a mirror the emitters' light is still cast by shadow rays, by way of the mirror as
    an image emitter too (radiosity.transport.image_emitters; tests/test_image_emitters.py
    checks it against the integrals)."""
    scene = load_scene(write_scene(SCENE.replace('[materials.black]\nreflectance = 0.0', '''[materials.black]
reflectance = 0.0
[materials.mirror]
specular = 0.9''') + """
[[surfaces]]
name = "mirror"
polygon = [[1, -1, 1.5], [1, 1, 1.5], [1, 1, 0.1], [1, -1, 0.1]]
material = "mirror"
"""))
    sol = solve_scene(scene, scene_settings(scene, backend="raycast", max_element_area=0.25), workers=1,
                      use_cache=False)
    assert "emitter_light" in sol.summary["stages"]["ran"]
    assert sol.summary["emitters"]["image_chains"] == 1
    assert sol.caustic.max() > 0
