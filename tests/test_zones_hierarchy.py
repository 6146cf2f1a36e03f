"""Each zone's own hierarchy on its Dask worker (issue 21, part 3: ``[solve] transport =
"hierarchical"`` zoned, `radiosity.transport.zone_hierarchy`), against the same scene solved
whole by the hierarchy, by the matrix (zoned and whole: the exact system of the same mesh), and
the furnace's closed form. Unlike the matrix zones (tests/test_zones.py) a zone's links are not
the whole scene's links, so the tolerances are the hierarchy's (its links and the coupling's
rays), stated per test with the measured value.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import ROOT, run_cli
from test_zones import _by_hand, _kill_this_worker, two_rooms

pytest.importorskip("dask.distributed")

#: the two rooms at the balanced preset: the hierarchy's accuracy, not the draft mesh's noise
FINE = 'preset = "balanced"\nrays = 1024\nlink_tolerance = 1e-5\ntransport = "{transport}"\n'


def _rooms(transport: str, zones: str = "") -> str:
    return two_rooms().replace('preset = "draft"\n', "").replace("rays = 256\n", "").replace(
        "[solve]\n", "[solve]\n" + FINE.format(transport=transport)) + zones


def _mean(sol, sel):
    a = sol.area[sel]
    return float((a * sol.irradiance[sel, 1]).sum() / a.sum())


def test_two_rooms_zoned_hierarchy_against_whole_hierarchy_and_zoned_matrix(write_scene):
    """Two rooms through a door, zoned by hand on two workers with the hierarchy, against the
    zoned matrix and the whole scene by the hierarchy: each room's mean illuminance within
    0.5 % of the matrix (measured 0.12 % lit, 0.06 % dark; the whole scene by the matrix reads
    the same to 1e-5) and within 1 % of the whole hierarchy (measured 0.07 % lit, 0.55 % dark:
    the whole scene's oracle judges the dark room's links by the building's power, the zone's
    by its own, so the dark room's gap was the whole hierarchy's: 0.49 % below the matrix, the
    zoned 0.06 % above it; 0.20 % above since the occluded links are split, the next test),
    every surface's within
    3 % of the zoned matrix (measured 1.3 %, a door jamb); the summary names the hierarchy and
    each zone's links."""
    from radiosity.pipeline import solve_scene
    from radiosity.scene.load import load_scene

    whole = solve_scene(load_scene(write_scene(_rooms("hierarchical"), "whole.toml")), use_cache=False, workers=1)
    scene = load_scene(write_scene(_rooms("hierarchical", _by_hand()), "zoned.toml"))
    zoned = solve_scene(scene, use_cache=False, workers=2)
    matrix = solve_scene(load_scene(write_scene(_rooms("matrix", _by_hand()), "matrix.toml")), use_cache=False,
                         workers=2)
    z = zoned.summary["zones"]
    assert z["transport"] == "hierarchical" and matrix.summary["zones"]["transport"] == "matrix"
    assert z["count"] == 2 and z["rounds"] >= 2 and z["change"] < 1e-6
    assert all(p["links"] > p["elements"] and p["links_per_element"] > 1 for p in z["per_zone"])
    assert {"name", "elements", "seconds", "worker"} <= set(z["per_zone"][0])
    assert zoned.summary["transport"]["method"] == "hierarchical"
    vis = ~whole.hidden
    labels = np.array([scene.surfaces[i].label for i in whole.surface_id])
    dark = np.char.startswith(labels, "dark")
    for room in (dark, ~dark):
        sel = room & vis
        ez = _mean(zoned, sel)
        assert abs(ez / _mean(whole, sel) - 1) < 1e-2, (ez, _mean(whole, sel))
        assert abs(ez / _mean(matrix, sel) - 1) < 5e-3, (ez, _mean(matrix, sel))
    assert _mean(zoned, dark & vis) > 0.01 * _mean(zoned, ~dark & vis)  # the door's light is real
    worst = max(abs(_mean(zoned, (whole.surface_id == s) & vis) / _mean(matrix, (whole.surface_id == s) & vis) - 1)
                for s in np.unique(whole.surface_id[vis]))
    assert worst < 3e-2, worst


