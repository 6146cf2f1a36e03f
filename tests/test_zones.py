"""The zoned solve (issue 21, part 3): a building zone by zone on Dask workers, the light through
the openings exchanged in block Gauss-Seidel rounds, against the same scene solved whole in one
process. The exchange is exact block Gauss-Seidel on the whole scene's system and a zone's rows
are the whole scene's rows (the ray-cast rows are seeded by the elements' own indices), so the
zoned solution converges to the whole one: the tolerances below are the solver's, not a model's.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import ROOT, run_cli

pytest.importorskip("dask.distributed")


def _rect(pts):
    return "[" + ", ".join("[" + ", ".join(f"{c:g}" for c in p) + "]" for p in pts) + "]"


def _facing(pts, centre):
    e1, e2 = np.subtract(pts[1], pts[0]), np.subtract(pts[2], pts[1])
    return pts if np.dot(np.cross(e1, e2), np.subtract(centre, pts[0])) > 0 else pts[::-1]


def two_rooms(zones: str = "") -> str:
    """Two 3 x 3 x 2.5 m rooms side by side, a 0.1 m wall between them with a 0.9 x 2.1 m door
    (its jambs and head modelled); room "lit" has a 200 cd point source, room "dark" none: all
    its light comes through the door."""
    out = ['[scene]', 'name = "two rooms"', '[materials.wall]', 'reflectance = 0.7',
           '[materials.floor]', 'reflectance = 0.3']
    door = (1.05, 1.95, 2.1)
    for name, x0, x1, door_x in (("lit", 0.0, 3.0, 3.0), ("dark", 3.1, 6.1, 3.1)):
        c = ((x0 + x1) / 2, 1.5, 1.25)
        polys = [("floor", [(x0, 0, 0), (x1, 0, 0), (x1, 3, 0), (x0, 3, 0)], "floor"),
                 ("ceiling", [(x0, 0, 2.5), (x1, 0, 2.5), (x1, 3, 2.5), (x0, 3, 2.5)], "wall"),
                 ("south", [(x0, 0, 0), (x1, 0, 0), (x1, 0, 2.5), (x0, 0, 2.5)], "wall"),
                 ("north", [(x0, 3, 0), (x1, 3, 0), (x1, 3, 2.5), (x0, 3, 2.5)], "wall")]
        outer = x0 if door_x == x1 else x1
        polys.append(("outer", [(outer, 0, 0), (outer, 3, 0), (outer, 3, 2.5), (outer, 0, 2.5)], "wall"))
        y0, y1, top = door
        polys += [("door-side-1", [(door_x, 0, 0), (door_x, y0, 0), (door_x, y0, 2.5), (door_x, 0, 2.5)], "wall"),
                  ("door-side-2", [(door_x, y1, 0), (door_x, 3, 0), (door_x, 3, 2.5), (door_x, y1, 2.5)], "wall"),
                  ("door-top", [(door_x, y0, top), (door_x, y1, top), (door_x, y1, 2.5), (door_x, y0, 2.5)], "wall")]
        for key, pts, mat in polys:
            out += ["[[surfaces]]", f'name = "{name}-{key}"', f"polygon = {_rect(_facing(pts, c))}",
                    f'material = "{mat}"']
    mid = (3.05, 1.5, 1.05)
    for key, pts in (("jamb-1", [(3.0, 1.05, 0), (3.1, 1.05, 0), (3.1, 1.05, 2.1), (3.0, 1.05, 2.1)]),
                     ("jamb-2", [(3.0, 1.95, 0), (3.1, 1.95, 0), (3.1, 1.95, 2.1), (3.0, 1.95, 2.1)]),
                     ("head", [(3.0, 1.05, 2.1), (3.1, 1.05, 2.1), (3.1, 1.95, 2.1), (3.0, 1.95, 2.1)])):
        out += ["[[surfaces]]", f'name = "lit-{key}"', f"polygon = {_rect(_facing(pts, mid))}", 'material = "wall"']
    out += ["[[luminaires]]", 'name = "bulb"', "position = [1.5, 1.5, 2.2]", "intensity = 200"]
    out += ["[solve]", 'preset = "draft"', 'backend = "raycast"', "rays = 256", "tolerance = 1e-6", zones]
    return "\n".join(out) + "\n"


def _by_hand() -> str:
    names = lambda room, keys: ", ".join(f'"{room}-{k}"' for k in keys)  # noqa: E731
    common = ["floor", "ceiling", "south", "north", "outer", "door-side-1", "door-side-2", "door-top"]
    return ('\n[[zones]]\nname = "lit"\nsurfaces = [' + names("lit", common + ["jamb-1", "jamb-2", "head"]) +
            ']\n[[zones]]\nname = "dark"\nsurfaces = [' + names("dark", common) + "]\n")


def test_auto_zones_split_two_rooms_at_the_door(write_scene):
    """The watershed of the air finds the two rooms: every patch of a room's own surfaces in one
    zone, the two rooms in two zones."""
    from radiosity.mesh.build import build_mesh
    from radiosity.mesh.zones import auto_zones
    from radiosity.pipeline import scene_settings
    from radiosity.scene.load import load_scene

    scene = load_scene(write_scene(two_rooms('zones = "auto"')))
    s = scene_settings(scene)
    assert s.zones == "auto"
    mesh = build_mesh(scene, s.max_patch_area, s.max_element_area)
    plan = auto_zones(mesh)
    assert plan.count == 2
    room = np.array([scene.surfaces[i].label.split("-")[0] for i in mesh.patch_surface])
    reveal = np.array([scene.surfaces[i].label.split("-")[1] in ("jamb", "head") for i in mesh.patch_surface])
    for z in range(2):
        rooms = set(room[(plan.patch_zone == z) & ~reveal])
        assert len(rooms) == 1, rooms
    assert {room[(plan.patch_zone == z) & ~reveal][0] for z in range(2)} == {"lit", "dark"}


def test_two_rooms_through_a_door_zoned_against_whole(write_scene):
    """Zoned on two workers (zones by hand) against the whole scene in one process: each
    element's irradiance within 0.1 % (the rounds stop at a 1e-6 change; measured 7.4e-6 at the
    worst element), and the dark room, lit only through the door, within 0.1 % on average and
    at its worst element; its light is real (more than 1 % of the lit room's)."""
    from radiosity.pipeline import scene_settings, solve_scene
    from radiosity.scene.load import load_scene

    scene = load_scene(write_scene(two_rooms(), "whole.toml"))
    whole = solve_scene(scene, scene_settings(scene), use_cache=False, workers=1)
    zscene = load_scene(write_scene(two_rooms() + _by_hand(), "zoned.toml"))
    zs = scene_settings(zscene)
    assert zs.zones == "named"
    zoned = solve_scene(zscene, zs, use_cache=False, workers=2)
    z = zoned.summary["zones"]
    assert z["count"] == 2 and [p["name"] for p in z["per_zone"]] == ["lit", "dark"]
    assert z["rounds"] >= 2 and z["change"] < 1e-6
    assert sum(p["elements"] for p in z["per_zone"]) == len(whole.area)
    assert all(p["worker"].startswith("tcp://") for p in z["per_zone"])
    vis = ~whole.hidden
    Hw, Hz = whole.irradiance[vis, 1], zoned.irradiance[vis, 1]
    rel = np.abs(Hz - Hw) / Hw
    assert rel.max() < 1e-3, rel.max()
    labels = np.array([scene.surfaces[i].label for i in whole.surface_id[vis]])
    dark = np.char.startswith(labels, "dark")
    a = whole.area[vis]
    E_dark_w = (a[dark] * Hw[dark]).sum() / a[dark].sum()
    E_dark_z = (a[dark] * Hz[dark]).sum() / a[dark].sum()
    E_lit = (a[~dark] * Hw[~dark]).sum() / a[~dark].sum()
    assert E_dark_w > 0.01 * E_lit
    assert abs(E_dark_z - E_dark_w) < 1e-3 * E_dark_w
    assert rel[dark].max() < 1e-3
    # the exchange carried light both ways and the flux bookkeeping still closes
    assert z["exchanged_lm"] > 0
    assert abs(zoned.summary["energy"]["relative_residual"] - whole.summary["energy"]["relative_residual"]) < 1e-3


BAD = [
    ('[[zones]]\nname = "a"\nsurfaces = ["lit-floor", "no-such-wall"]\n', "zones[0].surfaces", "no-such-wall"),
    ('[[zones]]\nname = "a"\nsurfaces = ["lit-floor"]\n[[zones]]\nname = "b"\nsurfaces = ["lit-floor"]\n',
     "zones[1].surfaces", "already in zone 'a'"),
    ('zones = "rooms"\n', "solve.zones", "'rooms' is not one of none, auto"),
    ('zones = "auto"\n[[zones]]\nname = "a"\nsurfaces = ["lit-floor"]\n', "solve.zones", "[[zones]]"),
    ('[[zones]]\nname = "a"\n', "zones[0].surfaces", "is required"),
]


@pytest.mark.parametrize("extra,key,words", BAD)
def test_bad_zones_are_one_line_exit_2(write_scene, tmp_path, extra, key, words):
    path = write_scene(two_rooms() + extra)
    r = run_cli("solve", path, "-o", tmp_path / "out")
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0] and key in lines[0] and words in lines[0], r.stderr
    assert not (tmp_path / "out" / "summary.json").exists()


