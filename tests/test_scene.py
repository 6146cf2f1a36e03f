"""Scene loading: units, primitives, mesh files with material names."""

import numpy as np
import pytest

from radiosity.scene.errors import InputError
from radiosity.scene.load import load_scene


def test_units_convert_to_metres(write_scene):
    path = write_scene("""
        [scene]
        length_unit = "cm"
        [materials.w]
        reflectance = 0.5
        emittance = 1
        [[surfaces]]
        box = { min = [0, 0, 0], max = [600, 400, 300] }
        material = "w"
    """)
    scene = load_scene(path)
    pts = np.concatenate(scene.surfaces[0].polygons)
    assert np.allclose(pts.max(axis=0), [6, 4, 3])
    assert scene.unit_scale == 0.01


def test_box_normals_face_inward(write_scene):
    from radiosity.scene.geometry import polygon_normal_area

    scene = load_scene(write_scene("""
        [materials.w]
        emittance = 1
        [[surfaces]]
        box = { min = [0, 0, 0], max = [2, 2, 2] }
        material = "w"
    """))
    for poly in scene.surfaces[0].polygons:
        n, area = polygon_normal_area(poly)
        assert area == pytest.approx(4.0)
        assert np.dot(np.array([1, 1, 1]) - poly.mean(axis=0), n) > 0


def test_obj_material_names_map_to_materials(tmp_path, write_scene):
    (tmp_path / "f.mtl").write_text("newmtl wood\nKd 0.5 0.3 0.1\nnewmtl metal\nKd 0.6 0.6 0.6\n")
    (tmp_path / "f.obj").write_text(
        "mtllib f.mtl\nv 0 0 0\nv 100 0 0\nv 100 100 0\nv 0 100 0\nv 0 0 100\nv 100 0 100\n"
        "usemtl wood\nf 1 2 3\nf 1 3 4\nusemtl metal\nf 1 2 6\nf 1 6 5\n")
    scene = load_scene(write_scene("""
        [materials.wood]
        reflectance = 0.4
        emittance = 1
        [materials.steel]
        reflectance = 0.6
        [[surfaces]]
        mesh = "f.obj"
        length_unit = "cm"
        materials = { metal = "steel" }
    """))
    surf = scene.surfaces[0]
    names = [scene.materials[i].name for i in surf.material_ids]
    assert sorted(set(names)) == ["steel", "wood"]
    assert np.concatenate(surf.polygons).max() == pytest.approx(1.0)


def test_obj_unknown_material_is_an_error(tmp_path, write_scene):
    (tmp_path / "f.mtl").write_text("newmtl plastic\nKd 0.5 0.5 0.5\n")
    (tmp_path / "f.obj").write_text("mtllib f.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nusemtl plastic\nf 1 2 3\n")
    path = write_scene("""
        [materials.w]
        emittance = 1
        [[surfaces]]
        mesh = "f.obj"
    """)
    with pytest.raises(InputError, match="plastic"):
        load_scene(path)