def test_two_rooms_whole_hierarchy_dark_room_against_the_matrix(write_scene):
    """The two rooms solved whole (no zones) by the hierarchy (balanced, link_tolerance 1e-5),
    against the whole matrix of the same mesh (the exact system): the dark room, lit only through
    the door, within 0.35 % of the matrix in its mean illuminance (measured 0.49 % below before
    the links whose rays all end on the jamb were split rather than dropped, `refine.
    OCCLUDED_SHARE`; 0.20 % above after), the lit room within 0.35 % (0.05 %, 0.11 %), every
    surface within 2 % (1.31 %, 1.04 %)."""
    from radiosity.pipeline import solve_scene
    from radiosity.scene.load import load_scene

    hier = solve_scene(load_scene(write_scene(_rooms("hierarchical"), "hier.toml")), use_cache=False, workers=1)
    scene = load_scene(write_scene(_rooms("matrix"), "matrix.toml"))
    matrix = solve_scene(scene, use_cache=False, workers=1)
    assert hier.summary["transport"]["method"] == "hierarchical"
    vis = ~matrix.hidden
    labels = np.array([scene.surfaces[i].label for i in matrix.surface_id])
    dark = np.char.startswith(labels, "dark")
    for room in (dark, ~dark):
        assert abs(_mean(hier, room & vis) / _mean(matrix, room & vis) - 1) < 3.5e-3
    worst = max(abs(_mean(hier, (matrix.surface_id == s) & vis) / _mean(matrix, (matrix.surface_id == s) & vis) - 1)
                for s in np.unique(matrix.surface_id[vis]))
    assert worst < 2e-2, worst


def test_sample_building_whole_hierarchy_each_room_against_the_matrix():
    """sample_rooms/building at the balanced preset (its own link_tolerance, 3e-5) solved whole
    by the hierarchy against the whole matrix of the same mesh: each room's mean illuminance
    within 1.5 % (measured: the study, lit only through its door, 1.71 % below before the
    occluded links were split and `DIM_FLOOR` lowered, 0.91 % after; 1.26 % below with the
    receiving clusters' channels at their members' centroids, which took the door heads from
    +4.10 % to +1.52 %: the study's remaining loss is links dropped by a blocked cast and never
    rechecked, docs/notes/hier-visibility.md; the other rooms 0.21 % at most), every surface
    within 6 % (6.29 % before, the study's north wall; 5.01 % now, the same wall)."""
    from radiosity.pipeline import scene_settings, solve_scene
    from radiosity.scene.load import load_scene

    scene = load_scene(ROOT / "sample_rooms" / "building" / "scene.toml")
    labels = [s.label for s in scene.surfaces]
    sols = {t: solve_scene(scene, scene_settings(scene, transport=t, zones="none", preset="balanced"),
                           use_cache=False, workers=1) for t in ("matrix", "hierarchical")}
    ref, hier = sols["matrix"], sols["hierarchical"]
    assert hier.summary["transport"]["link_tolerance"] == pytest.approx(3e-5)
    vis = ~ref.hidden
    room = np.array([labels[s].split("-")[0] for s in ref.surface_id])
    for r in np.unique(room[vis]):
        sel = vis & (room == r)
        assert abs(_mean(hier, sel) / _mean(ref, sel) - 1) < 1.5e-2, (r, _mean(hier, sel), _mean(ref, sel))
    worst = max(abs(_mean(hier, vis & (ref.surface_id == s)) / _mean(ref, vis & (ref.surface_id == s)) - 1)
                for s in np.unique(ref.surface_id[vis]))
    assert worst < 6e-2, worst


#: the door's threshold, closing the slot under the door between the two floors
SILL = ('[[surfaces]]\nname = "lit-sill"\npolygon = [[3, 1.05, 0], [3.1, 1.05, 0], [3.1, 1.95, 0], [3, 1.95, 0]]\n'
        'material = "floor"\n')