def test_sample_building_zoned_on_two_workers_within_half_a_percent(tmp_path):
    """sample_rooms/building (two storeys, four rooms, two doors, a stair opening), `radiosity
    solve` zoned on two workers against `--json` of the same scene solved whole: every surface's
    mean illuminance within 0.5 %, summary.json's zones block as DESIGN.md names it."""
    src = (ROOT / "sample_rooms" / "building" / "scene.toml").read_text()
    zoned_path = tmp_path / "zoned.toml"
    zoned_path.write_text(src)
    whole_path = tmp_path / "whole.toml"
    whole_path.write_text(src.replace('zones = "auto"', 'zones = "none"'))
    r = run_cli("solve", zoned_path, "-o", tmp_path / "zoned", "--workers", "2", "-q", "--no-cache")
    assert r.returncode == 0, r.stderr
    r = run_cli("solve", whole_path, "-o", tmp_path / "whole", "-q", "--no-cache")
    assert r.returncode == 0, r.stderr
    summary = json.loads((tmp_path / "zoned" / "summary.json").read_text())
    z = summary["zones"]
    assert z["count"] == 4 and z["rounds"] >= 2 and z["change"] < summary["solver"]["tolerance"]
    assert {"name", "elements", "seconds", "worker"} <= set(z["per_zone"][0])
    assert len({p["worker"] for p in z["per_zone"]}) == 2
    assert "zones" not in json.loads((tmp_path / "whole" / "summary.json").read_text())
    a, b = np.load(tmp_path / "zoned" / "solution.npz"), np.load(tmp_path / "whole" / "solution.npz")
    for s in np.unique(b["surface_id"]):
        sel = (b["surface_id"] == s) & ~b["hidden"]
        w = b["area"][sel]
        ez = (w * a["irradiance"][sel, 1]).sum() / w.sum()
        ew = (w * b["irradiance"][sel, 1]).sum() / w.sum()
        assert abs(ez - ew) <= 5e-3 * ew, (int(s), ez, ew)


