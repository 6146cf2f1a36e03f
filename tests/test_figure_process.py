"""The grids' heat maps drawn by the helper process (radiosity.results.figure_process): the same
PNG bytes as drawn in this process, a drawing's error raised in the caller, and a dead helper
replaced by drawing here (nothing half-written, nothing missing)."""

import os
import signal

import numpy as np
import pytest

from radiosity.results.figure_process import FigureProcess
from radiosity.results.grids import GridResult, write_heatmaps


def _grid(name, daylight=False):
    """A 6 x 4 lattice with two points left out and a linear illuminance ramp, RGB grey."""
    nu, nv = 6, 4
    index = np.array([i for i in range(nu * nv) if i not in (3, 17)])
    lux = 100.0 + 10.0 * index
    rgb = np.repeat(lux[:, None], 3, axis=1)
    pts = np.c_[index // nv * 0.5, index % nv * 0.5, np.full(len(index), 0.8)]
    return GridResult(name=name, points=pts, normals=np.tile([0.0, 0.0, 1.0], (len(index), 1)),
                      direct=0.7 * rgb, indirect=0.3 * rgb, shape=(nu, nv), index=index,
                      axes=(np.zeros(3), np.array([2.5, 0, 0]), np.array([0, 1.5, 0])),
                      unobstructed=10000.0 if daylight else None, daylight=0.2 * lux if daylight else None)


def test_the_helper_writes_the_same_heat_maps_as_this_process(tmp_path):
    grids = [_grid("plain"), _grid("lit", daylight=True)]
    write_heatmaps(tmp_path / "here", grids)()
    with FigureProcess() as figures:
        wait = write_heatmaps(tmp_path / "helper", grids, figures)
        wait()
    names = sorted(p.name for p in (tmp_path / "here" / "grids").iterdir())
    assert names == ["lit.png", "lit_daylight_factor.png", "plain.png"]
    assert sorted(p.name for p in (tmp_path / "helper" / "grids").iterdir()) == names  # no temporary left
    for n in names:
        here = (tmp_path / "here" / "grids" / n).read_bytes()
        assert here[:8] == b"\x89PNG\r\n\x1a\n"
        assert (tmp_path / "helper" / "grids" / n).read_bytes() == here, n


def test_a_drawing_error_in_the_helper_is_raised_by_wait(tmp_path):
    (tmp_path / "grids").write_text("a file where the folder should be")
    with FigureProcess() as figures:
        wait = write_heatmaps(tmp_path, [_grid("plain")], figures)
        with pytest.raises(OSError):
            wait()


def test_a_dead_helper_leaves_the_figures_to_this_process(tmp_path):
    with FigureProcess() as figures:
        pid = figures.write(os.getpid)()
        assert pid != os.getpid()  # it did run elsewhere
        os.kill(pid, signal.SIGKILL)
        write_heatmaps(tmp_path, [_grid("plain")], figures)()
    png = tmp_path / "grids" / "plain.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in (tmp_path / "grids").iterdir()] == ["plain.png"]