def test_furnace_split_into_two_zones_through_a_door(write_scene):
    """A furnace (every surface rho = 0.5, emittance 100 lm/m2, closed: the door's threshold
    modelled) cut into two zones through the door, each zone its own hierarchy: B = E / (1 - rho) = 200 lm/m2 at every
    element within 1 % and on average within 0.1 % (measured 1.6e-8 and 7e-9: the zone's links
    sum to the share of its rays landing at home, the coupling the rest: together its whole
    closure, 1 here, so the exchange's convergence is all that is left)."""
    from radiosity.pipeline import solve_scene
    from radiosity.scene.load import load_scene

    src = _rooms("hierarchical", _by_hand()).replace("reflectance = 0.7", "reflectance = 0.5\nemittance = 100").replace(
        "reflectance = 0.3", "reflectance = 0.5\nemittance = 100")
    src = src.replace('[[luminaires]]\nname = "bulb"\nposition = [1.5, 1.5, 2.2]\nintensity = 200\n', SILL)
    src = src.replace('"lit-head"]', '"lit-head", "lit-sill"]')
    sol = solve_scene(load_scene(write_scene(src, "furnace.toml")), use_cache=False, workers=2)
    z = sol.summary["zones"]
    assert z["transport"] == "hierarchical" and z["count"] == 2 and z["exchanged_lm"] > 0
    vis = ~sol.hidden
    B = sol.radiosity[vis, 1]
    assert np.abs(B / 200.0 - 1).max() < 1e-2, np.abs(B / 200.0 - 1).max()
    a = sol.area[vis]
    assert abs((a * B).sum() / a.sum() / 200.0 - 1) < 1e-3


def test_a_worker_lost_keeps_the_zones_hierarchy(write_scene):
    """The worker holding a zone's hierarchy dies between two solves: the zone is rebuilt on the
    other worker and refined under the light its links were refined for, so the answer is the
    one before to the solver's tolerance (1e-7 asked, 1e-5 relative checked), not an error."""
    from dask.distributed import Client

    from radiosity.formfactors.parallel import local_cluster
    from radiosity.mesh.build import build_mesh
    from radiosity.mesh.zones import named_zones
    from radiosity.pipeline import scene_settings
    from radiosity.scene.load import load_scene
    from radiosity.transport.system import Shot, scene_materials
    from radiosity.transport.zones import ZonedSolve

    scene = load_scene(write_scene(two_rooms() + _by_hand()))
    settings = scene_settings(scene, transport="hierarchical", tolerance=1e-7)
    mesh = build_mesh(scene, settings.max_patch_area, settings.max_element_area)
    plan = named_zones(scene, mesh)
    lit = np.array([scene.surfaces[i].label.startswith("lit") for i in mesh.elem_surface])
    shot = Shot(direct=np.where(lit[:, None], 100.0, 0.0) * np.ones((1, 3)))
    materials = scene_materials(scene.materials)
    with local_cluster(2) as cluster, Client(cluster) as client:
        zoned = ZonedSolve(client, mesh, plan, settings, "raycast", None, use_cache=False, transport="hierarchical")
        H1 = zoned.solve(shot, materials, settings)[0]
        links = [p["links"] for p in zoned.per_zone]
        victim = client.who_has(zoned.states)[zoned.states[1].key][0]
        try:
            client.run(_kill_this_worker, workers=[victim])
        except Exception:  # the worker's connection drops as it dies
            pass
        H2, _, _, record = zoned.solve(shot, materials, settings)
        rebuilt = client.who_has(zoned.states)[zoned.states[1].key]
        zoned.release()
    assert victim not in rebuilt
    assert [p["links"] for p in record["per_zone"]] == links  # the same links, refined again
    assert record["change"] < settings.tolerance
    assert np.allclose(H2, H1, rtol=1e-5, atol=1e-9)
    assert H1[~lit].max() > 0


