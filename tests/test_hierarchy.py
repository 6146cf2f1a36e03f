"""Hierarchical radiosity (radiosity.transport.hierarchy) against closed forms and the matrix path:
the oracle refines a link to Howell's factor, push-pull conserves power across levels, a distant
cluster's link matches its members', the links alone sum to 1 in a closed room, the closures match
Lambert's view factor to an opening, the flux identity holds where light escapes, and a furnished
room agrees with the matrix path surface by surface."""

from __future__ import annotations

import dataclasses
import textwrap

import numpy as np
import pytest

from radiosity.formfactors.analytic import parallel_rectangles, polygon_to_polygon
from radiosity.mesh.build import build_mesh
from radiosity.pipeline import scene_settings, solve_scene
from radiosity.scene.load import load_scene
from radiosity.transport.hierarchy import kernels as K
from radiosity.transport.hierarchy.links import Links
from radiosity.transport.hierarchy.refine import Refiner
from radiosity.transport.hierarchy.solve import (Gatherer, gathered, node_values, push,
                                                 source_nodes)
from radiosity.transport.hierarchy.tree import CLUSTER, LEAF, build_tree
from radiosity.transport.hierarchy.visibility import Visibility
from raytrace.intersect import Intersector
from raytrace.optics.colour import LUMINOUS

#: the refined parallel squares' factor against Howell's (exact Lambert factors to parallelogram
#: blocks, 3 x 3 Gauss receivers: measured 3e-6)
HOWELL_REFINED = 1e-4
#: the same squares cut into triangles (disc estimates for the blocks: measured 0.4 % low)
HOWELL_TRIANGLES = 0.006
#: a cluster of a box's faces 10 m away against the sum of its faces' exact factors (measured 0.1 %)
CLUSTER_TOLERANCE = 0.01
#: a receiving cluster's channel, taken at its own members' centroid, against their exact factor
#: (measured +0.95 %: a point's factor for the head's average, 1 m long at 3 m; +21 % at the
#: cluster's centroid, before `Tree.channel_centroid`)
CHANNEL_TOLERANCE = 0.03
#: hierarchical against matrix, per surface, at the same meshing and link_tolerance 1e-4
#: (measured 0.7 % at most, the panel and the walls; 3.8 % on the panel at 1e-3)
SURFACE_TOLERANCE = 0.01

HEAD = """
[materials.a]
reflectance = 0.5
emittance = 1.0
"""


