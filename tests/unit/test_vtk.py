"""VTK XML output for ParaView (``indentdem.io.vtk``): particle files read back exactly,
bad arrays raise :class:`~indentdem.errors.ConfigError` naming the array, wall meshes lie
on their analytic surfaces and cover them, and walls and ``.pvd`` collections are
well-formed (SI units throughout)."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from indentdem.errors import ConfigError
from indentdem.io import vtk as vtkio

N = 7


def _particles(n: int = N) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(42)
    return dict(
        positions=rng.uniform(-1e-2, 1e-2, (n, 3)),
        ids=np.arange(10, 10 + n, dtype=np.int64) * 3,
        radii=rng.uniform(0.4e-3, 0.6e-3, n),
        velocities=rng.normal(0.0, 1e-3, (n, 3)),
        angular_velocities=rng.normal(0.0, 10.0, (n, 3)),
        forces=rng.normal(0.0, 1e-4, (n, 3)) * np.array([1.0, 1e-17, 1e17]),
        contacts=rng.integers(0, 12, n),
    )


def _values(array: ET.Element) -> list[str]:
    return (array.text or "").split()


def _arrays(parent: ET.Element) -> dict[str, ET.Element]:
    return {a.get("Name"): a for a in parent.findall("DataArray")}


def _newell(points: np.ndarray, poly: list[int]) -> np.ndarray:
    """Twice the polygon's vector area (its normal times twice its area)."""
    p = points[poly]
    return np.cross(p, np.roll(p, -1, axis=0)).sum(axis=0)


def _area(points: np.ndarray, polys: list[list[int]]) -> float:
    return sum(0.5 * float(np.linalg.norm(_newell(points, p))) for p in polys)


def _check_indices(points: np.ndarray, polys: list[list[int]]) -> None:
    assert polys
    for p in polys:
        assert len(p) >= 3 and len(set(p)) == len(p)
        assert all(0 <= i < len(points) for i in p)
    assert len({tuple(sorted(p)) for p in polys}) == len(polys)  # no duplicate polygons


def test_particles_read_back_exactly(tmp_path):
    data = _particles()
    path = tmp_path / "particles.vtp"
    vtkio.write_particles(path, **data)
    root = ET.parse(path).getroot()
    assert root.get("type") == "PolyData"
    piece = root.find("PolyData/Piece")
    assert piece.get("NumberOfPoints") == str(N) and piece.get("NumberOfVerts") == str(N)
    assert piece.get("NumberOfPolys") == "0"

    pts = piece.find("Points/DataArray")
    assert pts.get("type") == "Float64" and pts.get("NumberOfComponents") == "3"
    assert np.array_equal(np.array(_values(pts), dtype=float).reshape(N, 3), data["positions"])

    verts = _arrays(piece.find("Verts"))
    assert [int(v) for v in _values(verts["connectivity"])] == list(range(N))
    assert [int(v) for v in _values(verts["offsets"])] == list(range(1, N + 1))

    point_data = piece.find("PointData")
    assert point_data.get("Scalars") == "radius"
    arrays = _arrays(point_data)
    expected = {  # name: (input, VTK type, components)
        "id": ("ids", "Int64", 1), "radius": ("radii", "Float64", 1),
        "velocity": ("velocities", "Float64", 3), "angular_velocity": ("angular_velocities", "Float64", 3),
        "force": ("forces", "Float64", 3), "contacts": ("contacts", "Int32", 1),
    }
    assert set(arrays) == set(expected)
    for name, (key, vtype, comps) in expected.items():
        a = arrays[name]
        assert a.get("type") == vtype and a.get("format") == "ascii"
        assert int(a.get("NumberOfComponents", "1")) == comps
        raw = _values(a)
        assert len(raw) == N * comps
        got = np.array(raw, dtype=float if vtype == "Float64" else np.int64).reshape(data[key].shape)
        assert np.array_equal(got, data[key]), name  # exact: repr round-trips floats


def test_particles_empty(tmp_path):
    vtkio.write_particles(tmp_path / "none.vtp", **_particles(0))
    piece = ET.parse(tmp_path / "none.vtp").getroot().find("PolyData/Piece")
    assert piece.get("NumberOfPoints") == "0"