def test_zone_memory_guard_sizes_each_zone_by_its_method(write_scene):
    """`choose_and_check_zones`: "auto" takes the matrix for small zones and the hierarchy for a
    zone over AUTO_HIERARCHY_ELEMENTS; mirrors keep the matrix; a zone that cannot fit its worker
    is refused naming the zone, the method and the bytes."""
    from radiosity.pipeline import scene_settings
    from radiosity.scene.errors import InputError
    from radiosity.scene.load import load_scene
    from radiosity.scene.settings import AUTO_HIERARCHY_ELEMENTS
    from radiosity.transport.hierarchy.memory import HierarchyEstimate, choose_and_check_zones

    scene = load_scene(write_scene(two_rooms()))
    auto = scene_settings(scene, transport="auto")
    big = 16 * 2 ** 30
    small = [("lit", 125, 125), ("dark", 98, 98)]
    got = choose_and_check_zones(scene, auto, small, 223, backend="raycast", workers=2, memory=big)
    assert got.transport == "matrix"
    large = [("hall", AUTO_HIERARCHY_ELEMENTS + 1, 5000), ("dark", 98, 98)]
    got = choose_and_check_zones(scene, auto, large, 5098, backend="raycast", workers=2, memory=big)
    assert got.transport == "hierarchical"
    assert got.zone_bytes[0] > HierarchyEstimate(elements=AUTO_HIERARCHY_ELEMENTS + 1, patches=5000).bytes
    assert choose_and_check_zones(scene, auto, large, 5098, backend="raycast", workers=2, memory=big,
                                  mirrors=True).transport == "matrix"
    with pytest.raises(InputError) as err:
        choose_and_check_zones(scene, scene_settings(scene, transport="hierarchical"), small, 223,
                               backend="raycast", workers=2, memory=200_000_000)
    msg = str(err.value)
    assert "zone 'lit'" in msg and "hierarchical" in msg and "GB" in msg and "solve.zones" in msg


def test_sample_building_zoned_hierarchy_on_two_workers(tmp_path):
    """sample_rooms/building at the balanced preset (link_tolerance 1e-5), `radiosity solve`
    zoned with the hierarchy on two workers against the whole scene by the matrix (the exact
    system of the same mesh) and by the hierarchy: each room's mean illuminance within 0.5 % of
    the matrix (measured 0.33 % at most), the rooms with luminaires within 0.5 % of the whole
    hierarchy; summary.json's zones with rounds and each zone's seconds and links."""
    src = (ROOT / "sample_rooms" / "building" / "scene.toml").read_text().replace(
        'preset = "draft"', 'preset = "balanced"\nlink_tolerance = 1e-5')
    paths = {}
    for name, extra in (("zoned", 'transport = "hierarchical"'), ("hier", 'transport = "hierarchical"'),
                        ("matrix", 'transport = "matrix"')):
        text = src.replace('zones = "auto"', ('zones = "auto"\n' if name == "zoned" else 'zones = "none"\n') + extra)
        paths[name] = tmp_path / f"{name}.toml"
        paths[name].write_text(text)
        r = run_cli("solve", paths[name], "-o", tmp_path / name, "--workers", "2" if name == "zoned" else "1",
                    "-q", "--no-cache")
        assert r.returncode == 0, r.stderr
    summary = json.loads((tmp_path / "zoned" / "summary.json").read_text())
    z = summary["zones"]
    assert z["transport"] == "hierarchical" and z["count"] == 4 and z["rounds"] >= 2
    assert z["change"] < summary["solver"]["tolerance"]
    assert len({p["worker"] for p in z["per_zone"]}) == 2
    assert all(p["seconds"] > 0 and p["links"] > 0 and p["links_per_element"] > 1 for p in z["per_zone"])
    sols = {k: np.load(tmp_path / k / "solution.npz") for k in paths}
    ref = sols["matrix"]
    names = json.loads((tmp_path / "matrix" / "summary.json").read_text())["surfaces"]
    room = np.array([names[s].split("-")[0] for s in ref["surface_id"]])
    lit = {"living", "kitchen", "bedroom"}  # the study has no luminaire: lit through a door
    for r in np.unique(room):
        sel = (room == r) & ~ref["hidden"]
        w = ref["area"][sel]
        e = {k: (w * s["irradiance"][sel, 1]).sum() / w.sum() for k, s in sols.items()}
        assert abs(e["zoned"] / e["matrix"] - 1) < 5e-3, (r, e)
        if r in lit:
            assert abs(e["zoned"] / e["hier"] - 1) < 5e-3, (r, e)