def _scene(tmp_path, text, name="scene.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return load_scene(path)


def _square_pair(c, triangles=False):
    if not triangles:
        return HEAD + f"""
[[surfaces]]
polygon = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
material = "a"
[[surfaces]]
polygon = [[0, 0, {c}], [0, 1, {c}], [1, 1, {c}], [1, 0, {c}]]
material = "a"
"""
    return HEAD + f"""
[[surfaces]]
polygon = [[0, 0, 0], [1, 0, 0], [1, 1, 0]]
material = "a"
[[surfaces]]
polygon = [[0, 0, 0], [1, 1, 0], [0, 1, 0]]
material = "a"
[[surfaces]]
polygon = [[0, 0, {c}], [0, 1, {c}], [1, 1, {c}]]
material = "a"
[[surfaces]]
polygon = [[0, 0, {c}], [1, 1, {c}], [1, 0, {c}]]
material = "a"
"""


def _polygon_roots(tree):
    """Leaf or planar nodes whose parent is a cluster: the polygons' roots."""
    return np.array([n for n in range(1, tree.n_nodes)
                     if tree.kind[n] != CLUSTER and tree.kind[tree.parent[n]] == CLUSTER])


def _refined_factor(mesh, tree, receivers, sources, link_tolerance):
    """F from the receivers' polygons to the sources' (area-weighted over the receivers) after
    refining every (receiver root, source root) link under a unit radiosity with eps =
    link_tolerance x the receivers' area; and the links' count."""
    engine = Intersector(mesh.patch_triangles()[0])
    links = Links()
    refiner = Refiner(tree, links, Visibility(tree, engine, 1e-6 * mesh.diagonal))
    rs = np.repeat(receivers, len(sources))
    ss = np.tile(sources, len(receivers))
    area = tree.area[receivers].sum()
    uniform = np.stack([np.ones(tree.n_nodes), np.zeros(tree.n_nodes)], axis=1)  # B = 1, no range
    refiner.refine(rs, ss, uniform, link_tolerance * area)
    store = links.store(-1, 1)
    return float((tree.area[store.recv] * store.ff[:, 0] * store.visibility).sum() / area), len(links)


@pytest.mark.parametrize("link_tolerance", [1e-2, 1e-3, 1e-4])
def test_parallel_squares_link_refines_to_howell(tmp_path, link_tolerance):
    """Two directly opposed unit squares 1 m apart (Howell C-11, F = 0.19982), each 16 x 16
    elements: the root link, refined by the oracle, carries Howell's factor."""
    scene = _scene(tmp_path, _square_pair(1.0))
    mesh = build_mesh(scene, 1.0, 1 / 256)
    tree = build_tree(mesh, np.ones(mesh.n_elements, bool))
    roots = _polygon_roots(tree)
    lower = [n for n in roots if tree.centre[n, 2] < 0.5]
    upper = [n for n in roots if tree.centre[n, 2] > 0.5]
    f, n_links = _refined_factor(mesh, tree, lower, upper, link_tolerance)
    exact = parallel_rectangles(1.0, 1.0, 1.0)
    assert n_links > 1  # the near field forced the root link apart
    assert f == pytest.approx(exact, rel=HOWELL_REFINED), (f, exact, n_links)


def test_parallel_triangulated_squares_refine_to_howell(tmp_path):
    """The same squares 0.5 m apart, each two triangles cut into similar ones (no parallelogram
    blocks: the larger sources are disc estimates): within HOWELL_TRIANGLES."""
    scene = _scene(tmp_path, _square_pair(0.5, triangles=True))
    mesh = build_mesh(scene, 1.0, 1 / 256)
    tree = build_tree(mesh, np.ones(mesh.n_elements, bool))
    roots = _polygon_roots(tree)
    lower = [n for n in roots if tree.centre[n, 2] < 0.25]
    upper = [n for n in roots if tree.centre[n, 2] > 0.25]
    f, _ = _refined_factor(mesh, tree, lower, upper, 1e-3)
    assert f == pytest.approx(parallel_rectangles(1.0, 1.0, 0.5), rel=HOWELL_TRIANGLES)


def test_coarse_link_needed_the_refinement(tmp_path):
    """The squares' root link alone (its 2 x 2 Gauss points) misses Howell's factor by more than
    the refined tolerance: the refinement is what makes it exact (close squares, 0.25 m)."""
    scene = _scene(tmp_path, _square_pair(0.25))
    mesh = build_mesh(scene, 1.0, 1 / 256)
    tree = build_tree(mesh, np.ones(mesh.n_elements, bool))
    roots = _polygon_roots(tree)
    a = [n for n in roots if tree.centre[n, 2] < 0.1][0]
    b = [n for n in roots if tree.centre[n, 2] > 0.1][0]
    out, spread = np.zeros(6), np.zeros(2)
    g = K.geometry(tree)
    coarse = K.link_factor(a, b, tree.kind, tree.elem, tree.area, tree.n_corners, tree.has_outline,
                           tree.first_child, tree.n_child, g, g, False, out, spread)
    exact = parallel_rectangles(1.0, 1.0, 0.25)
    assert abs(coarse / exact - 1) > 10 * HOWELL_REFINED, coarse
    f, _ = _refined_factor(mesh, tree, [a], [b], 1e-3)
    assert f == pytest.approx(exact, rel=HOWELL_REFINED)


@pytest.fixture(scope="module")
def office_tree():
    scene = load_scene(__import__("conftest").ROOT / "sample_rooms" / "office" / "scene.toml")
    mesh = build_mesh(scene, 0.25, 0.0625)
    return mesh, build_tree(mesh, np.ones(mesh.n_elements, bool))


def test_push_pull_conserves_power_across_levels(office_tree):
    """Random factors on links at every level (leaves, planar nodes, clusters with their six
    channels): the power the links bring to the nodes (A H; a cluster sum_k axes_k H_k) reaches
    the leaves undivided after the push, and every node's pulled radiosity times its area is the
    sum over its leaves."""
    mesh, tree = office_tree
    rng = np.random.default_rng(7)
    links = Links()
    m = 4000
    r = rng.integers(0, tree.n_nodes, m)
    s = rng.integers(0, tree.n_nodes, m)
    cluster = tree.kind[r] == CLUSTER
    links.store(-1, 1).append(r[~cluster], s[~cluster], rng.random((int((~cluster).sum()), 1)),
                              rng.random(int((~cluster).sum())))
    links.store(-1, 6).append(r[cluster], s[cluster], rng.random((int(cluster.sum()), 6)),
                              rng.random(int(cluster.sum())))
    assert cluster.sum() > 10 and (tree.kind[r] == LEAF).sum() > 10
    g = Gatherer(tree, links)
    S_elem = rng.random((mesh.n_elements, 3))
    S_nodes = source_nodes(tree, S_elem)
    H = g.slots(S_nodes)
    width = np.where(tree.kind == CLUSTER, 6, 1)
    brought = 0.0
    for n in range(tree.n_nodes):
        h = H[tree.slot[n]:tree.slot[n] + width[n], 0]
        brought += tree.axes[n] @ h if tree.kind[n] == CLUSTER else tree.area[n] * h[0]
    own, inherited = gathered(tree, g, S_elem)
    received = float((mesh.elem_area * (own + inherited)[:, 0]).sum())
    assert received == pytest.approx(brought, rel=1e-12)
    # pull: A_node S_node = sum over its leaves A S
    means = node_values(tree, S_elem)
    for n in rng.integers(0, tree.n_nodes, 200):
        leaves = tree.leaf_elem[tree.lo[n]:tree.hi[n]]
        assert tree.area[n] * means[n] == pytest.approx((mesh.elem_area[leaves, None] * S_elem[leaves]).sum(axis=0),
                                                        rel=1e-12)
    # push leaves nothing behind: a constant on the root's slots reaches every leaf weighted by
    # its half-axis weights (summing to 1)
    H = np.zeros((tree.n_slots, 3))
    H[tree.slot[0]:tree.slot[0] + 6] = 1.0
    push(tree.parent, tree.kind, tree.slot, tree.coef, H)
    leaf = tree.kind == LEAF
    assert np.allclose(H[tree.slot[leaf]], 1.0)


CLUSTER_SCENE = HEAD + """
[[surfaces]]
name = "receiver"
polygon = [[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]]
material = "a"
[[surfaces]]
name = "cube"
box = { min = [3, 2, 8], max = [3.5, 2.5, 8.5] }
facing = "outward"
material = "a"
"""


def test_distant_cluster_link_matches_its_members(tmp_path):
    """A unit square and a 0.5 m cube about 9 m away: the link from the square to the cube's
    cluster (projected area from the faces' half-axis areas) carries the sum of the faces' exact
    factors; and the cube's cluster as a receiver (six channels, taken back by each face's
    weights) gathers the faces' power from the square, each face about its own share."""
    scene = _scene(tmp_path, CLUSTER_SCENE)
    mesh = build_mesh(scene, 0.05, 0.01)
    tree = build_tree(mesh, np.ones(mesh.n_elements, bool))
    square = np.array(scene.surfaces[0].polygons[0])
    faces = [np.array(p) for p in scene.surfaces[1].polygons]
    cube_elems = np.flatnonzero(mesh.elem_surface == 1)
    # the smallest cluster holding every face of the cube and nothing of the square
    cand = [n for n in range(tree.n_nodes) if tree.kind[n] == CLUSTER
            and set(tree.leaf_elem[tree.lo[n]:tree.hi[n]]) == set(cube_elems)]
    assert cand, "the BVH keeps the cube's faces in one cluster"
    cube = cand[0]
    rec = [n for n in _polygon_roots(tree) if mesh.elem_surface[tree.leaf_elem[tree.lo[n]]] == 0][0]
    out, spread = np.zeros(6), np.zeros(2)
    g = K.geometry(tree)
    args = (tree.kind, tree.elem, tree.area, tree.n_corners, tree.has_outline, tree.first_child, tree.n_child,
            g, g, False, out, spread)
    f = K.link_factor(rec, cube, *args)
    members = sum(polygon_to_polygon(square, face) for face in faces)
    assert f == pytest.approx(members, rel=CLUSTER_TOLERANCE)
    # the cluster receiving: power per unit radiosity of the square, over the cube's area
    f_eff = K.link_factor(cube, rec, *args)
    a_sq = 1.0
    power = sum(a_sq * polygon_to_polygon(square, face) for face in faces)  # A_sq F_sq->face = A_face F_face->sq
    assert f_eff * tree.area[cube] == pytest.approx(power, rel=CLUSTER_TOLERANCE)
    # and the face turned to the square (its bottom, -z, the only member facing down) takes its
    # own factor through its channel, taken at its own centroid (measured 0.04 %; 3 % at the
    # cluster's centroid, which the face lies the cube's half-height off)
    bottom = [f for f in faces if np.allclose(f[:, 2], 8.0)][0]
    exact = polygon_to_polygon(square, bottom) * a_sq / 0.25  # F_bottom->square
    assert out[5] == pytest.approx(exact, rel=CHANNEL_TOLERANCE), (out[5], exact)


DOOR_HEAD_SCENE = HEAD + """
[[surfaces]]
name = "lintel"
polygon = [[0, 0, 2.1], [0, 0, 2.7], [0, 1, 2.7], [0, 1, 2.1]]
material = "a"
[[surfaces]]
name = "head"
polygon = [[0, 1, 2.1], [0.1, 1, 2.1], [0.1, 0, 2.1], [0, 0, 2.1]]
material = "a"
[[surfaces]]
name = "far wall"
polygon = [[-3, -1, 0], [-3, 2, 0], [-3, 2, 2.7], [-3, -1, 2.7]]
material = "a"
"""


def test_receiving_cluster_channel_gathers_where_its_members_are(tmp_path):
    """A door's lintel (facing -x, 0.6 m2) and its head (the strip under it, facing down, 0.1 m2)
    in one cluster, receiving from a wall 3 m away that rises above the head's plane: the head's
    channel (-z, the only member facing down) must gather the head's own exact factor
    (Lambert, analytic.polygon_to_polygon, which clips the wall to the head's half-space). At the
    cluster's centroid, 0.26 m above the head, it saw 21 % too much wall (the corridor's door head,
    docs/large-scenes.md)."""
    scene = _scene(tmp_path, DOOR_HEAD_SCENE)
    mesh = build_mesh(scene, 0.05, 0.05)
    tree = build_tree(mesh, np.ones(mesh.n_elements, bool))
    door = set(np.flatnonzero(mesh.elem_surface <= 1))
    cand = [n for n in range(tree.n_nodes) if tree.kind[n] == CLUSTER
            and set(tree.leaf_elem[tree.lo[n]:tree.hi[n]]) == door]
    assert cand, "the BVH keeps the lintel and the head in one cluster"
    wall = [n for n in _polygon_roots(tree) if mesh.elem_surface[tree.leaf_elem[tree.lo[n]]] == 2][0]
    out, spread = np.zeros(6), np.zeros(2)
    g = K.geometry(tree)
    K.link_factor(cand[0], wall, tree.kind, tree.elem, tree.area, tree.n_corners, tree.has_outline,
                  tree.first_child, tree.n_child, g, g, False, out, spread)
    head, far = (np.array(scene.surfaces[k].polygons[0], dtype=float) for k in (1, 2))
    lintel = np.array(scene.surfaces[0].polygons[0], dtype=float)
    assert out[5] == pytest.approx(polygon_to_polygon(head, far), rel=CHANNEL_TOLERANCE)
    # and the lintel's channel (-x) its own (measured +1.3 %; +2.2 % at the cluster's centroid)
    assert out[1] == pytest.approx(polygon_to_polygon(lintel, far), rel=CHANNEL_TOLERANCE)


def _furnace(rho, emittance=2.0):
    return f"""
[materials.wall]
reflectance = {rho}
emittance = {emittance}
[[surfaces]]
name = "room"
box = {{ min = [0, 0, 0], max = [4, 3, 2.5] }}
material = "wall"
[[surfaces]]
name = "cabinet"
box = {{ min = [1, 1, 0], max = [2, 1.6, 0.8] }}
facing = "outward"
material = "wall"
"""


#: the links' raw form-factor sums in a closed room (before `solve.balance`) against 1, area-
#: weighted mean and 95th percentile per link_tolerance (measured 4.5 % / 9.5 %, 1.6 % / 4.3 %,
#: 0.22 % / 0.66 %)
RAW_SUM_TOLERANCE = {1e-3: (0.08, 0.15), 1e-4: (0.03, 0.07), 1e-5: (0.005, 0.015)}


def test_links_alone_sum_to_one_in_a_closed_room(tmp_path):
    """In a closed room (with a cabinet) every element's form factors sum to 1 (closed form). The
    links' own sums, before the balance scales them to the rays' closures, must approach 1 as
    link_tolerance falls: the balance corrects a residual of the links, it does not make them.
    (The furnace B = E / (1 - rho) holds by construction once the rows are scaled to closures of 1,
    so it is no test of the links; this is.)"""
    scene = _scene(tmp_path, _furnace(0.9))
    means = []
    for tol, (mean_tol, p95_tol) in RAW_SUM_TOLERANCE.items():
        st = dataclasses.replace(scene_settings(scene, preset="draft", transport="hierarchical"),
                                 link_tolerance=tol)
        sol = solve_scene(scene, st, workers=1, use_cache=False)
        dev = sol.summary["transport"]["closure_deviation"]
        assert dev["mean"] < mean_tol and dev["p95"] < p95_tol, (tol, dev)
        means.append(dev["mean"])
    assert means[0] > means[1] > means[2], means


def _open_box(rho):
    """A unit cube without its lid, every face reflecting rho and emitting 1 lm/m2."""
    polys = {
        "floor": "[[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]",
        "wall y=0": "[[0, 0, 0], [0, 0, 1], [1, 0, 1], [1, 0, 0]]",
        "wall y=1": "[[0, 1, 0], [1, 1, 0], [1, 1, 1], [0, 1, 1]]",
        "wall x=0": "[[0, 0, 0], [0, 1, 0], [0, 1, 1], [0, 0, 1]]",
        "wall x=1": "[[1, 0, 0], [1, 0, 1], [1, 1, 1], [1, 1, 0]]",
    }
    text = f"[materials.w]\nreflectance = {rho}\nemittance = 1.0\n"
    for name, poly in polys.items():
        text += f'[[surfaces]]\nname = "{name}"\nmaterial = "w"\npolygon = {poly}\n'
    return text + "[solve]\nmax_patch_area = 0.01\nmax_element_area = 0.01\nlink_tolerance = 1e-4\n"


#: the open box at rho = 0: each element's irradiance is its closure (the rays' hit fraction, to
#: which the balance scales the links) against 1 - F(element -> opening) in closed form: the
#: total (measured 1e-4), the 95th-percentile element (measured 1.3 %: 1024 stratified rays each)
OPEN_BOX_TOTAL = 0.002
OPEN_BOX_P95 = 0.03


def test_open_box_closures_match_the_view_factor_to_the_opening(tmp_path):
    """The closures the balance scales to are an independent estimate: in a unit cube without its
    lid, black (rho = 0) and emitting E = 1, the gathered irradiance of each element is what its
    rays say it sees of the box, and must match 1 - F(element -> opening) from Lambert's closed
    form element by element; the escaped flux is E x A_opening x F(opening -> box) = 1 lm of 5."""
    scene = _scene(tmp_path, _open_box(0.0))
    sol = solve_scene(scene, scene_settings(scene, preset="balanced", transport="hierarchical"), workers=1,
                      use_cache=False)
    opening = np.array([[0, 0, 1.0], [0, 1, 1], [1, 1, 1], [1, 0, 1]])  # facing down, into the box
    exact = np.array([1.0 - polygon_to_polygon(sol.vertices[c[c >= 0]], opening) for c in sol.elem_corners])
    H = sol.irradiance @ LUMINOUS
    total = float((sol.area * H).sum())
    assert total == pytest.approx(float((sol.area * exact).sum()), rel=OPEN_BOX_TOTAL)
    assert np.percentile(np.abs(H / exact - 1), 95) < OPEN_BOX_P95
    e = sol.summary["energy"]
    assert e["escaped_lm"] == pytest.approx(1.0, rel=OPEN_BOX_TOTAL * 5), e


#: the open box's escaped flux, hierarchical against the matrix path's ray-cast rows (measured
#: 0.3 % at rho 0.5, 0.1 % at 0.9), and the flux identity (measured 5e-6)
OPEN_BOX_VS_MATRIX = 0.01
FLUX_IDENTITY = 1e-3


@pytest.mark.parametrize("rho", [0.5, 0.9])
def test_open_box_flux_identity_and_escape_against_matrix(tmp_path, rho):
    """The open box reflecting rho: light leaves through the opening after many bounces, so no
    scaling can make the balance hold by itself: emitted = absorbed + escaped within 0.1 % (the
    issue's flux identity), and the escaped flux within 1 % of the matrix path's (its own rays,
    no links)."""
    scene = _scene(tmp_path, _open_box(rho))
    out = {}
    for transport in ("matrix", "hierarchical"):
        st = scene_settings(scene, preset="draft", transport=transport, backend="raycast")
        out[transport] = solve_scene(scene, st, workers=1, use_cache=False).summary["energy"]
    h, m = out["hierarchical"], out["matrix"]
    assert abs(h["relative_residual"]) < FLUX_IDENTITY, h
    assert h["escaped_lm"] == pytest.approx(m["escaped_lm"], rel=OPEN_BOX_VS_MATRIX), (h, m)
    assert h["escaped_lm"] > 0.3 * h["emitted_lm"]  # well above rho = 0's 20 %: the bounces count


FURNISHED = """
[materials.floor]
reflectance = [0.4, 0.35, 0.3]
[materials.wall]
reflectance = 0.7
[materials.ceiling]
reflectance = 0.8
[materials.desk]
reflectance = 0.5
[materials.panel]
reflectance = 0.8
emittance = 4000
[[surfaces]]
name = "floor"
material = "floor"
polygon = [[0, 0, 0], [4, 0, 0], [4, 3, 0], [0, 3, 0]]
[[surfaces]]
name = "ceiling"
material = "ceiling"
polygon = [[0, 0, 2.6], [0, 3, 2.6], [4, 3, 2.6], [4, 0, 2.6]]
[[surfaces]]
name = "wall y=0"
material = "wall"
polygon = [[0, 0, 0], [0, 0, 2.6], [4, 0, 2.6], [4, 0, 0]]
[[surfaces]]
name = "wall y=3"
material = "wall"
polygon = [[0, 3, 0], [4, 3, 0], [4, 3, 2.6], [0, 3, 2.6]]
[[surfaces]]
name = "wall x=0"
material = "wall"
polygon = [[0, 0, 0], [0, 3, 0], [0, 3, 2.6], [0, 0, 2.6]]
[[surfaces]]
name = "wall x=4"
material = "wall"
polygon = [[4, 0, 0], [4, 0, 2.6], [4, 3, 2.6], [4, 3, 0]]
[[surfaces]]
name = "desk"
box = { min = [1.2, 1.0, 0], max = [2.8, 1.8, 0.75] }
facing = "outward"
material = "desk"
[[surfaces]]
name = "panel"
material = "panel"
polygon = [[1.7, 1.1, 2.59], [1.7, 1.9, 2.59], [2.3, 1.9, 2.59], [2.3, 1.1, 2.59]]
[[luminaires]]
name = "bulb"
position = [3.2, 0.8, 2.3]
intensity = 250
[solve]
preset = "draft"
max_patch_area = 0.04
max_element_area = 0.04
link_tolerance = 1e-4
"""


def _surface_means(sol, n):
    out = []
    for i in range(n):
        sel = (sol.surface_id == i) & ~sol.hidden
        out.append(float((sol.irradiance[sel] @ LUMINOUS * sol.area[sel]).sum() / sol.area[sel].sum()))
    return np.array(out)


def test_hierarchical_matches_matrix_per_surface(tmp_path):
    """A furnished room lit by a point source and an emitting panel, one element per patch (the
    matrix path's sources are then the hierarchy's leaves): every surface's mean irradiance
    within SURFACE_TOLERANCE of the matrix path's, the flux identity of both to 0.5 %."""
    scene = _scene(tmp_path, FURNISHED)
    sols = {}
    for transport in ("matrix", "hierarchical"):
        st = scene_settings(scene, transport=transport, backend="raycast")
        sols[transport] = solve_scene(scene, st, workers=1, use_cache=False)
    m, h = sols["matrix"], sols["hierarchical"]
    assert h.summary["transport"]["method"] == "hierarchical"
    assert m.summary["transport"]["method"] == "matrix"
    assert np.array_equal(m.hidden, h.hidden)
    em, eh = _surface_means(m, len(scene.surfaces)), _surface_means(h, len(scene.surfaces))
    rel = np.abs(eh / em - 1.0)
    assert rel.max() < SURFACE_TOLERANCE, dict(zip([s.label for s in scene.surfaces], rel.round(4)))
    for sol in (m, h):
        assert abs(sol.summary["energy"]["relative_residual"]) < 0.005


def test_office_dim_receivers_match_matrix_per_surface():
    """The office sample room at the balanced preset, one element per patch (like against like):
    its two emitting ceiling panels, lit only by the room and mostly by the top of the wall beside
    each (bright where the panel lights it: the source's mean is not what the panel sees), and
    every other surface, within SURFACE_TOLERANCE of the matrix path. Before the
    receiver-relative threshold (transport.receiver_thresholds) the panels were 1.5 % and 1.4 %
    low; measured 0.85 % and 0.6 % (a matrix finer than both, 4 x the elements and 4096 rays,
    puts the matrix here 0.4-0.7 % low itself, docs/large-scenes.md)."""
    from pathlib import Path

    scene = load_scene(Path(__file__).resolve().parent.parent / "sample_rooms" / "office" / "scene.toml")
    sols = {}
    for transport in ("matrix", "hierarchical"):
        st = scene_settings(scene, transport=transport, backend="raycast")
        st = dataclasses.replace(st, max_patch_area=st.max_element_area)
        sols[transport] = solve_scene(scene, st, workers=1, use_cache=False)
    n = len(scene.surfaces)
    em, eh = _surface_means(sols["matrix"], n), _surface_means(sols["hierarchical"], n)
    rel = np.abs(eh / em - 1.0)
    assert rel.max() < SURFACE_TOLERANCE, dict(zip([s.label for s in scene.surfaces], rel.round(4)))
    assert abs(sols["hierarchical"].summary["energy"]["relative_residual"]) < 0.001
    # the knob: [solve] receiver_share = 0 turns the second test off, fewer links, the panels'
    # error back above the tolerance (measured 1.5 %)
    st = scene_settings(scene, transport="hierarchical", backend="raycast", receiver_share=0.0)
    off = solve_scene(scene, dataclasses.replace(st, max_patch_area=st.max_element_area), workers=1, use_cache=False)
    t_on, t_off = sols["hierarchical"].summary["transport"], off.summary["transport"]
    assert t_off["receiver_share"] == 0.0 and t_on["receiver_share"] == pytest.approx(2e-3)
    assert t_off["links"] < t_on["links"]
    assert np.abs(_surface_means(off, n) / em - 1.0).max() > SURFACE_TOLERANCE


# --- through the command line ------------------------------------------------------------------

BOX_ROOM = """
[materials.w]
reflectance = 0.5
emittance = 1.0
[[surfaces]]
box = { min = [0, 0, 0], max = [2, 2, 2] }
material = "w"
"""


@pytest.mark.parametrize("key, value, words", [
    ("link_tolerance", "0", "must be positive"), ("link_tolerance", "-1e-4", "must be positive"),
    ("link_tolerance", '"fine"', "number"), ("link_tolerance", "1.5", "below 1"),
    ("link_tolerance", "true", "number"),
    ("receiver_share", "-1e-3", "must be positive (or 0 for off)"), ("receiver_share", '"more"', "number"),
    ("receiver_share", "1.5", "below 1"), ("receiver_share", "nan", "not a finite number")])
def test_bad_link_tolerance_or_receiver_share_is_one_line_exit_2(tmp_path, key, value, words):
    from conftest import run_cli

    scene = tmp_path / "bad.toml"
    scene.write_text(BOX_ROOM + f"[solve]\n{key} = {value}\n")
    proc = run_cli("solve", scene, "-o", tmp_path / "out")
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "bad.toml" in lines[0] and f"solve.{key}" in lines[0], lines[0]
    assert words in lines[0], lines[0]
    assert not (tmp_path / "out" / "solution.npz").exists()


def test_bad_transport_is_one_line_exit_2(tmp_path):
    from conftest import run_cli

    scene = tmp_path / "bad.toml"
    scene.write_text(BOX_ROOM + '[solve]\ntransport = "radiant"\n')
    proc = run_cli("solve", scene, "-o", tmp_path / "out")
    assert proc.returncode == 2, proc.stderr
    line = proc.stderr.strip()
    assert "\n" not in line and "solve.transport" in line and "hierarchical" in line, line


def test_guard_refuses_a_hierarchy_that_cannot_fit_naming_its_bytes(tmp_path):
    """A 200 x 200 m floor cut into 1 cm2 elements (about 8e8 of them): refused before any work,
    one line naming the hierarchy and what its nodes and links would need."""
    from conftest import run_cli

    scene = tmp_path / "huge.toml"
    scene.write_text("""
[materials.w]
reflectance = 0.5
emittance = 1.0
[[surfaces]]
box = { min = [0, 0, 0], max = [200, 200, 3] }
material = "w"
[solve]
max_patch_area = 0.01
max_element_area = 0.0001
""")
    proc = run_cli("solve", scene, "-o", tmp_path / "out", "--transport", "hierarchical")
    assert proc.returncode == 2, proc.stderr
    line = proc.stderr.strip()
    assert "\n" not in line and "Traceback" not in line, line
    assert "huge.toml" in line and "hierarchical radiosity" in line, line
    for words in ("for the nodes and leaves", "links per element", "GB"):
        assert words in line, line
    assert not (tmp_path / "out").exists() or not (tmp_path / "out" / "solution.npz").exists()


def test_summary_records_the_transport_of_either_method(tmp_path):
    """`radiosity solve --transport M`: summary.json's transport names the method, its links,
    links per element, bytes, rounds and error estimate; the matrix counts its stored factors."""
    import json

    from conftest import run_cli

    scene = tmp_path / "room.toml"
    scene.write_text(BOX_ROOM + '[solve]\npreset = "draft"\n')
    for method in ("matrix", "hierarchical"):
        out = tmp_path / method
        proc = run_cli("solve", scene, "-o", out, "--transport", method, "--backend", "raycast", "-q")
        assert proc.returncode == 0, proc.stderr
        summary = json.loads((out / "summary.json").read_text())
        tr = summary["transport"]
        assert tr["method"] == method
        for key in ("links", "links_per_element", "bytes", "rounds", "error_estimate"):
            assert key in tr, tr
        assert tr["links"] > 0 and tr["bytes"] > 0 and tr["rounds"] >= 1
        assert tr["links_per_element"] == pytest.approx(tr["links"] / (summary["counts"]["elements"]
                                                                       - summary["counts"]["hidden_elements"])
                                                        if method == "hierarchical" else
                                                        tr["links"] / summary["counts"]["elements"])
        assert summary["settings"]["transport"] == method


def _mirror_furnace():
    text = """
[materials.wall]
reflectance = 0.5
emittance = 1.0
[materials.mirror]
reflectance = 0.1
specular = 0.4
emittance = 1.0
"""
    polys = {
        "floor": "[[0, 0, 0], [3, 0, 0], [3, 2, 0], [0, 2, 0]]",
        "ceiling": "[[0, 0, 2.5], [0, 2, 2.5], [3, 2, 2.5], [3, 0, 2.5]]",
        "wall y=0": "[[0, 0, 0], [0, 0, 2.5], [3, 0, 2.5], [3, 0, 0]]",
        "wall y=2": "[[0, 2, 0], [3, 2, 0], [3, 2, 2.5], [0, 2, 2.5]]",
        "wall x=3": "[[3, 0, 0], [3, 0, 2.5], [3, 2, 2.5], [3, 2, 0]]",
        "wall x=0 below": "[[0, 0, 0], [0, 2, 0], [0, 2, 0.5], [0, 0, 0.5]]",
        "wall x=0 above": "[[0, 0, 2.0], [0, 2, 2.0], [0, 2, 2.5], [0, 0, 2.5]]",
        "wall x=0 left": "[[0, 0, 0.5], [0, 0.25, 0.5], [0, 0.25, 2.0], [0, 0, 2.0]]",
        "wall x=0 right": "[[0, 1.75, 0.5], [0, 2, 0.5], [0, 2, 2.0], [0, 1.75, 2.0]]",
    }
    for name, poly in polys.items():
        text += f'[[surfaces]]\nname = "{name}"\nmaterial = "wall"\npolygon = {poly}\n'
    text += ('[[surfaces]]\nname = "mirror"\nmaterial = "mirror"\n'
             'polygon = [[0, 0.25, 0.5], [0, 1.75, 0.5], [0, 1.75, 2.0], [0, 0.25, 2.0]]\n'
             '[solve]\npreset = "draft"\nlink_tolerance = 1e-4\n')
    return text


#: the furnace with a mirror, per element (measured 0.7 % at most; single-bounce links by way of
#: the mirror, the rest balanced)
MIRROR_FURNACE_TOLERANCE = 0.01


def test_furnace_with_a_mirror_sees_itself_in_it(tmp_path):
    """A closed room whose walls reflect rho = 0.5 and emit E, one wall holding a mirror flush in
    it (diffuse 0.1 + specular 0.4 = rho, emitting E): the mirror shows a uniform scene, so every
    diffuse element keeps B = E / (1 - rho) and the mirror's diffuse part is (1 - s) E / (1 - rho);
    the links by way of the mirror carry what it reflects (without them the walls facing it would
    miss s F of their light)."""
    scene = _scene(tmp_path, _mirror_furnace())
    sol = solve_scene(scene, scene_settings(scene, transport="hierarchical"), workers=1, use_cache=False)
    mirror = sol.surface_id == len(scene.surfaces) - 1
    vis = ~sol.hidden
    B = sol.radiosity[:, 0]
    assert np.abs(B[vis & ~mirror] / 2.0 - 1).max() < MIRROR_FURNACE_TOLERANCE
    assert np.abs(B[vis & mirror] / 1.2 - 1).max() < MIRROR_FURNACE_TOLERANCE
    spec = sol.summary["transport"]["specular"]
    assert spec["reflectors"][0]["kind"] == "mirror" and spec["reflectors"][0]["links"] > 0
    e = sol.summary["energy"]
    assert abs(e["relative_residual"]) < 0.005, e
