"""The project's OBJ/MTL reader (radiosity/scene/objfile.py) against trimesh's reading of the same
files (`meshfiles.read_with_trimesh`, the path every OBJ took before): the parts must be equal
exactly (names, materials, every triangle's coordinates bit for bit, in the same order)."""

import random
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from radiosity.scene.meshfiles import MeshFileError, read_mesh_file, read_with_trimesh
from radiosity.scene.objfile import ObjUnsupported, read_obj

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = [ROOT / "sample_rooms/office/furniture.obj", ROOT / "sample_rooms/glass_lobby/reflector.obj"]

V8 = "".join(f"v {x} {y} {z}\n" for x, y, z in
             [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)])
MTL2 = "newmtl wood\nKd 0.5 0.3 0.1\nnewmtl metal\nKd 0.6 0.6 0.6\nKs 0.1 0.1 0.1\nNs 20\nillum 2\n"


def assert_same(ours, ref):
    assert [(p.name, p.material) for p in ours] == [(p.name, p.material) for p in ref]
    for a, b in zip(ours, ref):
        assert a.triangles.dtype == b.triangles.dtype and a.triangles.shape == b.triangles.shape
        assert np.array_equal(a.triangles, b.triangles), a.name


def both(path, scale=1.0, handled=True):
    """Our parts and trimesh's for ``path``; ``handled``: our reader must read it itself."""
    if handled:
        read_obj(path)  # raises ObjUnsupported if it would fall back
    else:
        with pytest.raises(ObjUnsupported):
            read_obj(path)
    return read_mesh_file(path, scale, path.name), read_with_trimesh(path, scale, path.name)


def write(tmp_path, obj, mtl=None, name="m"):
    (tmp_path / f"{name}.obj").write_text(obj)
    if mtl is not None:
        (tmp_path / f"{name}.mtl").write_text(mtl)
    return tmp_path / f"{name}.obj"


@pytest.mark.parametrize("path", SAMPLES, ids=lambda p: p.name)
@pytest.mark.parametrize("scale", [1.0, 0.0254])
def test_sample_objs_read_as_trimesh_reads_them(path, scale):
    assert_same(*both(path, scale))


CASES = {
    "no groups, no mtl": V8 + "f 1 2 3\nf 1 3 4\n",
    "o and g, one material": "mtllib m.mtl\no chair\ng seat\n" + V8
    + "usemtl wood\nf 1 2 3 4\ng back\nf 5 6 7 8\no desk\nusemtl wood\nf 1 2 6 5\n",
    "g before o": "mtllib m.mtl\ng grp\no obj\n" + V8 + "usemtl wood\nf 1 2 3\nusemtl metal\nf 1 3 4\n",
    "usemtl switches inside a group": "mtllib m.mtl\no box\n" + V8
    + "usemtl wood\nf 1 2 3\nusemtl metal\nf 1 3 4\nusemtl wood\nf 5 6 7\nusemtl metal\nf 5 7 8\n",
    "faces before the first usemtl": "mtllib m.mtl\n" + V8 + "f 1 2 3\nusemtl metal\nf 1 3 4\n",
    "usemtl not in the mtl": "mtllib m.mtl\no a\n" + V8 + "usemtl wood\nf 1 2 3\nusemtl glass\nf 1 3 4\n",
    "quads (all first halves, then second)": V8 + "f 1 2 3 4\nf 5 6 7 8\nf 1 2 6 5\n",
    "n-gons fanned": V8 + "f 1 2 3 4 8 5\nf 2 3 7 6 1\n",
    "mixed tri, quad, n-gon in one group": V8 + "f 1 2 3\nf 5 6 7 8\nf 1 2 6 5 4\nf 2 3 7\n",
    "v/vt/vn": V8 + "vt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\nf 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/2/1\n",
    "v//vn": V8 + "vn 0 0 1\nf 1//1 2//1 3//1 4//1\n",
    "v/vt with a material": "mtllib m.mtl\n" + V8 + "vt 0 0\nvt 1 1\nusemtl wood\nf 1/1 2/2 3/1\n",
    "v/vt, texture index out of range": V8 + "vt 0 0\nf 1/1 2/5 3/1\n",
    "negative indices": V8 + "f -8 -7 -6\nf -4 -3 -2 -1\n",
    "negative, v/vt/vn": V8 + "vt 0 0\nvn 0 0 1\nf -8/-1/-1 -7/-1/-1 -6/-1/-1\n",
    "missing mtl file": "mtllib gone.mtl\no a\n" + V8 + "usemtl wood\nf 1 2 3\nusemtl metal\nf 1 3 4\n",
    "degenerate faces dropped": V8 + "f 1 2 3\nf 1 1 2\nf 1 2 2 1\n",
    "crlf, comments, blank lines, w and colours": "# made by hand\r\n\r\n"
    + V8.replace("\n", " 1.0\r\n") + "\r\n# faces\r\nf 1 2 3\r\n",
    "vertex colours": "".join(f"v {i} {i * i} {i % 3} 0.5 0.5 0.5\n" for i in range(6))
    + "f 1 2 3\nf 4 5 6\n",
    "repeated names": "mtllib m.mtl\no part_1\n" + V8 + "f 1 2 3\nusemtl metal\nf 1 3 4\n",
    "kd scalar: trimesh drops every material": "mtllib m.mtl\no a\n" + V8
    + "usemtl wood\nf 1 2 3\nusemtl metal\nf 1 3 4\n",
    "numbers": "v 1e-3 -.5 2.\nv +1.25E+1 0 0\nv 0.1 0.2 0.30000000000000004\nf 1 2 3\n",
    "continuation line": V8 + "f 1 2 \\\n3\n",
    "forward references": "f 1 2 3\n" + V8,
}
MTLS = {"kd scalar: trimesh drops every material": "newmtl wood\nKd 0.5\nnewmtl metal\nKd 1 1 1\n"}


