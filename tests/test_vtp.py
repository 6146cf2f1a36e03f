"""The direct VTK XML PolyData writer (radiosity/results/vtp.py) against VTK's own reader: the
file VTK reads back holds exactly the points, polygons and arrays (values and dtypes) written, and
OUT/solution.vtp holds what pyvista's writer wrote of the same solution (`to_polydata`)."""

import numpy as np
import pytest

from radiosity.results.vtp import polydata_bytes, polygon_cells

pv = pytest.importorskip("pyvista")
vtk_np = pytest.importorskip("vtkmodules.util.numpy_support")


def _read_with_vtk(path):
    """The file through vtkXMLPolyDataReader itself (not pyvista's wrapper)."""
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

    r = vtkXMLPolyDataReader()
    r.SetFileName(str(path))
    r.Update()
    assert not r.GetErrorCode()
    return r.GetOutput()


def test_mixed_polygons_and_multi_block_arrays_read_back_exactly(tmp_path):
    rng = np.random.default_rng(7)
    nv = 12000  # 12000 x 3 float64 = 288 kB: nine 32 kB compressor blocks, a partial last one
    points = rng.random((nv, 3)) * 10.0
    corners = rng.integers(0, nv, size=(5000, 4))
    corners[::3, 3] = -1  # every third element a triangle
    conn, offsets = polygon_cells(corners)
    cells = {"radiosity": rng.random((5000, 3)), "area": rng.random(5000).astype(">f8"),
             "patch_id": rng.integers(-5, 1 << 40, 5000), "material_id": rng.integers(0, 9, 5000).astype(np.int32),
             "hidden": (rng.random(5000) < 0.2).astype(np.uint8), "single": rng.random(5000).astype(np.float32)}
    pts_data = {"radiosity": rng.random((nv, 3)), "luminance": rng.random(nv)}
    path = tmp_path / "m.vtp"
    path.write_bytes(polydata_bytes(points, conn, offsets, cell_data=cells, point_data=pts_data,
                                    field_data={"run_id": ["20261222-abc"]}))
    out = _read_with_vtk(path)
    assert out.GetNumberOfPoints() == nv and out.GetNumberOfPolys() == 5000
    np.testing.assert_array_equal(vtk_np.vtk_to_numpy(out.GetPoints().GetData()), points)
    polys = out.GetPolys()
    np.testing.assert_array_equal(vtk_np.vtk_to_numpy(polys.GetConnectivityArray()), conn)
    np.testing.assert_array_equal(vtk_np.vtk_to_numpy(polys.GetOffsetsArray()), np.concatenate([[0], offsets]))
    sizes = np.diff(np.concatenate([[0], offsets]))
    assert sizes[0] == 3 and sizes[1] == 4 and set(sizes) == {3, 4}
    for data, ref in ((out.GetCellData(), cells), (out.GetPointData(), pts_data)):
        assert [data.GetArrayName(i) for i in range(data.GetNumberOfArrays())] == list(ref)
        for name, values in ref.items():
            got = vtk_np.vtk_to_numpy(data.GetArray(name))
            assert got.dtype == values.dtype.newbyteorder("="), name
            np.testing.assert_array_equal(got, values, err_msg=name)
    assert out.GetPointData().GetScalars().GetName() == "radiosity"
    assert out.GetFieldData().GetAbstractArray("run_id").GetValue(0) == "20261222-abc"


def test_empty_arrays_and_bad_rows(tmp_path):
    path = tmp_path / "e.vtp"
    path.write_bytes(polydata_bytes(np.zeros((0, 3)), np.zeros(0, np.int64), np.zeros(0, np.int64),
                                    cell_data={"area": np.zeros(0)}, point_data={}))
    out = _read_with_vtk(path)
    assert out.GetNumberOfPoints() == 0 and out.GetNumberOfPolys() == 0
    with pytest.raises(ValueError, match="'area' has 2 rows, expected 1"):
        polydata_bytes(np.zeros((3, 3)), np.arange(3), np.array([3]), cell_data={"area": np.zeros(2)},
                       point_data={})


def test_solution_vtp_equals_pyvistas_file(write_scene, tmp_path):
    """OUT/solution.vtp (direct writer) against pyvista's save of `to_polydata` of the same
    solution: the same points, faces, array names in order, dtypes and values, and the run id."""
    from radiosity.pipeline import solve_scene, write_solution
    from radiosity.results.export import to_polydata
    from radiosity.results.solution import Solution
    from radiosity.scene.load import load_scene

    room = write_scene("""
[materials.wall]
reflectance = 0.5
[materials.lamp]
reflectance = 0.0
emittance = 1000
[[surfaces]]
box = { min = [0, 0, 0], max = [2, 3, 2.5] }
material = "wall"
[[surfaces]]
polygon = [[0.5, 0.5, 2.49], [0.5, 1.5, 2.49], [1.5, 0.5, 2.49]]
material = "lamp"
[solve]
preset = "draft"
backend = "raycast"
""")
    out = tmp_path / "out"
    write_solution(solve_scene(load_scene(room)), out)
    sol = Solution.load(out)
    ours = pv.read(out / "solution.vtp")
    ref_mesh = to_polydata(sol)
    ref_mesh.save(tmp_path / "ref.vtp", binary=True)
    ref = pv.read(tmp_path / "ref.vtp")
    assert (sol.elem_corners[:, 3] < 0).any() and (sol.elem_corners[:, 3] >= 0).any()
    np.testing.assert_array_equal(ours.points, ref.points)
    assert ours.points.dtype == ref.points.dtype == np.float64
    np.testing.assert_array_equal(ours.faces, ref.faces)
    for kind in ("cell_data", "point_data"):
        a, b = getattr(ours, kind), getattr(ref, kind)
        assert list(a.keys()) == list(b.keys())
        for name in b.keys():
            assert a[name].dtype == b[name].dtype, name
            np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    # the point arrays, reconstructed together, are what each reconstructed alone gives
    for name, values in (("radiosity", sol.radiosity), ("luminance", sol.luminance)):
        alone = sol.vertex_values(values)
        np.testing.assert_allclose(ours.point_data[name], alone, rtol=1e-12, atol=1e-12 * np.abs(alone).max())
    with np.load(out / "solution.npz") as npz:
        assert str(ours.field_data["run_id"][0]) == str(npz["run_id"])