@pytest.mark.parametrize(
    "key, bad, words",
    [
        ("positions", np.zeros((N, 2)), ["positions", "(N, 3)"]),
        ("ids", np.arange(N + 1), ["ids", f"({N},)"]),
        ("radii", np.ones((N, 1)), ["radii", f"({N},)"]),
        ("velocities", np.zeros((N - 1, 3)), ["velocities", f"({N}, 3)"]),
        ("angular_velocities", np.zeros(N), ["angular_velocities", f"({N}, 3)"]),
        ("forces", np.zeros((N, 4)), ["forces", f"({N}, 3)"]),
        ("contacts", np.zeros(N + 2, dtype=int), ["contacts", f"({N},)"]),
        ("ids", np.arange(N) + 0.5, ["ids", "integers"]),
        ("contacts", -np.ones(N, dtype=int), ["contacts"]),
        ("radii", np.zeros(N), ["radii", "> 0"]),
        ("forces", np.full((N, 3), np.nan), ["forces", "finite"]),
    ],
)
def test_particles_bad_array_raises(tmp_path, key, bad, words):
    data = _particles()
    data[key] = bad
    with pytest.raises(ConfigError) as exc:
        vtkio.write_particles(tmp_path / "bad.vtp", **data)
    for w in words:
        assert w in str(exc.value)
    assert not (tmp_path / "bad.vtp").exists()


@pytest.mark.parametrize("normal", [(0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.3, -2.0, 0.7)])
def test_plane_disc(normal):
    c, r = np.array([1e-3, -2e-3, 5e-3]), 7.5e-3
    points, polys = vtkio.plane_disc(c, normal, r)
    n = np.asarray(normal) / np.linalg.norm(normal)
    _check_indices(points, polys)
    assert np.all(np.abs((points - c) @ n) <= 1e-12 * r)
    assert np.all(np.linalg.norm(points - c, axis=1) <= r * (1 + 1e-12))
    assert _area(points, polys) == pytest.approx(math.pi * r**2, rel=0.01)
    for p in polys:  # counter-clockwise seen from the normal's side
        assert _newell(points, p) @ n > 0


def test_cylinder_side():
    c, r, h = np.array([0.5e-3, 0.0, -1e-3]), 5e-3, 12e-3
    points, polys = vtkio.cylinder_side(c, r, h)
    _check_indices(points, polys)
    assert len(polys) == 64 and all(len(p) == 4 for p in polys)
    dist = np.linalg.norm(points[:, :2] - c[:2], axis=1)
    assert np.all(np.abs(dist - r) <= 1e-12 * r)
    assert np.all((points[:, 2] >= c[2]) & (points[:, 2] <= c[2] + h))
    assert set(points[:, 2]) == {c[2], c[2] + h}
    assert _area(points, polys) == pytest.approx(2 * math.pi * r * h, rel=0.01)
    for p in polys:  # normals point away from the axis
        centroid = points[p].mean(axis=0)
        assert _newell(points, p)[:2] @ (centroid[:2] - c[:2]) > 0


def test_sphere():
    c, r = np.array([2e-3, 3e-3, -4e-3]), 2.5e-3
    points, polys = vtkio.sphere(c, r)
    _check_indices(points, polys)
    assert len(points) == 2 + 23 * 48
    assert sum(len(p) == 3 for p in polys) == 2 * 48 and sum(len(p) == 4 for p in polys) == 22 * 48
    assert np.all(np.abs(np.linalg.norm(points - c, axis=1) - r) <= 1e-12 * r)
    assert _area(points, polys) == pytest.approx(4 * math.pi * r**2, rel=0.01)
    for p in polys:  # outward and non-degenerate
        assert _newell(points, p) @ (points[p].mean(axis=0) - c) > 0
    used = {i for p in polys for i in p}
    assert used == set(range(len(points)))


@pytest.mark.parametrize(
    "call, word",
    [
        (lambda: vtkio.plane_disc([0, 0, 0], [0, 0, 0], 1.0), "normal"),
        (lambda: vtkio.plane_disc([0, 0], [0, 0, 1], 1.0), "center"),
        (lambda: vtkio.cylinder_side([0, 0, 0], -1.0, 1.0), "radius"),
        (lambda: vtkio.cylinder_side([0, 0, 0], 1.0, 0.0), "height"),
        (lambda: vtkio.sphere([0, 0, 0], 1.0, n_lat=1), "n_lat"),
    ],
)
def test_mesh_bad_input_raises(call, word):
    with pytest.raises(ConfigError, match=word):
        call()