def _kill_this_worker():
    import os

    os._exit(1)


def test_a_worker_lost_between_rounds_is_replaced(write_scene):
    """The worker holding a zone's rows dies between two solves: the scheduler recomputes the
    zone's rows on another worker from the task's inputs and the round's tasks are retried; the
    answer is the one before (the rows are deterministic), not an error and not a hang."""
    from dask.distributed import Client

    from radiosity.formfactors.parallel import local_cluster
    from radiosity.mesh.build import build_mesh
    from radiosity.mesh.zones import named_zones
    from radiosity.pipeline import scene_settings
    from radiosity.scene.load import load_scene
    from radiosity.transport.system import Shot, scene_materials
    from radiosity.transport.zones import ZonedSolve

    scene = load_scene(write_scene(two_rooms() + _by_hand()))
    settings = scene_settings(scene)
    mesh = build_mesh(scene, settings.max_patch_area, settings.max_element_area)
    plan = named_zones(scene, mesh)
    lit = np.array([scene.surfaces[i].label.startswith("lit") for i in mesh.elem_surface])
    shot = Shot(direct=np.where(lit[:, None], 100.0, 0.0) * np.ones((1, 3)))
    materials = scene_materials(scene.materials)
    with local_cluster(2) as cluster, Client(cluster) as client:
        zoned = ZonedSolve(client, mesh, plan, settings, "raycast", None, use_cache=False)
        H1 = zoned.solve(shot, materials, settings)[0]
        homes = client.who_has(zoned.states)
        assert all(len(homes[f.key]) == 1 for f in zoned.states)  # each zone's rows on one worker only
        victim = homes[zoned.states[1].key][0]
        try:
            client.run(_kill_this_worker, workers=[victim])
        except Exception:  # the worker's connection drops as it dies
            pass
        H2, _, _, record = zoned.solve(shot, materials, settings)
        rebuilt = client.who_has(zoned.states)[zoned.states[1].key]
        zoned.release()
    assert victim not in rebuilt  # zone 1's rows were rebuilt on another worker
    assert record["change"] < settings.tolerance
    assert np.allclose(H2, H1, rtol=1e-9, atol=0.0)
    assert H1[~lit].max() > 0  # the dark room's light came through the door


