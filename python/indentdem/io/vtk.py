"""Write VTK XML files for ParaView (numpy and the standard library only).

- :func:`write_particles` — a ``.vtp`` PolyData file: one point and one vertex cell per
  particle, with point arrays ``id``, ``radius``, ``velocity``, ``angular_velocity``,
  ``force`` and ``contacts``;
- :func:`plane_disc`, :func:`cylinder_side`, :func:`sphere` — polygon meshes of walls,
  and :func:`write_walls`, a ``.vtp`` file of several walls with a cell array ``wall``
  (the wall's index in the list; the names are listed in an XML comment at the top);
- :func:`write_pvd` — a ``.pvd`` collection that lists such files by simulated time, so
  that ParaView opens the whole run as one time series.

All lengths are in m, velocities in m/s, angular velocities in rad/s, forces in N and
times in s (SI units). Files are ASCII (``format="ascii"``) with floats written as
``repr`` writes them, so the values read back are exactly the ones written; each file is
written atomically (:func:`indentdem.io.atomic.write_text`).

Showing the particles as spheres in ParaView: the file holds points only, which ParaView
draws as dots. Apply the **Glyph** filter with Glyph Type = Sphere, Scale Array =
``radius`` and Scale Factor = 2: the Sphere glyph is a sphere of radius 0.5 (diameter 1,
VTK's ``vtkSphereSource`` default) and the filter multiplies it by the array value times
the Scale Factor, so a factor of 2 gives each glyph the particle's own radius. ParaView
proposes a Scale Factor derived from the data's bounds, so type 2 in yourself. Also set
Glyph Mode = All Points: the default in recent versions (Uniform Spatial Distribution)
glyphs only a sample of the points. Orientation does not matter for spheres.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from xml.sax.saxutils import quoteattr

import numpy as np

from indentdem.errors import ConfigError
from indentdem.io.atomic import write_text

Mesh = tuple[np.ndarray, list[list[int]]]

_HEADER = '<?xml version="1.0"?>\n'
_VTKFILE = '<VTKFile type="{}" version="1.0" byte_order="LittleEndian" header_type="UInt64">\n'


# ---------------------------------------------------------------------------- helpers

def _floats(name: str, value, shape: tuple[int | None, ...]) -> np.ndarray:
    """``value`` as a float64 array of ``shape`` (None: any length), finite."""
    arr = np.asarray(value, dtype=float)
    want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        raise ConfigError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite (VTK's ASCII reader cannot read NaN or inf)")
    return arr


def _ints(name: str, value, n: int, lo: int, hi: int) -> np.ndarray:
    arr = np.asarray(value)
    if arr.shape != (n,):
        raise ConfigError(f"{name} must have shape ({n},), got {arr.shape}")
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        raise ConfigError(f"{name} must be integers, got dtype {arr.dtype}")
    if arr.size and (int(arr.min()) < lo or int(arr.max()) > hi):
        raise ConfigError(f"{name} must lie in [{lo}, {hi}], got [{arr.min()}, {arr.max()}]")
    return arr.astype(np.int64)


def _positive(name: str, value) -> float:
    x = float(value)
    if not (math.isfinite(x) and x > 0.0):
        raise ConfigError(f"{name} must be a finite number > 0, got {value!r}")
    return x


def _count(name: str, value, least: int) -> int:
    if int(value) != value or value < least:
        raise ConfigError(f"{name} must be an integer >= {least}, got {value!r}")
    return int(value)


def _array(name: str, vtype: str, values: np.ndarray, components: int = 1) -> str:
    """One ``<DataArray>``: a tuple per line, floats by ``repr``, integers by ``str``."""
    conv = repr if vtype.startswith("Float") else str
    rows = values.reshape(-1, components).tolist() if values.size else []
    body = "".join("          " + " ".join(map(conv, row)) + "\n" for row in rows)
    comps = f' NumberOfComponents="{components}"' if components != 1 else ""
    return (f'        <DataArray type="{vtype}" Name="{name}"{comps} format="ascii">\n'
            f"{body}        </DataArray>\n")


def _cells(tag: str, polys: Sequence[Sequence[int]]) -> str:
    conn = np.array([i for p in polys for i in p], dtype=np.int64)
    offsets = np.cumsum([len(p) for p in polys], dtype=np.int64)
    return (f"      <{tag}>\n" + _array("connectivity", "Int64", conn) + _array("offsets", "Int64", offsets)
            + f"      </{tag}>\n")


def _points(points: np.ndarray) -> str:
    return "      <Points>\n" + _array("Points", "Float64", points, 3) + "      </Points>\n"


def _unit(name: str, v) -> np.ndarray:
    v = _floats(name, v, (3,))
    norm = float(np.linalg.norm(v))
    if norm == 0.0:
        raise ConfigError(f"{name} must be a non-zero vector, got {v.tolist()}")
    return v / norm


# -------------------------------------------------------------------------- particles

def _radii(radii, n: int) -> np.ndarray:
    r = _floats("radii", radii, (n,))
    if r.size and r.min() <= 0.0:
        raise ConfigError(f"radii must be > 0, got {r.min()!r} for particle index {int(r.argmin())}")
    return r


def write_particles(path: str | os.PathLike, *, positions, ids, radii, velocities, angular_velocities,
                    forces, contacts) -> None:
    """Write N particles to the ``.vtp`` PolyData file ``path``.

    Args:
        positions: (N, 3) centres [m].
        ids: (N,) integer particle ids (written as Int64 ``id``).
        radii: (N,) radii [m] (Float64 ``radius``, the active scalars).
        velocities: (N, 3) [m/s] (``velocity``).
        angular_velocities: (N, 3) [rad/s] (``angular_velocity``).
        forces: (N, 3) total force on each particle [N] (``force``).
        contacts: (N,) number of contacts of each particle (Int32 ``contacts``).

    Raises:
        ConfigError: an array has the wrong shape (the message names it and the expected
            shape), holds NaN/inf, or is not integer where integers are needed.
    """
    pos = _floats("positions", positions, (None, 3))
    n = pos.shape[0]
    arrays = [
        _array("id", "Int64", _ints("ids", ids, n, -2**63, 2**63 - 1)),
        _array("radius", "Float64", _radii(radii, n)),
        _array("velocity", "Float64", _floats("velocities", velocities, (n, 3)), 3),
        _array("angular_velocity", "Float64", _floats("angular_velocities", angular_velocities, (n, 3)), 3),
        _array("force", "Float64", _floats("forces", forces, (n, 3)), 3),
        _array("contacts", "Int32", _ints("contacts", contacts, n, 0, 2**31 - 1)),
    ]
    text = (_HEADER + _VTKFILE.format("PolyData") + "  <PolyData>\n"
            + f'    <Piece NumberOfPoints="{n}" NumberOfVerts="{n}" NumberOfLines="0" NumberOfStrips="0"'
            + ' NumberOfPolys="0">\n'
            + '      <PointData Scalars="radius">\n' + "".join(arrays) + "      </PointData>\n"
            + _points(pos) + _cells("Verts", [[i] for i in range(n)])
            + "    </Piece>\n  </PolyData>\n</VTKFile>\n")
    write_text(path, text)


# ------------------------------------------------------------------------ wall meshes

def plane_disc(center, normal, radius: float, segments: int = 64) -> Mesh:
    """A flat disc of ``radius`` [m] about ``center`` [m], perpendicular to ``normal``.

    Returns ``segments`` triangles fanned from the centre (point 0) to a regular polygon
    inscribed in the circle, ordered counter-clockwise seen from the side ``normal``
    points to.
    """
    c = _floats("center", center, (3,))
    n = _unit("normal", normal)
    r = _positive("radius", radius)
    s = _count("segments", segments, 3)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = helper - helper.dot(n) * n
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    phi = 2.0 * np.pi * np.arange(s) / s
    ring = c + r * (np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v)
    points = np.vstack([c, ring])
    polys = [[0, 1 + i, 1 + (i + 1) % s] for i in range(s)]
    return points, polys


def cylinder_side(center, radius: float, height: float, segments: int = 64) -> Mesh:
    """The side of a cylinder with a vertical (z) axis through ``center`` [m], the centre
    of its base, of ``radius`` [m], from ``center[2]`` to ``center[2] + height`` [m].

    Returns ``segments`` quads; points 0..segments-1 are the bottom ring, the next
    ``segments`` the top ring; the quads' normals point away from the axis.
    """
    c = _floats("center", center, (3,))
    r = _positive("radius", radius)
    h = _positive("height", height)
    s = _count("segments", segments, 3)
    phi = 2.0 * np.pi * np.arange(s) / s
    ring = np.column_stack([c[0] + r * np.cos(phi), c[1] + r * np.sin(phi), np.full(s, c[2])])
    top = ring + np.array([0.0, 0.0, h])
    polys = [[i, (i + 1) % s, s + (i + 1) % s, s + i] for i in range(s)]
    return np.vstack([ring, top]), polys


def sphere(center, radius: float, n_lat: int = 24, n_lon: int = 48) -> Mesh:
    """A sphere of ``radius`` [m] about ``center`` [m] on a latitude/longitude grid.

    ``n_lat`` bands from pole to pole and ``n_lon`` meridians: one point at each pole,
    ``n_lat - 1`` rings of ``n_lon`` points; triangles around the poles, quads elsewhere
    (no degenerate polygons), normals pointing outwards.
    """
    c = _floats("center", center, (3,))
    r = _positive("radius", radius)
    n_lat = _count("n_lat", n_lat, 2)
    n_lon = _count("n_lon", n_lon, 3)
    theta = np.pi * np.arange(1, n_lat) / n_lat
    phi = 2.0 * np.pi * np.arange(n_lon) / n_lon
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    rings = np.stack([st * np.cos(phi), st * np.sin(phi), np.broadcast_to(ct, (n_lat - 1, n_lon))], axis=-1)
    points = c + r * np.vstack([[0.0, 0.0, 1.0], rings.reshape(-1, 3), [0.0, 0.0, -1.0]])
    south = len(points) - 1

    def at(k: int, j: int) -> int:  # point j of ring k (0 = nearest the north pole)
        return 1 + k * n_lon + j % n_lon

    polys = [[0, at(0, j), at(0, j + 1)] for j in range(n_lon)]
    for k in range(n_lat - 2):
        polys += [[at(k, j), at(k + 1, j), at(k + 1, j + 1), at(k, j + 1)] for j in range(n_lon)]
    polys += [[at(n_lat - 2, j), south, at(n_lat - 2, j + 1)] for j in range(n_lon)]
    return points, polys


# ------------------------------------------------------------------------------ walls

def write_walls(path: str | os.PathLike, walls: Sequence[tuple[str, np.ndarray, Sequence[Sequence[int]]]]) -> None:
    """Write walls, each ``(name, points (P, 3) [m], polygons)``, to one ``.vtp`` file.

    Each polygon is a list of >= 3 indices into its own wall's points. The cell array
    ``wall`` (Int32) holds the index of the polygon's wall in ``walls``; the names are
    listed in that order in an XML comment ``<!-- walls: name0, name1, ... -->``.

    Raises:
        ConfigError: a name is empty or holds ``,`` or ``--``, points are not (P, 3) and
            finite, or a polygon has fewer than 3 indices or one out of range.
    """
    all_points, all_polys, wall_of = [], [], []
    names, base = [], 0
    for w, (name, pts, polys) in enumerate(walls):
        name = str(name)
        if not name.strip() or "," in name or "--" in name or name.endswith("-") or not name.isprintable():
            raise ConfigError(f"wall {w} name {name!r} must be non-empty, printable, without ',' or '--'")
        pts = _floats(f"walls[{w}] ({name}) points", pts, (None, 3))
        for k, poly in enumerate(polys):
            idx = [int(i) for i in poly]
            if len(idx) < 3 or min(idx) < 0 or max(idx) >= len(pts):
                raise ConfigError(f"walls[{w}] ({name}) polygon {k} = {idx}: needs >= 3 indices in "
                                  f"[0, {len(pts) - 1}]")
            all_polys.append([base + i for i in idx])
            wall_of.append(w)
        names.append(name.strip())
        all_points.append(pts)
        base += len(pts)
    points = np.vstack(all_points) if all_points else np.zeros((0, 3))
    text = (_HEADER + f"<!-- walls: {', '.join(names)} -->\n" + _VTKFILE.format("PolyData") + "  <PolyData>\n"
            + f'    <Piece NumberOfPoints="{len(points)}" NumberOfVerts="0" NumberOfLines="0" NumberOfStrips="0"'
            + f' NumberOfPolys="{len(all_polys)}">\n'
            + '      <CellData Scalars="wall">\n' + _array("wall", "Int32", np.array(wall_of, dtype=np.int64))
            + "      </CellData>\n"
            + _points(points) + _cells("Polys", all_polys)
            + "    </Piece>\n  </PolyData>\n</VTKFile>\n")
    write_text(path, text)


# ------------------------------------------------------------------------- collection

def write_pvd(path: str | os.PathLike, entries: Sequence[tuple[float, int, str]]) -> None:
    """Write a ``.pvd`` collection of ``(t, part, file)`` entries, sorted by (t, part).

    ``t`` is the simulated time [s]; ``part`` 0 for particles, 1 for walls; ``file`` the
    data file's path relative to the ``.pvd`` file's folder (written with ``/``).
    """
    rows = []
    for t, part, file in sorted(((float(t), int(p), f) for t, p, f in entries), key=lambda e: e[:2]):
        if not math.isfinite(t):
            raise ConfigError(f"pvd entry time must be finite, got {t!r} for {file!r}")
        rel = os.fspath(file).replace(os.sep, "/")
        rows.append(f'    <DataSet timestep="{t!r}" group="" part="{part}" file={quoteattr(rel)}/>\n')
    text = (_HEADER + '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
            + "  <Collection>\n" + "".join(rows) + "  </Collection>\n</VTKFile>\n")
    write_text(path, text)


__all__ = ["cylinder_side", "plane_disc", "sphere", "write_particles", "write_pvd", "write_walls"]
