r"""Triangle meshes for the rasterizer: UV spheres, icospheres, OBJ / PLY files, vertex normals.

A :class:`Mesh` holds float64 vertices (V, 3), int64 faces (F, 3) wound counter-clockwise seen
from outside (the OBJ / PLY convention: the geometric normal (b - a) x (c - a) points out),
unit vertex normals (V, 3) and optional texture coordinates (V, 2).

* :func:`uv_sphere` — ``segments`` around the pole axis (+y, the usual camera up) and
  ``rings = max(2, segments // 2)`` from pole to pole: ``2 segments (rings - 1)`` triangles
  (the pole bands are triangle fans). The seam and the poles duplicate vertices (distinct
  texture coordinates) at bit-identical positions, so shared edges are shared exactly.
  Vertex normals are the exact sphere normals.
* :func:`icosphere` — the icosahedron subdivided ``subdivisions`` times, each new vertex
  pushed onto the sphere: ``20 · 4**subdivisions`` triangles.
* :func:`read_mesh` — a Wavefront OBJ or PLY file (ASCII or binary), read by our own checked
  parsers, triangulated; its vertex normals if the file has them, else :func:`vertex_normals`.
* :func:`vertex_normals` — area-weighted average of the face normals around each vertex
  (Gouraud 1971 averages the adjacent face normals; weighting by area is the common choice,
  Max 1999 compares the weightings).

References
----------
Gouraud, H. (1971). Continuous Shading of Curved Surfaces. IEEE Trans. Computers C-20(6),
623-629.
Max, N. (1999). Weights for Computing Vertex Normals from Facet Normals. Journal of Graphics
Tools 4(2), 1-6.

Examples
--------
>>> m = uv_sphere(8)
>>> m.faces.shape, bool(np.allclose(np.linalg.norm(m.vertices, axis=1), 1))
((48, 3), True)
>>> icosphere(1).faces.shape
(80, 3)
"""

import os
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, ParameterError
from ..files import reading

__all__ = ["Mesh", "uv_sphere", "icosphere", "read_mesh", "vertex_normals", "face_normals",
           "uv_sphere_segments", "scene_meshes"]