def test_glazed_door_and_mirror_zoned_against_whole():
    """sample_rooms/corridor_mirror: a corridor with a mirror wall, a glazed door into a lobby.
    The auto zones part at the pane (a glazed partition is a surface), the light through it and
    by way of the mirror is exchanged (the mirror's value rescaled as its unknown is): each
    element within 0.1 % of the whole (measured 3.6e-7)."""
    from radiosity.pipeline import scene_settings, solve_scene
    from radiosity.scene.load import load_scene

    scene = load_scene(ROOT / "sample_rooms" / "corridor_mirror" / "scene.toml")
    whole = solve_scene(scene, scene_settings(scene, preset="draft", tolerance=1e-6, zones="none"), workers=1,
                        use_cache=False)
    zoned = solve_scene(scene, scene_settings(scene, preset="draft", tolerance=1e-6, zones="auto"), workers=2,
                        use_cache=False)
    z = zoned.summary["zones"]
    assert z["count"] == 2 and z["exchanged_lm"] > 0
    vis = ~whole.hidden
    rel = np.abs(zoned.irradiance[vis, 1] - whole.irradiance[vis, 1]) / whole.irradiance[vis, 1]
    assert rel.max() < 1e-3, rel.max()


def test_zones_on_an_existing_cluster_by_scheduler(write_scene, tmp_path):
    """`radiosity solve --scheduler tcp://...`: the zones run on that cluster's workers (the
    summary names them) and the answer is the LocalCluster's."""
    from dask.distributed import Client

    from radiosity.formfactors.parallel import local_cluster

    path = write_scene(two_rooms() + _by_hand())
    with local_cluster(2) as cluster, Client(cluster) as client:
        workers = set(client.scheduler_info()["workers"])
        r = run_cli("solve", path, "-o", tmp_path / "remote", "--scheduler", cluster.scheduler_address, "-q",
                    "--no-cache")
        assert r.returncode == 0, r.stderr
    r = run_cli("solve", path, "-o", tmp_path / "local", "--workers", "2", "-q", "--no-cache")
    assert r.returncode == 0, r.stderr
    remote = json.loads((tmp_path / "remote" / "summary.json").read_text())["zones"]
    assert {p["worker"] for p in remote["per_zone"]} <= workers
    a, b = np.load(tmp_path / "remote" / "solution.npz"), np.load(tmp_path / "local" / "solution.npz")
    assert np.allclose(a["irradiance"], b["irradiance"], rtol=1e-9, atol=0.0)