@pytest.mark.parametrize("case", list(CASES))
def test_synthetic_objs_read_as_trimesh_reads_them(tmp_path, case):
    path = write(tmp_path, CASES[case], MTLS.get(case, MTL2))
    ours, ref = both(path)
    assert_same(ours, ref)


def test_the_cases_cover_what_they_say(tmp_path):
    """Names and materials of a few cases, written out (the rules in objfile's docstring)."""
    def parts(case):
        return [(p.name, p.material, len(p.triangles))
                for p in read_mesh_file(write(tmp_path, CASES[case], MTLS.get(case, MTL2)), 1.0)]
    assert parts("usemtl switches inside a group") == [("metal", "metal", 2), ("wood", "wood", 2)]
    assert parts("o and g, one material")[0][:2] == ("wood", "wood")
    assert parts("g before o") == [("metal", "metal", 1), ("wood", "wood", 1)]
    assert parts("usemtl not in the mtl") == [("glass", None, 1), ("wood", "wood", 1)]
    assert parts("missing mtl file") == [("a", None, 1), ("a_1", None, 1)]
    assert parts("repeated names") == [("metal", "metal", 1), ("part_1", None, 1)]
    assert parts("v/vt, texture index out of range") == [("m.obj", None, 1)]
    assert parts("v/vt/vn") == [("m.obj", "material_0", 2)]
    assert parts("degenerate faces dropped") == [("m.obj", None, 1)]
    quads = read_mesh_file(write(tmp_path, CASES["quads (all first halves, then second)"]), 1.0)
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    assert np.array_equal(quads[0].triangles[0], v[[0, 1, 2]])
    assert np.array_equal(quads[0].triangles[3], v[[2, 3, 0]])


UNSUPPORTED = {
    "line elements": V8 + "l 1 2\nf 1 2 3\n",
    "points": V8 + "p 1\nf 1 2 3\n",
    "free-form": V8 + "cstype bspline\ndeg 3\nf 1 2 3\n",
    "tabs": V8 + "f\t1\t2\t3\n",
    "indented keyword": V8 + "  f 1 2 3\n",
    "relative index before the last vertex": "v 0 0 0\nv 1 0 0\nv 1 1 0\nf -3 -2 -1\n" + V8 + "f 1 2 3\n",
    "index 0": V8 + "f 0 1 2\nf 1 2 3\n",
    "usemtl in a comment": "mtllib m.mtl\n# usemtl metal\n" + V8 + "usemtl wood\nf 1 2 3\n",
    "mixed forms of one length": V8 + "vt 0 0\nvn 0 0 1\nf 1/1 2/1 3/1\nf 1//1 3//1 4//1\n",
    "nan": "v nan 0 0\n" + V8 + "f 2 3 4\n",
    "vertex lines of two lengths": "v 0 0 0 1\n" + V8 + "f 1 2 3\n",
    "empty object name": "o  \n" + V8 + "f 1 2 3\n",
}


@pytest.mark.parametrize("case", list(UNSUPPORTED))
def test_what_the_reader_leaves_to_trimesh_is_read_by_trimesh(tmp_path, case):
    path = write(tmp_path, UNSUPPORTED[case], MTL2)
    try:
        ours, ref = both(path, handled=False)
    except MeshFileError:  # then trimesh's path must refuse it too
        with pytest.raises(MeshFileError):
            read_with_trimesh(path, 1.0, path.name)
        return
    assert_same(ours, ref)


@pytest.mark.parametrize("obj, why", [
    (V8 + "f 1 2 9\n", "refers to vertex 9, but the file has 8 vertices"),
    (V8 + "vn 0 0 1\nf 1//1 2//1 12//1\n", "refers to vertex 12"),
    (V8 + "f 1 2 -9\n", "refers to vertex -9"),
    ("f 1 2 3\n", "refers to vertex 1, but the file has 0 vertices"),
])
def test_bad_indices_are_one_line_errors(tmp_path, obj, why):
    path = write(tmp_path, obj)
    with pytest.raises(MeshFileError) as ours:
        read_mesh_file(path, 1.0, "f.obj")
    msg = str(ours.value)
    assert msg.startswith("cannot read mesh file 'f.obj': ") and why in msg and "\n" not in msg
    if obj != "f 1 2 3\n":  # trimesh refuses these too (the last it reads as having no faces)
        with pytest.raises(MeshFileError, match="cannot read mesh file 'f.obj'"):
            read_with_trimesh(path, 1.0, "f.obj")