def test_a_zoned_mesh_that_cannot_fit_is_refused_before_meshing(write_scene):
    """`check_zoned_mesh`: a zoned scene whose mesh (held whole by the driver and each worker)
    would not fit is refused naming its bytes, before any meshing."""
    from radiosity.pipeline import scene_settings
    from radiosity.scene.errors import InputError
    from radiosity.scene.load import load_scene
    from radiosity.transport.hierarchy.memory import check_zoned_mesh

    scene = load_scene(write_scene(two_rooms() + _by_hand()))
    settings = scene_settings(scene)
    assert check_zoned_mesh(scene, settings, memory=16 * 2 ** 30) > 0
    with pytest.raises(InputError) as err:
        check_zoned_mesh(scene, scene_settings(scene, max_patch_area=1e-5, max_element_area=1e-5),
                         memory=2 ** 30)
    assert "solve.max_element_area" in str(err.value) and "GB" in str(err.value)


def test_a_zones_coupling_through_the_door_is_the_door_area(write_scene):
    """The coupling F_zw from a zone's own rays against the closed form: with the threshold
    modelled, all that a zone's elements see of the other room they see through the door, so
    sum_e A_e sum_p F_zw[e, p] = A_door x F(door -> the zone) = A_door = 0.9 x 2.1 m2 (the door's
    plane sees only the zone on its side): within 1.5 % for each zone (1024 rays an element
    on the polygons that see the door; measured -0.52 % lit, -0.02 % dark). The state survives pickling
    (a zone moved to another worker) and, refined under the same light, solves to the same answer."""
    import pickle

    from radiosity.mesh.build import build_mesh
    from radiosity.mesh.zones import named_zones
    from radiosity.pipeline import scene_settings
    from radiosity.scene.load import load_scene
    from radiosity.transport.system import scene_materials
    from radiosity.transport.zone_hierarchy import build_zone_hierarchy, solve_zone_hierarchy

    bulb = '[[luminaires]]\nname = "bulb"'
    src = _rooms("hierarchical", _by_hand()).replace(bulb, SILL + bulb)
    src = src.replace('"lit-head"]', '"lit-head", "lit-sill"]')
    scene = load_scene(write_scene(src))
    settings = scene_settings(scene)
    mesh = build_mesh(scene, settings.max_patch_area, settings.max_element_area)
    plan = named_zones(scene, mesh)
    assert plan.names == ("lit", "dark")
    states = [build_zone_hierarchy(mesh, plan.patch_zone, z, settings) for z in range(2)]
    for st in states:
        through = float((st.mesh.elem_area * np.asarray(st.outside.sum(axis=1)).ravel()).sum())
        assert abs(through / (0.9 * 2.1) - 1) < 1.5e-2, through
        assert np.allclose(st.rowsum[~st.hidden], 1.0, atol=1e-9)  # closed: home share + coupling = 1
    lit = states[0]
    materials = scene_materials(scene.materials)
    values = np.full((mesh.n_patches, 3), 10.0)
    direct = np.full((len(lit.elems), 3), 50.0)
    first = solve_zone_hierarchy(lit, values, direct, None, materials, settings)
    moved = pickle.loads(pickle.dumps(lit))
    assert moved.kept == {} and moved._engine is None
    again = solve_zone_hierarchy(moved, values, direct, None, materials, settings, refined_with=values)
    assert again["links"] == first["links"]
    assert np.allclose(again["H"], first["H"], rtol=1e-6)