def test_walls(tmp_path):
    walls = [
        ("base", *vtkio.plane_disc([0, 0, 0], [0, 0, 1], 5e-3)),
        ("die", *vtkio.cylinder_side([0, 0, 0], 5e-3, 10e-3, segments=32)),
        ("indenter", *vtkio.sphere([0, 0, 12e-3], 1e-3, n_lat=8, n_lon=12)),
    ]
    path = tmp_path / "walls.vtp"
    vtkio.write_walls(path, walls)
    assert "<!-- walls: base, die, indenter -->" in path.read_text()
    piece = ET.parse(path).getroot().find("PolyData/Piece")
    n_polys = sum(len(w[2]) for w in walls)
    n_points = sum(len(w[1]) for w in walls)
    assert piece.get("NumberOfPolys") == str(n_polys) and piece.get("NumberOfPoints") == str(n_points)
    pts = np.array(_values(piece.find("Points/DataArray")), dtype=float).reshape(-1, 3)
    assert np.array_equal(pts, np.vstack([w[1] for w in walls]))

    cells = _arrays(piece.find("Polys"))
    conn = np.array(_values(cells["connectivity"]), dtype=int)
    offsets = np.array(_values(cells["offsets"]), dtype=int)
    assert len(offsets) == n_polys and offsets[-1] == len(conn)
    assert np.all(np.diff(offsets) >= 3) and offsets[0] >= 3
    assert conn.min() == 0 and conn.max() == n_points - 1
    # the second wall's first polygon, shifted by the first wall's point count
    assert conn[offsets[len(walls[0][2]) - 1]:offsets[len(walls[0][2])]].tolist() == [
        i + len(walls[0][1]) for i in walls[1][2][0]]

    wall = _arrays(piece.find("CellData"))["wall"]
    assert wall.get("type") == "Int32"
    assert [int(v) for v in _values(wall)] == [k for k, w in enumerate(walls) for _ in w[2]]


def test_walls_bad_input_raises(tmp_path):
    pts, polys = vtkio.plane_disc([0, 0, 0], [0, 0, 1], 1.0, segments=4)
    with pytest.raises(ConfigError, match="polygon 1"):
        vtkio.write_walls(tmp_path / "w.vtp", [("base", pts, [polys[0], [0, 1, len(pts)]])])
    with pytest.raises(ConfigError, match="name"):
        vtkio.write_walls(tmp_path / "w.vtp", [("a--b", pts, polys)])
    with pytest.raises(ConfigError, match="points"):
        vtkio.write_walls(tmp_path / "w.vtp", [("base", pts[:, :2], polys)])


def test_pvd(tmp_path):
    entries = [(2e-3, 1, "walls/w_2.vtp"), (1e-3, 0, "particles/p_1.vtp"), (2e-3, 0, "particles/p_2.vtp"),
               (1e-3, 1, "walls/w_1.vtp"), (0.0, 0, "particles/p_0 & <x>.vtp")]
    path = tmp_path / "run.pvd"
    vtkio.write_pvd(path, entries)
    root = ET.parse(path).getroot()
    assert root.get("type") == "Collection"
    sets = root.findall("Collection/DataSet")
    want = sorted(entries, key=lambda e: (e[0], e[1]))
    assert [(float(d.get("timestep")), int(d.get("part")), d.get("file")) for d in sets] == want
    assert all(d.get("group") == "" for d in sets)


def test_read_back_with_vtk(tmp_path):
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    data = _particles()
    vtkio.write_particles(tmp_path / "p.vtp", **data)
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(str(tmp_path / "p.vtp"))
    reader.Update()
    poly = reader.GetOutput()
    assert poly.GetNumberOfPoints() == N and poly.GetNumberOfVerts() == N
    assert np.array_equal(vtk_to_numpy(poly.GetPoints().GetData()), data["positions"])
    pd = poly.GetPointData()
    assert pd.GetScalars().GetName() == "radius"
    for name, key in [("id", "ids"), ("radius", "radii"), ("velocity", "velocities"),
                      ("angular_velocity", "angular_velocities"), ("force", "forces"), ("contacts", "contacts")]:
        assert np.array_equal(vtk_to_numpy(pd.GetArray(name)), data[key]), name

    walls = [("base", *vtkio.plane_disc([0, 0, 0], [0, 0, 1], 1e-3)),
             ("ball", *vtkio.sphere([0, 0, 2e-3], 1e-3, n_lat=6, n_lon=8))]
    vtkio.write_walls(tmp_path / "w.vtp", walls)
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(str(tmp_path / "w.vtp"))
    reader.Update()
    out = reader.GetOutput()
    assert out.GetNumberOfPolys() == len(walls[0][2]) + len(walls[1][2])
    assert vtk_to_numpy(out.GetCellData().GetArray("wall")).tolist() == [0] * 64 + [1] * len(walls[1][2])