@pytest.mark.parametrize("obj, why", [
    (V8, "has no faces"), ("", "has no faces"), (V8 + "f 1 1 2\n", "has no faces"),
    ("v 1e999 0 0\n" + V8 + "f 1 2 3\n", "NaN or infinite"),
])
def test_unusable_files_are_the_same_errors_as_before(tmp_path, obj, why):
    path = write(tmp_path, obj)
    with pytest.raises(MeshFileError, match=why) as ours:
        read_mesh_file(path, 1.0, "f.obj")
    with pytest.raises(MeshFileError) as ref:
        read_with_trimesh(path, 1.0, "f.obj")
    assert str(ours.value) == str(ref.value)


def _random_obj(rng: random.Random) -> tuple[str, str | None]:
    nv = rng.randint(4, 10)
    lines = []
    if rng.random() < 0.7:
        lines.append("mtllib m.mtl")
    names = ["wood", "metal", "glass", "wood_1", "a b"]
    fmt = [lambda x: f"{x:.6f}", lambda x: repr(x), lambda x: f"{x:.3e}", lambda x: f"{x:g}"]
    verts = [" ".join(rng.choice(fmt)(rng.uniform(-5, 5)) for _ in range(3)) for _ in range(nv)]
    n_vt = rng.choice([0, 0, 2, 5])
    n_vn = rng.choice([0, 0, 1, 3])
    head = [f"v {v}" for v in verts] + [f"vt {rng.random():.4f} {rng.random():.4f}"
                                        for _ in range(n_vt)] + ["vn 0 0 1" for _ in range(n_vn)]
    vertices_first = rng.random() < 0.7
    if vertices_first:
        lines += head
    forms = ["v"] + (["v/vt"] if n_vt else []) + (["v//vn"] if n_vn else []) \
        + (["v/vt/vn"] if n_vt and n_vn else [])
    one_form = rng.choice(forms)
    for _ in range(rng.randint(1, 8)):
        r = rng.random()
        if r < 0.15:
            lines.append(f"o {rng.choice(['chair', 'desk', 'part_2'])}")
        elif r < 0.25:
            lines.append(f"g {rng.choice(['g1', 'g2'])}")
        elif r < 0.3:
            lines.append("s off")
        elif r < 0.5:
            lines.append(f"usemtl {rng.choice(names)}")
        for _ in range(rng.randint(1, 4)):
            k = min(nv, rng.choice([3, 3, 4, 4, 5, 6]))
            ids = rng.sample(range(1, nv + 1), k)
            form = one_form if rng.random() < 0.8 else rng.choice(forms)
            corners = []
            for i in ids:
                v = i - nv - 1 if vertices_first and rng.random() < 0.2 else i
                t = rng.randint(1, n_vt + (rng.random() < 0.1)) if n_vt else 0
                n = rng.randint(1, n_vn) if n_vn else 0
                corners.append({"v": f"{v}", "v/vt": f"{v}/{t}", "v//vn": f"{v}//{n}",
                                "v/vt/vn": f"{v}/{t}/{n}"}[form])
            lines.append("f " + " ".join(corners))
    if not vertices_first:
        lines += head
    mtl = None
    if rng.random() < 0.8:
        mtl = "".join(f"newmtl {m}\nKd 0.5 0.5 0.5\n" for m in rng.sample(names, rng.randint(0, 3)))
    return "\n".join(lines) + "\n", mtl


def test_random_objs_read_as_trimesh_reads_them(tmp_path):
    """300 random files of the grammar the reader handles (o/g/s/usemtl anywhere, every index
    form, tris to hexagons, negative and forward indices, 0-3 materials): equal to trimesh's
    parts, or both refuse the file."""
    rng = random.Random(21)
    handled = 0
    for k in range(300):
        obj, mtl = _random_obj(rng)
        path = write(tmp_path, obj, name=f"r{k}")
        if mtl is None:
            (tmp_path / "m.mtl").unlink(missing_ok=True)
        else:
            (tmp_path / "m.mtl").write_text(mtl)
        try:
            read_obj(path)
            handled += 1
        except ObjUnsupported:
            pass
        try:
            ref = read_with_trimesh(path, 1.0, path.name)
        except MeshFileError:
            with pytest.raises(MeshFileError):
                read_mesh_file(path, 1.0, path.name)
            continue
        assert_same(read_mesh_file(path, 1.0, path.name), ref)
    assert handled > 200  # most of them without trimesh


def test_reading_the_office_obj_does_not_import_trimesh():
    code = ("import sys; from pathlib import Path; from radiosity.scene.meshfiles import "
            f"read_mesh_file; read_mesh_file(Path({str(SAMPLES[0])!r}), 1.0); "
            "print('trimesh' in sys.modules, 'scipy.spatial' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=ROOT, env={**__import__("os").environ, "PYTHONPATH": str(ROOT)})
    assert out.stdout.split() == ["False", "False"]
