"""VTU output: round trip through meshio (cells, cell data per kind), excavation, discs,
and the .pvd time series."""

import os
import stat
import warnings
import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest

import blockdem as bd
from blockdem.io import DISC_SIDES, VTUSeries, block_outlines, write_series, write_vtu

from .conftest import jointed_model


@pytest.fixture(scope="module")
def model():
    return jointed_model()


def by_kind(mesh, name):
    """Concatenated cell data of the polygon cells and of the line cells."""
    poly = [k for k, block in enumerate(mesh.cells) if block.type == "polygon"]
    line = [k for k, block in enumerate(mesh.cells) if block.type == "line"]
    data = mesh.cell_data[name]
    return (np.concatenate([data[k] for k in poly]),
            np.concatenate([data[k] for k in line]) if line else None)


def counts(mesh):
    poly = sum(len(b.data) for b in mesh.cells if b.type == "polygon")
    line = sum(len(b.data) for b in mesh.cells if b.type == "line")
    return poly, line


def test_round_trip_cells_and_block_data(model, tmp_path):
    path = write_vtu(model, tmp_path / "out" / "step.vtu")
    mesh = meshio.read(path)
    live = np.flatnonzero(~model.removed)
    c = model.contacts
    assert counts(mesh) == (len(live), len(c)) == (18, len(c))
    assert len(c) > 10
    ids, contact_ids = by_kind(mesh, "block_id")
    assert sorted(ids) == list(live) and (contact_ids == -1).all()
    kind_b, kind_c = by_kind(mesh, "kind")
    assert (kind_b == 0).all() and (kind_c == 1).all()
    disp, disp_c = by_kind(mesh, "displacement")
    np.testing.assert_array_equal(disp[:, :2], model.displacement[ids])    # exact
    assert (disp[:, 2] == 0).all() and (disp_c == 0).all()
    vel, _ = by_kind(mesh, "velocity")
    np.testing.assert_array_equal(vel[:, :2], model.velocity[ids])
    stress, _ = by_kind(mesh, "stress")
    s = model.stress[ids]
    np.testing.assert_array_equal(stress[:, [0, 4, 1, 3]], s[:, [0, 1, 2, 2]])
    fixed, _ = by_kind(mesh, "fixed")
    np.testing.assert_array_equal(fixed, model.fixed[ids].astype(int))
    assert np.all(mesh.points[:, 2] == 0.0)


def test_contact_lines_carry_forces(model, tmp_path):
    mesh = meshio.read(write_vtu(model, tmp_path / "c.vtu"))
    c = model.contacts
    row_b, row = by_kind(mesh, "contact_id")
    assert (row_b == -1).all() and sorted(row) == list(range(len(c)))
    for name, expected in (("fn", c.fn), ("fs", c.fs), ("state", c.state), ("block_a", c.a),
                           ("block_b", c.b)):
        on_blocks, on_contacts = by_kind(mesh, name)
        np.testing.assert_array_equal(on_contacts, expected[row], err_msg=name)
        assert (on_blocks == (-1 if name in ("state", "block_a", "block_b") else 0)).all()
    lines = next(b.data for b in mesh.cells if b.type == "line")
    ends = mesh.points[lines][:, :, :2]                        # (c, 2, 2)
    along = ends[:, 1] - ends[:, 0]
    cross = along[:, 0] * c.normal[row, 1] - along[:, 1] * c.normal[row, 0]
    np.testing.assert_allclose(cross, 0.0, atol=1e-12)         # segments lie along normals


def test_polygons_are_the_block_outlines(model, tmp_path):
    mesh = meshio.read(write_vtu(model, tmp_path / "p.vtu"))
    polys = [(b.data, d) for b, d in zip(mesh.cells, mesh.cell_data["block_id"])
             if b.type == "polygon"]
    sizes = {b.shape[1] for b, _ in polys}
    assert sizes == {4, DISC_SIDES}
    disc = model.n_blocks - 1
    for cells, block_ids in polys:
        for cell, i in zip(cells, block_ids):
            xy = mesh.points[cell, :2]
            if i == disc:
                np.testing.assert_allclose(np.hypot(*(xy - model.position[i]).T), 0.4)
            else:
                np.testing.assert_array_equal(xy, model.vertices(i))


def test_excavation_drops_cells(tmp_path):
    model = jointed_model()
    before = counts(meshio.read(write_vtu(model, tmp_path / "before.vtu")))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # settled blocks straddle by 1e-5 m
        gone = model.excavate(bd.box(1, 1, 3, 3))
    mesh = meshio.read(write_vtu(model, tmp_path / "after.vtu"))
    assert len(gone) == 4
    assert counts(mesh) == (before[0] - 4, len(model.contacts))
    assert counts(mesh)[1] < before[1]
    ids, _ = by_kind(mesh, "block_id")
    assert not set(gone) & set(ids)
    disp, _ = by_kind(mesh, "displacement")
    np.testing.assert_array_equal(disp[:, :2], model.displacement[ids])


def test_single_block_has_no_line_cells(tmp_path):
    model = bd.Model()
    model.add_block([(0, 0), (2, 0), (1, 1)])
    mesh = meshio.read(write_vtu(model, tmp_path / "one.vtu"))
    assert counts(mesh) == (1, 0)
    with pytest.raises(bd.BlockdemError, match="must end in .vtu"):
        write_vtu(model, tmp_path / "one.vtk")


def test_outlines_built_in_bulk(model):
    ids, start, points = block_outlines(model)
    assert len(ids) == 18 and start[-1] == len(points) == 17 * 4 + DISC_SIDES


def test_series_writes_files_and_pvd(model, tmp_path):
    folder = tmp_path / "series"
    series = VTUSeries(folder, name="run")
    m = jointed_model()
    for _ in range(3):
        m.cycle(5)
        series.write(m)
    files = sorted(p.name for p in folder.glob("*.vtu"))
    assert files == ["run_0000.vtu", "run_0001.vtu", "run_0002.vtu"]
    root = ET.parse(folder / "run.pvd").getroot()
    assert root.get("type") == "Collection"
    sets = root.findall("./Collection/DataSet")
    assert [d.get("file") for d in sets] == files
    times = [float(d.get("timestep")) for d in sets]
    assert times == sorted(times) and times[-1] == m.time
    assert counts(meshio.read(folder / files[-1]))[0] == 18

    m.cycle(5)
    write_series(m, folder, name="run")              # continues the series on disk
    assert len(ET.parse(folder / "run.pvd").getroot().findall("./Collection/DataSet")) == 4
    assert (folder / "run_0003.vtu").exists()
    assert not list(folder.glob(".*"))               # no temporary files left behind
    with pytest.warns(RuntimeWarning, match="does not advance"):
        write_series(m, folder, name="run")


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_files_get_the_mode_of_the_umask(model, tmp_path, umask):
    """VTU and PVD files are as readable as any file the user writes: 0666 less the
    umask (the atomic write's temporary file is 0600; they were left so)."""
    old = os.umask(umask)
    try:
        series = VTUSeries(tmp_path, name="run")
        vtu = series.write(model)
        modes = {p.suffix: stat.S_IMODE(p.stat().st_mode) for p in (vtu, series.pvd)}
    finally:
        os.umask(old)
    assert modes == {".vtu": 0o666 & ~umask, ".pvd": 0o666 & ~umask}