@dataclass(frozen=True, eq=False)
class Mesh:
    """A triangle mesh.

    Attributes
    ----------
    vertices : numpy.ndarray, (V, 3) float64
    faces : numpy.ndarray, (F, 3) int64
        Vertex indices, counter-clockwise seen from outside.
    normals : numpy.ndarray, (V, 3) float64
        Unit vertex normals.
    uv : numpy.ndarray of shape (V, 2) or None
        Texture coordinates in [0, 1] (u to the right, v down the image).
    name : str
        Where it came from (for messages).
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    uv: np.ndarray | None = None
    name: str = "mesh"

    def placed(self, center, scale):
        """The mesh scaled by ``scale`` > 0 about the origin, then moved to ``center``."""
        v = self.vertices * float(scale) + np.asarray(center, dtype=np.float64)
        return Mesh(v, self.faces, self.normals, self.uv, self.name)


def face_normals(vertices, faces):
    """Unnormalized face normals (b - a) x (c - a), (F, 3): twice the area times the unit normal.

    Examples
    --------
    >>> face_normals(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]), np.array([[0, 1, 2]])).tolist()
    [[0.0, 0.0, 1.0]]
    """
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    return np.cross(b - a, c - a)


def vertex_normals(vertices, faces):
    """Area-weighted vertex normals (Max 1999), unit length; (V, 3).

    A vertex no face uses, or whose faces' normals cancel, gets (0, 0, 1).

    Examples
    --------
    >>> m = icosphere(2)
    >>> n = vertex_normals(m.vertices, m.faces)
    >>> bool(np.all(np.sum(n * m.vertices, axis=1) > 0.99))
    True
    """
    fn = face_normals(vertices, faces)
    n = np.zeros_like(vertices, dtype=np.float64)
    for k in range(3):
        np.add.at(n, faces[:, k], fn)
    length = np.linalg.norm(n, axis=1)
    bad = ~(length > 0)
    n[bad] = (0.0, 0.0, 1.0)
    length[bad] = 1.0
    return n / length[:, None]


def uv_sphere_segments(triangles):
    """The ``segments`` of the UV sphere with about ``triangles`` triangles (even, >= 4)."""
    s = int(round((1 + np.sqrt(1 + triangles)) / 2)) * 2      # 2 s (s/2 - 1) = s² - 2 s
    return max(4, s)


def uv_sphere(segments, center=(0.0, 0.0, 0.0), radius=1.0):
    """A UV sphere about +y (see the module docstring).

    Parameters
    ----------
    segments : int
        Vertices around each ring, >= 3; ``rings = max(2, segments // 2)``.
    center : array_like (3,), optional
    radius : float, optional

    Returns
    -------
    Mesh
        ``2 segments (rings - 1)`` triangles, exact sphere normals, uv = (j / segments,
        i / rings) for ring i (0 at +y) and segment j.

    Examples
    --------
    >>> m = uv_sphere(4)
    >>> len(m.faces), m.vertices[0].tolist(), m.vertices[-1].tolist()
    (8, [0.0, 1.0, 0.0], [0.0, -1.0, 0.0])
    """
    segments = int(segments)
    if segments < 3:
        raise ParameterError(f"uv-sphere segments={segments} must be at least 3")
    rings = max(2, segments // 2)
    theta = np.pi * np.arange(rings + 1) / rings
    phi = 2 * np.pi * (np.arange(segments + 1) % segments) / segments   # seam: bit-identical
    st, ct = np.sin(theta), np.cos(theta)
    st[0] = st[-1] = 0.0
    ct[0], ct[-1] = 1.0, -1.0
    n = np.stack([st[:, None] * np.sin(phi)[None, :],
                  np.broadcast_to(ct[:, None], (rings + 1, segments + 1)),
                  st[:, None] * np.cos(phi)[None, :]], axis=-1).reshape(-1, 3)
    uv = np.stack(np.meshgrid(np.arange(segments + 1) / segments, np.arange(rings + 1) / rings),
                  axis=-1).reshape(-1, 2)
    i, j = np.meshgrid(np.arange(rings), np.arange(segments), indexing="ij")
    a = i * (segments + 1) + j
    b, c, d = a + segments + 1, a + segments + 2, a + 1
    lower = np.stack([a, b, c], axis=-1)[:-1].reshape(-1, 3)     # no band at the south pole
    upper = np.stack([a, c, d], axis=-1)[1:].reshape(-1, 3)      # no band at the north pole
    faces = np.concatenate([lower, upper]).astype(np.int64)
    faces = _outward(n, faces)
    return Mesh(n * float(radius) + np.asarray(center, dtype=np.float64), faces, n, uv,
                f"uv-sphere {segments}")


def _outward(v, faces):
    """Faces wound so that (b - a) x (c - a) points away from the origin (a sphere's centre)."""
    fn = face_normals(v, faces)
    flip = np.sum(fn * (v[faces[:, 0]] + v[faces[:, 1]] + v[faces[:, 2]]), axis=1) < 0
    faces = faces.copy()
    faces[flip] = faces[flip][:, ::-1]
    return faces


_ICO_T = (1 + 5 ** 0.5) / 2
_ICO_V = [(-1, _ICO_T, 0), (1, _ICO_T, 0), (-1, -_ICO_T, 0), (1, -_ICO_T, 0),
          (0, -1, _ICO_T), (0, 1, _ICO_T), (0, -1, -_ICO_T), (0, 1, -_ICO_T),
          (_ICO_T, 0, -1), (_ICO_T, 0, 1), (-_ICO_T, 0, -1), (-_ICO_T, 0, 1)]
_ICO_F = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
          (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
          (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]


def icosphere(subdivisions, center=(0.0, 0.0, 0.0), radius=1.0):
    """The icosahedron subdivided ``subdivisions`` times (each triangle into 4), on the sphere.

    Examples
    --------
    >>> m = icosphere(0)
    >>> m.vertices.shape, m.faces.shape
    ((12, 3), (20, 3))
    """
    s = int(subdivisions)
    if not 0 <= s <= 10:
        raise ParameterError(f"icosphere subdivisions={s} must be in [0, 10]")
    v = np.array(_ICO_V, dtype=np.float64)
    v /= np.linalg.norm(v, axis=1)[:, None]
    f = np.array(_ICO_F, dtype=np.int64)
    for _ in range(s):
        edges = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        key = np.sort(edges, axis=1)
        uniq, inv = np.unique(key, axis=0, return_inverse=True)
        mid = v[uniq[:, 0]] + v[uniq[:, 1]]
        mid /= np.linalg.norm(mid, axis=1)[:, None]
        m = inv.reshape(3, -1) + len(v)                    # midpoints of edges 01, 12, 20
        v = np.concatenate([v, mid])
        a, b, c = f[:, 0], f[:, 1], f[:, 2]
        f = np.concatenate([np.stack([a, m[0], m[2]], 1), np.stack([b, m[1], m[0]], 1),
                            np.stack([c, m[2], m[1]], 1), np.stack([m[0], m[1], m[2]], 1)])
    f = _outward(v, f)
    return Mesh(v * float(radius) + np.asarray(center, dtype=np.float64), f, v.copy(), None,
                f"icosphere {s}")


#: limits of a mesh file, checked before anything is allocated for it: vertices, triangles
#: (after polygons are cut into fans), corners of one polygon, and the largest |coordinate|
#: (a vertex beyond it would overflow the squares of the rasterizer's geometry)
MAX_MESH_VERTICES = 1 << 24
MAX_MESH_TRIANGLES = 1 << 24
MAX_POLYGON = 1024
MAX_COORDINATE = 1e12
MESH_SUFFIXES = (".obj", ".ply")


def read_mesh(path):
    """Read a triangle mesh from a Wavefront OBJ or a PLY (ASCII or binary) file.

    The parsers are our own and check what they read before they allocate for it (the counts
    a header claims against the file's size and :data:`MAX_MESH_VERTICES`,
    :data:`MAX_MESH_TRIANGLES`), so a malformed file is an error, never a crash of a
    third-party reader. Polygons are cut into triangle fans; lines and points are dropped.
    Vertex normals come from the file (OBJ ``vn``, PLY ``nx ny nz``) when every vertex has a
    finite, non-zero one, else :func:`vertex_normals`; texture coordinates (OBJ ``vt``, PLY
    ``u v``, ``s t`` or ``texture_u texture_v``) when every vertex has them, with v turned to
    point down the image. An OBJ vertex used with several ``vt``/``vn`` becomes one vertex
    per combination (its computed normal is still the average over all its faces).

    Raises
    ------
    InputError
        The file is missing, unreadable, empty or malformed, too large, has no triangles, a
        face index out of range, or a NaN, infinite or huge vertex coordinate (naming the
        file, and the line or element where it can).
    """
    path = os.fspath(path)
    what = f"mesh file {path}"
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in MESH_SUFFIXES:
        raise InputError(f"{what}: unknown mesh type {suffix or '(none)'!r}; give an .obj or "
                         f".ply file")
    with reading(what, ".obj or .ply"):
        size = os.path.getsize(path)
        if size == 0:
            raise InputError(f"{what} is empty; give an .obj or .ply file with triangles")
        with open(path, "rb") as fh:
            if suffix == ".obj":
                parsed = _read_obj(fh, what)
            else:
                parsed = _read_ply(fh, what, size)
    return _mesh_of(*parsed, what, os.path.basename(path))


def _mesh_of(vertices, triangles, normals, uv, what, name):
    """The :class:`Mesh` of parsed arrays, checked: finite bounded vertices, indices in range,
    at least one triangle; file normals used only where every one is finite and non-zero."""
    if len(vertices) == 0:
        raise InputError(f"{what} has no vertices; give an .obj or .ply file with triangles")
    if len(triangles) == 0:
        raise InputError(f"{what} has no triangles (no polygon faces)")
    _check_vertices(vertices, what)
    if normals is not None:
        length = np.linalg.norm(np.clip(normals, -1e150, 1e150), axis=1)
        if np.all(np.isfinite(normals)) and np.all(length > 0):
            normals = normals / length[:, None]
        else:
            normals = None
    if normals is None:
        normals = vertex_normals(vertices, triangles)
    if uv is not None:
        if np.all(np.isfinite(uv)):
            uv = np.array(uv[:, :2], dtype=np.float64)
            uv[:, 1] = 1 - uv[:, 1]              # files put v = 0 at the bottom of the image
        else:
            uv = None
    return Mesh(np.ascontiguousarray(vertices, dtype=np.float64),
                np.ascontiguousarray(triangles, dtype=np.int64), normals, uv, name)


def _check_vertices(vertices, what, first=0):
    """An InputError naming the first vertex (numbered from ``first``) with a NaN, infinite
    or huge coordinate, before any geometry is computed from them."""
    bad = ~np.isfinite(vertices).all(axis=1)
    if bad.any():
        raise InputError(f"{what}: vertex {int(np.flatnonzero(bad)[0]) + first} has a NaN or "
                         f"infinite coordinate ({int(bad.sum())} such); vertices must be finite")
    big = np.abs(vertices).max(axis=1, initial=0) > MAX_COORDINATE
    if big.any():
        i = int(np.flatnonzero(big)[0])
        raise InputError(f"{what}: vertex {i + first} has the coordinate "
                         f"{float(np.abs(vertices[i]).max()):g}; coordinates are at most "
                         f"{MAX_COORDINATE:g} in magnitude ({int(big.sum())} such)")


def _fans(corners, offsets, n_vertices, what, where):
    """Triangle fans (T, 3) of polygons given by their corner indices (flat) and the offsets
    of each polygon in it (P + 1); polygons of fewer than 3 corners are dropped. An index
    outside [0, n_vertices) is an error naming ``where`` (e.g. "face")."""
    corners = np.asarray(corners, dtype=np.int64)
    offsets = np.asarray(offsets, dtype=np.int64)
    out = (corners < 0) | (corners >= n_vertices)
    if out.any():
        k = int(np.flatnonzero(out)[0])
        face = int(np.searchsorted(offsets, k, side="right")) - 1
        raise InputError(f"{what}: {where} {face} refers to vertex {int(corners[k])}, but "
                         f"the file has {n_vertices} vertices (0 to {n_vertices - 1})")
    sizes = np.diff(offsets)
    count = int(np.maximum(sizes - 2, 0).sum())
    if count > MAX_MESH_TRIANGLES:
        raise InputError(f"{what} has {count} triangles; at most {MAX_MESH_TRIANGLES} are read")
    keep = sizes >= 3
    first = np.repeat(offsets[:-1][keep], sizes[keep] - 2)
    # within each polygon the fan's k-th triangle is (corner 0, corner k + 1, corner k + 2)
    k = np.arange(count) - np.repeat(np.cumsum(sizes[keep] - 2) - (sizes[keep] - 2),
                                     sizes[keep] - 2)
    return np.stack([corners[first], corners[first + k + 1], corners[first + k + 2]], axis=1)


# -- Wavefront OBJ ------------------------------------------------------------------------------

def _obj_numbers(parts, line_no, what, kind, need):
    try:
        values = [float(x) for x in parts[:need]]
    except ValueError:
        raise InputError(f"{what}: line {line_no}: {kind} {' '.join(parts)[:60]!r} is not "
                         f"numbers") from None
    if len(values) < need:
        raise InputError(f"{what}: line {line_no}: {kind} has {len(values)} numbers; it needs "
                         f"{need}")
    return values


def _read_obj(fh, what):
    """(vertices, triangles, normals or None, uv or None) of an OBJ file (see read_mesh)."""
    v, vt, vn = [], [], []
    corners, offsets = [], [0]          # flat (v, vt, vn) index triples of every face corner
    pending = ""
    for line_no, raw in enumerate(fh, 1):
        try:
            line = pending + raw.decode("utf-8").split("#", 1)[0].strip()
        except UnicodeDecodeError:
            raise InputError(f"{what}: line {line_no} is not UTF-8 text; is it an OBJ "
                             f"file?") from None
        if line.endswith("\\"):
            pending = line[:-1] + " "
            continue
        pending = ""
        parts = line.split()
        if not parts:
            continue
        key, parts = parts[0], parts[1:]
        if key == "v":
            v.append(_obj_numbers(parts, line_no, what, "vertex", 3))
            if len(v) > MAX_MESH_VERTICES:
                raise InputError(f"{what} has more than {MAX_MESH_VERTICES} vertices")
        elif key == "vt":
            uv = _obj_numbers(parts, line_no, what, "texture coordinate", min(len(parts), 2) or 1)
            vt.append(uv + [0.0] * (2 - len(uv)))          # v defaults to 0
        elif key == "vn":
            vn.append(_obj_numbers(parts, line_no, what, "normal", 3))
        elif key == "f":
            if len(parts) > MAX_POLYGON:
                raise InputError(f"{what}: line {line_no}: a face of {len(parts)} corners; at "
                                 f"most {MAX_POLYGON}")
            for token in parts:
                corners.append(_obj_corner(token, (len(v), len(vt), len(vn)), line_no, what))
            offsets.append(len(corners))
            if len(corners) > 3 * MAX_MESH_TRIANGLES:
                raise InputError(f"{what} has more than {MAX_MESH_TRIANGLES} triangles")
        elif key in ("vp", "curv", "curv2", "surf", "cstype", "deg", "bmat", "step"):
            continue                    # free-form geometry: not triangles, ignored as VTK does
        if len(vt) > MAX_MESH_VERTICES or len(vn) > MAX_MESH_VERTICES:
            raise InputError(f"{what} has more than {MAX_MESH_VERTICES} texture coordinates "
                             f"or normals")
    vertices = np.array(v, dtype=np.float64).reshape(-1, 3)
    _check_vertices(vertices, what, first=1)            # OBJ numbers its vertices from 1
    if not corners:
        return vertices, np.zeros((0, 3), np.int64), None, None
    c = np.array(corners, dtype=np.int64)
    for k, (kind, n) in enumerate((("vertex", len(v)), ("texture coordinate", len(vt)),
                                   ("normal", len(vn)))):
        beyond = c[:, k] >= n
        if beyond.any():
            j = int(np.flatnonzero(beyond)[0])
            face = int(np.searchsorted(offsets, j, side="right"))
            raise InputError(f"{what}: face {face} refers to {kind} {int(c[j, k]) + 1}, but the "
                             f"file has {n} ({'1 to ' + str(n) if n else 'none'})")
    if not (c[:, 1:] >= 0).any():                          # positions only: faces index v
        return vertices, _fans(c[:, 0], offsets, len(v), what, "face"), None, None
    # one vertex per distinct (v, vt, vn) combination the faces use
    triples, inverse = np.unique(c, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    shared = _fans(c[:, 0], offsets, len(v), what, "face")  # checks the position indices
    tris = _fans(inverse, offsets, len(triples), what, "face")
    normals = uv = None
    if (triples[:, 2] >= 0).all():
        normals = np.array(vn, dtype=np.float64).reshape(-1, 3)[triples[:, 2]]
    else:                           # computed over the shared positions, then split
        normals = vertex_normals(vertices, shared)[triples[:, 0]]
    if (triples[:, 1] >= 0).all():
        uv = np.array(vt, dtype=np.float64).reshape(-1, 2)[triples[:, 1]]
    return vertices[triples[:, 0]], tris, normals, uv


def _obj_corner(token, counts, line_no, what):
    """The 0-based (v, vt, vn) of a face corner ``a``, ``a/b``, ``a/b/c`` or ``a//c``: 1-based,
    or negative and relative to the last defined before it; -1 for a missing vt or vn.
    (Positive indices may refer to items defined later; :func:`_read_obj` checks them.)"""
    fields = token.split("/")
    if len(fields) > 3 or not fields[0]:
        raise InputError(f"{what}: line {line_no}: face corner {token[:40]!r} is not v, v/vt, "
                         f"v/vt/vn or v//vn")
    out = []
    for k, text in enumerate(fields + [""] * (3 - len(fields))):
        if not text:
            out.append(-1)
            continue
        try:
            i = int(text)
        except ValueError:
            raise InputError(f"{what}: line {line_no}: face corner {token[:40]!r} has the index "
                             f"{text[:20]!r}, not an integer") from None
        if i == 0 or counts[k] + i < 0 or i > MAX_MESH_VERTICES:
            kind = ("vertex", "texture coordinate", "normal")[k]
            raise InputError(f"{what}: line {line_no}: face corner {token[:40]!r} refers to "
                             f"{kind} {i}; OBJ indices count from 1 (or from -1, the last "
                             f"{kind} defined before the face: {counts[k]} here)")
        out.append(i - 1 if i > 0 else counts[k] + i)
    return out


# -- PLY ----------------------------------------------------------------------------------------

_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2",
              "int16": "i2", "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4",
              "uint": "u4", "uint32": "u4", "float": "f4", "float32": "f4", "double": "f8",
              "float64": "f8"}
_PLY_UV = (("u", "v"), ("s", "t"), ("texture_u", "texture_v"), ("texture_s", "texture_t"))
MAX_PLY_HEADER = 1 << 16            # bytes


def _ply_header(fh, what, size):
    """(format, elements, header bytes) of a PLY file: elements as [name, count, [(name,
    type, list count type or None), ...]], every count checked against the file's size."""
    if fh.read(4).rstrip(b"\r\n") != b"ply":
        raise InputError(f"{what} is not a PLY file (it does not start with 'ply')")
    fh.seek(0)
    head = fh.read(MAX_PLY_HEADER)
    end = head.find(b"end_header")
    if end < 0:
        raise InputError(f"{what}: no 'end_header' in its first {MAX_PLY_HEADER} bytes; is it "
                         f"a PLY file?")
    stop = head.find(b"\n", end)
    body = (stop + 1) if stop >= 0 else len(head)
    try:
        lines = head[:end].decode("ascii").splitlines()[1:]
    except UnicodeDecodeError:
        raise InputError(f"{what}: its header is not ASCII text") from None
    fmt, elements = None, []
    for n, line in enumerate(lines, 2):
        parts = line.split()
        if not parts or parts[0] in ("comment", "obj_info"):
            continue
        if parts[0] == "format" and len(parts) == 3 and parts[2] == "1.0" and parts[1] in (
                "ascii", "binary_little_endian", "binary_big_endian"):
            fmt = parts[1]
        elif parts[0] == "element" and len(parts) == 3:
            try:
                count = int(parts[2])
            except ValueError:
                count = -1
            if count < 0:
                raise InputError(f"{what}: header line {n}: element {parts[1]!r} has the count "
                                 f"{parts[2]!r}, not a whole number")
            elements.append([parts[1], count, []])
        elif parts[0] == "property" and elements and (
                (len(parts) == 3 and parts[1] in _PLY_TYPES)
                or (len(parts) == 5 and parts[1] == "list" and parts[2] in _PLY_TYPES
                    and parts[3] in _PLY_TYPES and _PLY_TYPES[parts[2]][0] in "iu"
                    and _PLY_TYPES[parts[3]][0] in "iu")):
            if parts[1] == "list":
                elements[-1][2].append((parts[4], _PLY_TYPES[parts[3]], _PLY_TYPES[parts[2]]))
            else:
                elements[-1][2].append((parts[2], _PLY_TYPES[parts[1]], None))
        else:
            raise InputError(f"{what}: header line {n} {line.strip()[:60]!r} is not a PLY "
                             f"format, element or property line")
    if fmt is None:
        raise InputError(f"{what}: the header has no 'format ascii|binary_little_endian|"
                         f"binary_big_endian 1.0' line")
    left = size - body
    for name, count, props in elements:
        # the least room a record can take: binary, its fixed sizes and list counts; text, a
        # digit and a separator per number
        least = (sum(np.dtype(c or t).itemsize for _, t, c in props) if fmt != "ascii"
                 else 2 * len(props))
        limit = MAX_MESH_VERTICES if name != "face" else MAX_MESH_TRIANGLES
        if count > limit or count * least > left:
            raise InputError(f"{what}: the header claims {count} {name} elements, "
                             f"{'more than the ' + str(limit) + ' allowed' if count > limit else 'more than its ' + str(left) + ' bytes of data can hold'}")
    return fmt, elements, body


def _read_ply(fh, what, size):
    """(vertices, triangles, normals or None, uv or None) of a PLY file (see read_mesh)."""
    fmt, elements, body = _ply_header(fh, what, size)
    fh.seek(body)
    data = fh.read()
    order = ">" if fmt == "binary_big_endian" else "<"
    reader = _PlyText(data, what) if fmt == "ascii" else _PlyBinary(data, order, what)
    vertex = face = None
    for name, count, props in elements:
        columns = reader.element(name, count, props)
        if name == "vertex" and vertex is None:
            vertex = columns
        elif name == "face" and face is None:
            face = columns
    if vertex is None or not all(k in vertex for k in "xyz"):
        raise InputError(f"{what} has no vertex element with x, y, z properties")
    vertices = np.stack([np.asarray(vertex[k], dtype=np.float64) for k in "xyz"], axis=1)
    normals = uv = None
    if all(k in vertex for k in ("nx", "ny", "nz")):
        normals = np.stack([np.asarray(vertex[k], np.float64) for k in ("nx", "ny", "nz")], 1)
    for a, b in _PLY_UV:
        if a in vertex and b in vertex:
            uv = np.stack([np.asarray(vertex[a], np.float64), np.asarray(vertex[b], np.float64)], 1)
            break
    if face is None:
        return vertices, np.zeros((0, 3), np.int64), normals, uv
    key = "vertex_indices" if "vertex_indices" in face else "vertex_index"
    if key not in face or not isinstance(face[key], tuple):
        raise InputError(f"{what}: the face element has no list property vertex_indices")
    corners, offsets = face[key]
    return vertices, _fans(corners, offsets, len(vertices), what, "face"), normals, uv


class _PlyBinary:
    """Reads binary PLY elements from ``data`` one after another: a fixed-size element (or one
    whose lists all have one length, the common all-triangles face) as one numpy view, else
    record by record."""

    def __init__(self, data, order, what):
        self.data, self.order, self.what, self.at = data, order, what, 0

    def _short(self, name):
        return InputError(f"{self.what} is truncated: its data ends inside the {name} elements")

    def element(self, name, count, props):
        o = self.order
        lists = [p for p in props if p[2] is not None]
        if not lists:
            dt = np.dtype([(f"p{i}", o + t) for i, (_, t, _) in enumerate(props)])
            if self.at + count * dt.itemsize > len(self.data):
                raise self._short(name)
            rec = np.frombuffer(self.data, dt, count, self.at)
            self.at += count * dt.itemsize
            return {p[0]: rec[f"p{i}"] for i, p in enumerate(props)}
        if count == 0:
            return {p[0]: ((np.zeros(0, np.int64), np.zeros(1, np.int64)) if p[2] else
                           np.zeros(0)) for p in props}
        uniform = self._uniform(name, count, props)
        return uniform if uniform is not None else self._records(name, count, props)

    def _uniform(self, name, count, props):
        """The element as one view if every list has the length of the first record's."""
        o, fields, at = self.order, [], self.at
        for i, (_, t, c) in enumerate(props):
            if c is None:
                fields.append((f"p{i}", o + t))
                at += np.dtype(t).itemsize
                continue
            if at + np.dtype(c).itemsize > len(self.data):
                raise self._short(name)
            k = int(np.frombuffer(self.data, o + c, 1, at)[0])
            if not 0 <= k <= MAX_POLYGON:
                return None
            fields += [(f"n{i}", o + c), (f"p{i}", o + t, (k,))]
            at += np.dtype(c).itemsize + k * np.dtype(t).itemsize
        dt = np.dtype(fields)
        if self.at + count * dt.itemsize > len(self.data):
            return None
        rec = np.frombuffer(self.data, dt, count, self.at)
        out = {}
        for i, (pname, _, c) in enumerate(props):
            if c is None:
                out[pname] = rec[f"p{i}"]
                continue
            if not (rec[f"n{i}"] == dt[f"p{i}"].shape[0]).all():
                return None
            k = dt[f"p{i}"].shape[0]
            out[pname] = (rec[f"p{i}"].reshape(-1).astype(np.int64),
                          np.arange(count + 1, dtype=np.int64) * k)
        self.at += count * dt.itemsize
        return out

    def _records(self, name, count, props):
        o, data = self.order, self.data
        values = {p[0]: [] for p in props}
        offsets = {p[0]: [0] for p in props if p[2] is not None}
        at = self.at
        for _ in range(count):
            for pname, t, c in props:
                if c is not None:
                    size = np.dtype(c).itemsize
                    if at + size > len(data):
                        raise self._short(name)
                    k = int(np.frombuffer(data, o + c, 1, at)[0])
                    at += size
                    if not 0 <= k <= MAX_POLYGON:
                        raise InputError(f"{self.what}: a {name} element has a list of {k} "
                                         f"items; at most {MAX_POLYGON}")
                else:
                    k = 1
                size = k * np.dtype(t).itemsize
                if at + size > len(data):
                    raise self._short(name)
                values[pname].append(np.frombuffer(data, o + t, k, at))
                at += size
                if c is not None:
                    offsets[pname].append(offsets[pname][-1] + k)
        self.at = at
        out = {}
        for pname, _, c in props:
            flat = np.concatenate(values[pname]) if values[pname] else np.zeros(0)
            out[pname] = ((flat.astype(np.int64), np.array(offsets[pname], np.int64))
                          if c is not None else flat)
        return out


class _PlyText:
    """Reads ASCII PLY elements from the numbers of ``data`` one after another."""

    def __init__(self, data, what):
        self.tokens, self.what, self.at = data.split(), what, 0

    def _numbers(self, name, n):
        if self.at + n > len(self.tokens):
            raise InputError(f"{self.what} is truncated: its data ends inside the {name} "
                             f"elements")
        try:
            a = np.array(self.tokens[self.at:self.at + n], dtype=np.float64)
        except ValueError:
            raise InputError(f"{self.what}: the {name} elements hold something that is not a "
                             f"number") from None
        self.at += n
        return a

    def element(self, name, count, props):
        lists = [p for p in props if p[2] is not None]
        if not lists:
            a = self._numbers(name, count * len(props)).reshape(count, len(props))
            return {p[0]: a[:, i] for i, p in enumerate(props)}
        values = {p[0]: [] for p in props}
        offsets = {p[0]: [0] for p in props if p[2] is not None}
        for _ in range(count):
            for pname, _, c in props:
                k = 1
                if c is not None:
                    k = self._numbers(name, 1)[0]
                    if not (k == int(k) and 0 <= k <= MAX_POLYGON):
                        raise InputError(f"{self.what}: a {name} element has a list of {k:g} "
                                         f"items; at most {MAX_POLYGON}")
                    k = int(k)
                values[pname].append(self._numbers(name, k))
                if c is not None:
                    offsets[pname].append(offsets[pname][-1] + k)
        out = {}
        for pname, _, c in props:
            flat = np.concatenate(values[pname]) if values[pname] else np.zeros(0)
            if c is not None:
                if not np.array_equal(flat, np.round(flat)):
                    raise InputError(f"{self.what}: a {name} list holds a number that is not "
                                     f"a whole number")
                out[pname] = (np.clip(flat, -2 ** 62, 2 ** 62).astype(np.int64),
                              np.array(offsets[pname], np.int64))
            else:
                out[pname] = flat
        return out


def scene_meshes(scene, tessellation=None):
    """The scene's objects as (Mesh, BRDF) pairs, for the rasterizer.

    Each sphere becomes a :func:`uv_sphere` of ``tessellation`` segments (default
    :data:`DEFAULT_TESSELLATION`, 128); each
    mesh object its file (``path``) or its ``shape`` at its ``resolution`` (``tessellation``,
    when given, replaces the resolution of the uv-sphere shapes), scaled by ``scale`` and moved
    to ``center``.

    Examples
    --------
    >>> from brdfviz.scene import default_scene_path
    >>> from brdfviz.scene_file import load_scene
    >>> [(m.name, len(m.faces)) for m, _ in scene_meshes(load_scene(default_scene_path()), 16)]
    [('uv-sphere 16', 224)]
    """
    segments = DEFAULT_TESSELLATION if tessellation is None else int(tessellation)
    out = [(uv_sphere(segments, s.center, s.radius), s.brdf) for s in scene.spheres]
    for m in scene.meshes:
        if m["path"] is not None:
            mesh = read_mesh(m["path"])
        elif m["shape"] == "uv-sphere":
            mesh = uv_sphere(m["resolution"] if tessellation is None else segments)
        else:
            mesh = icosphere(m["resolution"])
        out.append((mesh.placed(m["center"], m["scale"]), m["brdf"]))
    return out


#: Segments of the UV sphere a scene's sphere becomes. `brdfviz bench --only shading` (512²,
#: default scene) found per-pixel shading at 64 segments off its Pareto front: 128 segments cost
#: 8 % more time per frame (15.2 against 14.1 ms) for a 4x smaller mean ΔE2000 (0.012 against
#: 0.045), because at this size the frame time is the pixels', not the triangles'.
DEFAULT_TESSELLATION = 128
