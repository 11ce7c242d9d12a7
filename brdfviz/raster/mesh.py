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
* :func:`read_mesh` — any mesh file VTK reads (OBJ, PLY, ...) through :func:`pyvista.read`,
  triangulated; its vertex normals if the file has them, else :func:`vertex_normals`.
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
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, ParameterError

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


def read_mesh(path):
    """Read a triangle mesh file (OBJ, PLY, or any format :func:`pyvista.read` knows).

    Polygons are triangulated; lines and points are dropped. Vertex normals come from the
    file (its point data ``Normals``) when present and finite, else :func:`vertex_normals`.
    Texture coordinates come from the file's active texture coordinates, if any.

    Raises
    ------
    InputError
        The file is missing or unreadable, has no triangles, or has a NaN or infinite vertex
        coordinate (naming the file).
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise InputError(f"mesh file {path} does not exist")
    if os.path.getsize(path) == 0:
        raise InputError(f"mesh file {path} is empty; give an .obj or .ply file with triangles")
    import pyvista
    from vtkmodules.vtkCommonCore import vtkObject
    shown = vtkObject.GetGlobalWarningDisplay()
    vtkObject.GlobalWarningDisplayOff()          # VTK's reader warnings are not for the user:
    try:                                         # the errors below say what is wrong
        with pyvista.vtk_verbosity("off"), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            data = pyvista.read(path)
            if not isinstance(data, pyvista.PolyData) and hasattr(data, "extract_surface"):
                data = data.extract_surface()
    except Exception as e:                       # noqa: BLE001 - VTK reader errors vary
        text = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise InputError(f"cannot read mesh file {path}: {text}") from None
    finally:
        vtkObject.SetGlobalWarningDisplay(shown)
    if not isinstance(data, pyvista.PolyData) or data.n_points == 0:
        raise InputError(f"mesh file {path} could not be read as a mesh (no vertices); give "
                         f"an .obj or .ply file with triangles")
    if data.n_faces == 0:
        raise InputError(f"mesh file {path} has no triangles (no polygon faces)")
    data = data.triangulate()
    vertices = np.asarray(data.points, dtype=np.float64)
    faces = np.asarray(data.regular_faces, dtype=np.int64).reshape(-1, 3)
    if len(faces) == 0:
        raise InputError(f"mesh file {path} has no triangles (no polygon faces)")
    if not np.all(np.isfinite(vertices)):
        bad = int(np.sum(~np.isfinite(vertices).all(axis=1)))
        raise InputError(f"mesh file {path} has {bad} vertex(es) with a NaN or infinite "
                         f"coordinate; vertices must be finite")
    normals = None
    if "Normals" in data.point_data:
        nf = np.asarray(data.point_data["Normals"], dtype=np.float64)
        length = np.linalg.norm(nf, axis=-1) if nf.shape == vertices.shape else None
        if length is not None and np.all(np.isfinite(nf)) and np.all(length > 0):
            normals = nf / length[:, None]
    if normals is None:
        normals = vertex_normals(vertices, faces)
    uv = None
    tc = data.active_texture_coordinates
    if tc is not None and len(tc) == len(vertices) and np.all(np.isfinite(tc)):
        uv = np.asarray(tc, dtype=np.float64)[:, :2].copy()
        uv[:, 1] = 1 - uv[:, 1]                  # files put v = 0 at the bottom of the image
    return Mesh(vertices, faces, normals, uv, os.path.basename(path))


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
