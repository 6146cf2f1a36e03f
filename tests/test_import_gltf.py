"""glTF materials and KHR_lights_punctual lights (`radiosity.scene.exchange.gltf`): the raw
factors, the lights' candela against the point-source law, and broken files."""

from __future__ import annotations

import base64
import json
import math

import numpy as np
import pytest

from radiosity.scene.errors import InputError
from radiosity.scene.exchange.gltf import spot_falloff
from radiosity.scene.geometry import box_polygons
from radiosity.scene.load import load_scene
from raytrace.optics.colour import LUMINOUS


def _room_triangles():
    """A 4 x 4 x 3 m box, normals inward, as triangles per face: floor first."""
    faces = box_polygons(np.zeros(3), np.array([4.0, 4.0, 3.0]), inward=True)
    return [np.array([f[0], f[1], f[2]]) for f in faces] + [np.array([f[0], f[2], f[3]]) for f in faces]


def write_gltf(path, *, materials, lights=(), light_nodes=(), buffer_uri=None):
    """A glTF with one mesh (the room; the floor's triangles take material 0, the rest 1),
    the given materials (list of dicts) and KHR_lights_punctual lights placed by nodes."""
    tris = _room_triangles()
    floor = [0, 6]
    order = floor + [i for i in range(len(tris)) if i not in floor]
    prims, blobs, views, accessors = [], b"", [], []
    for group, mat in ((order[:2], 0), (order[2:], 1)):
        pos = np.concatenate([tris[i] for i in group]).astype(np.float32)
        off = len(blobs)
        blobs += pos.tobytes()
        views.append({"buffer": 0, "byteOffset": off, "byteLength": pos.nbytes})
        accessors.append({"bufferView": len(views) - 1, "componentType": 5126, "count": len(pos), "type": "VEC3",
                          "min": pos.min(axis=0).tolist(), "max": pos.max(axis=0).tolist()})
        prims.append({"attributes": {"POSITION": len(accessors) - 1}, "material": mat})
    uri = buffer_uri or ("data:application/octet-stream;base64," + base64.b64encode(blobs).decode())
    nodes = [{"name": "room", "mesh": 0}] + list(light_nodes)
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": list(range(len(nodes)))}],
           "nodes": nodes, "meshes": [{"name": "room", "primitives": prims}], "materials": materials,
           "buffers": [{"byteLength": len(blobs), "uri": uri}], "bufferViews": views, "accessors": accessors}
    if lights:
        doc["extensionsUsed"] = ["KHR_lights_punctual"]
        doc["extensions"] = {"KHR_lights_punctual": {"lights": list(lights)}}
    path.write_text(json.dumps(doc))


BLACK = {"name": "black", "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0}}


def _scene(tmp_path, gltf_kw, toml_extra=""):
    write_gltf(tmp_path / "room.gltf", **gltf_kw)
    (tmp_path / "scene.toml").write_text('[[surfaces]]\nmesh = "room.gltf"\n' + toml_extra)
    return load_scene(tmp_path / "scene.toml")


def test_materials_take_the_raw_factors(tmp_path):
    mats = [{"name": "floor", "pbrMetallicRoughness": {"baseColorFactor": [0.5371, 0.3113, 0.1009, 1],
                                                       "metallicFactor": 0.25, "roughnessFactor": 0.4}},
            {"name": "glow", "emissiveFactor": [0.3, 0.6, 0.9], "pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.2, 0.2, 1], "metallicFactor": 0},
             "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 40.0}}}]
    scene = _scene(tmp_path, {"materials": mats})
    m = {x.name: x for x in scene.materials}
    base = np.array([0.5371, 0.3113, 0.1009])
    np.testing.assert_allclose(m["floor"].reflectance, base * 0.75, rtol=1e-6)  # float32 in JSON: exact
    np.testing.assert_allclose(m["floor"].specular, base * 0.25, rtol=1e-6)
    assert m["floor"].roughness == pytest.approx(0.4)
    np.testing.assert_allclose(m["glow"].emittance, math.pi * 40 * np.array([0.3, 0.6, 0.9]))
    np.testing.assert_allclose(m["glow"].reflectance, 0.2)


def test_a_scene_material_of_the_same_name_wins(tmp_path):
    scene = _scene(tmp_path, {"materials": [BLACK, {"name": "wall", "pbrMetallicRoughness": {
        "baseColorFactor": [0.9, 0.9, 0.9, 1], "metallicFactor": 0}}]},
        '[materials.wall]\nreflectance = 0.3\n[[luminaires]]\nposition = [2, 2, 2]\nintensity = 1\n')
    m = {x.name: x for x in scene.materials}
    np.testing.assert_allclose(m["wall"].reflectance, 0.3)


def _direct(tmp_path, scene):
    from radiosity.pipeline import analyze_scene

    analyze_scene(scene, tmp_path / "out", use_cache=False)
    rows = np.loadtxt(tmp_path / "out" / "grids" / "floor.csv", delimiter=",", skiprows=1)
    return rows[:, :3], rows[:, 4]


GRID = '[[grids]]\nname = "floor"\nheight = 0.01\nspacing = 0.5\n[solve]\npreset = "draft"\n'


def test_a_point_light_is_a_luminaire_of_its_candela(tmp_path):
    """Black room: the floor's direct illuminance is I Y(colour) cos / d^2 from the light at its
    node's world position (a parent node's translation included)."""
    light = {"type": "point", "name": "bulb", "intensity": 250.0, "color": [1.0, 0.8, 0.6]}
    nodes = [{"name": "rig", "translation": [1.0, 0.5, 0.0], "children": [2]},
             {"name": "bulb-node", "translation": [0.5, 1.0, 2.5], "extensions": {"KHR_lights_punctual": {"light": 0}}}]
    write_gltf(tmp_path / "room.gltf", materials=[BLACK, BLACK], lights=[light], light_nodes=nodes)
    doc = json.loads((tmp_path / "room.gltf").read_text())
    doc["scenes"][0]["nodes"] = [0, 1]  # the bulb is the rig's child
    (tmp_path / "room.gltf").write_text(json.dumps(doc))
    (tmp_path / "scene.toml").write_text('[[surfaces]]\nmesh = "room.gltf"\n' + GRID)
    scene = load_scene(tmp_path / "scene.toml")
    assert [l.name for l in scene.luminaires] == ["bulb"]
    pts, direct = _direct(tmp_path, scene)
    p = np.array([1.5, 1.5, 2.5])
    d = p - pts
    r2 = (d * d).sum(axis=1)
    expected = 250.0 * (np.array([1.0, 0.8, 0.6]) @ LUMINOUS) * (d[:, 2] / np.sqrt(r2)) / r2
    np.testing.assert_allclose(direct, expected, rtol=2e-3)


def test_a_spot_light_falls_off_between_its_cones(tmp_path):
    """A spot aimed straight down (an unrotated node: its -z is down in this z-up room): I within
    the inner cone, the extension's smooth falloff between the cones, nothing outside."""
    inner, outer = math.radians(15), math.radians(35)
    light = {"type": "spot", "name": "spot", "intensity": 400.0, "spot": {"innerConeAngle": inner, "outerConeAngle": outer}}
    nodes = [{"name": "spot-node", "translation": [2.0, 2.0, 2.9], "rotation": [0.0, 0.0, 0.0, 1.0],
              "extensions": {"KHR_lights_punctual": {"light": 0}}}]
    write_gltf(tmp_path / "room.gltf", materials=[BLACK, BLACK], lights=[light], light_nodes=nodes)
    (tmp_path / "scene.toml").write_text('[[surfaces]]\nmesh = "room.gltf"\n' + GRID)
    scene = load_scene(tmp_path / "scene.toml")
    pts, direct = _direct(tmp_path, scene)
    d = np.array([2.0, 2.0, 2.9]) - pts
    r = np.linalg.norm(d, axis=1)
    cos = d[:, 2] / r
    expected = 400.0 * spot_falloff(cos, inner, outer) * cos / r**2
    assert np.any((cos < math.cos(inner)) & (cos > math.cos(outer)))  # points in the falloff band
    np.testing.assert_allclose(direct, expected, rtol=0.02, atol=0.02 * expected.max())


def test_spot_falloff_closed_form():
    inner, outer = 0.2, 0.5
    assert spot_falloff(math.cos(0.1), inner, outer) == 1.0
    assert spot_falloff(math.cos(0.6), inner, outer) == 0.0
    mid = 0.5 * (math.cos(inner) + math.cos(outer))
    assert spot_falloff(mid, inner, outer) == pytest.approx(0.25)


def test_missing_buffers_are_one_line_errors(tmp_path):
    from conftest import run_cli

    write_gltf(tmp_path / "room.gltf", materials=[BLACK, BLACK], buffer_uri="room.bin")
    (tmp_path / "scene.toml").write_text('[[surfaces]]\nmesh = "room.gltf"\n'
                                         '[[luminaires]]\nposition = [2, 2, 2]\nintensity = 1\n')
    with pytest.raises(InputError) as e:
        load_scene(tmp_path / "scene.toml")
    assert "room.gltf" in e.value.one_line()
    done = run_cli("solve", tmp_path / "scene.toml", "-o", tmp_path / "out")
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "room.gltf" in lines[0]


def test_a_directional_light_is_refused_unless_lights_are_off(tmp_path):
    light = {"type": "directional", "name": "sun", "intensity": 1000.0}
    nodes = [{"name": "sun-node", "extensions": {"KHR_lights_punctual": {"light": 0}}}]
    write_gltf(tmp_path / "room.gltf", materials=[BLACK, BLACK], lights=[light], light_nodes=nodes)
    lum = '[[luminaires]]\nposition = [2, 2, 2]\nintensity = 1\n'
    (tmp_path / "scene.toml").write_text('[[surfaces]]\nmesh = "room.gltf"\n' + lum)
    with pytest.raises(InputError, match="directional light 'sun'"):
        load_scene(tmp_path / "scene.toml")
    (tmp_path / "scene.toml").write_text('[[surfaces]]\nmesh = "room.gltf"\nlights = false\n' + lum)
    assert len(load_scene(tmp_path / "scene.toml").luminaires) == 1
