r"""A scanline rasterizer of a scene's meshes (and tessellated spheres), with flat, Gouraud and
per-pixel (Phong) shading through the same BRDFs, lights and scenes as the analytic renderer.

The pipeline (one module each): :mod:`.mesh` (UV spheres, icospheres, OBJ / PLY, vertex
normals) -> :mod:`.transform` (view, projection, near-plane and guard-band clipping in
homogeneous space, viewport, 1/256-pixel snapping) -> :mod:`.kernels` (numba scanline
rasterizer with z-buffer and the top-left rule; the fragments' perspective-correct
barycentrics) -> :mod:`.shade` (the three strategies through
:class:`brdfviz.shading.ShadingPlan`). :mod:`.compare` draws the strategies against
:func:`brdfviz.sphere.render_sphere`.

Pixels follow :mod:`brdfviz.sphere`: pixel (i, j) has its centre at (j + ½, i + ½), the
camera's image plane as there, and ``samples = k`` renders k x k sample positions per pixel
(a k-times larger image, box-filtered), the same strata centres as ``render_sphere``.

Examples
--------
>>> from brdfviz.scene import default_scene_path
>>> from brdfviz.scene_file import load_scene
>>> scene = load_scene(default_scene_path())
>>> image = rasterize(scene, shading="phong", tessellation=32)
>>> image.shape, image.dtype, bool(image[128, 128, 0] > 0), float(image[0, 0, 0])
((256, 256, 3), dtype('float32'), True, 0.0)
"""

import dataclasses
import math
import threading
import time

import numpy as np

from ..errors import ParameterError
from ..scene import check_samples
from ..shading import ShadingPlan
from ..textures import Texture, read_texture, textured_plans
from . import twins
from .mesh import scene_meshes
from .shade import (
    STRATEGIES,
    frame_up,
    fused_phong,
    shade_fragments,
    shade_into,
    shade_local,
    shade_points,
)
from .transform import check_outside, face_of, prepare_triangles
from .twins import flat_image_numpy, fragment_numpy, gouraud_image_numpy

# the numba kernels (.kernels, and numba with them) are imported where a frame runs them: a
# small image's first frame runs their numpy twins (.twins) without numba

__all__ = ["rasterize", "RasterScene", "STRATEGIES"]


class RasterScene:
    """A scene's meshes, shading plans and camera, ready to render repeatedly.

    Parameters
    ----------
    scene : brdfviz.scene.Scene
    tessellation : int, optional
        Segments of the UV spheres that the scene's spheres (and uv-sphere meshes) become
        (default :data:`brdfviz.raster.mesh.DEFAULT_TESSELLATION`).
    meshes : sequence of (Mesh, BRDF), optional
        Instead of the scene's objects.
    samples : int, optional
        k x k samples per pixel (default ``scene.samples``).
    cull : bool, optional
        Drop back faces (default True).
    check_inside : bool, optional
        Refuse a camera inside a closed mesh (default True): see
        :func:`brdfviz.raster.transform.check_outside`.
    texture : brdfviz.textures.Texture or path or False, optional
        A UV-mapped image replacing every material's kd / reflectance (and ka)
        (:mod:`brdfviz.textures`); the meshes need texture coordinates. Default: the
        textures of the scene's objects (their ``texture`` key; none with ``meshes``);
        ``False``: no texture at all.

    Raises
    ------
    InputError
        A mesh file is missing, empty or has non-finite vertices; the camera is inside a mesh.
    ParameterError
        A zero-size viewport, bad samples.
    """

    def __init__(self, scene, *, tessellation=None, meshes=None, samples=None, cull=True,
                 check_inside=True, texture=None):
        cam = scene.camera
        if cam.width < 1 or cam.height < 1:
            raise ParameterError(f"the viewport is {cam.width}x{cam.height} pixels; width and "
                                 f"height must be at least 1")
        if tessellation is not None and (isinstance(tessellation, bool) or int(tessellation)
                                         != tessellation or not 3 <= tessellation <= 4096):
            raise ParameterError(f"tessellation={tessellation!r} is not an integer in "
                                 f"[3, 4096] (UV-sphere segments)")
        self.k = check_samples(scene.samples if samples is None else samples)
        self.scene, self.cull = scene, bool(cull)
        self.camera = dataclasses.replace(cam, width=cam.width * self.k,
                                          height=cam.height * self.k)
        pairs = list(scene_meshes(scene, tessellation) if meshes is None else meshes)
        if check_inside:
            for mesh, _ in pairs:
                check_outside(cam, mesh)
        self.meshes = [m for m, _ in pairs]
        self.plans = [ShadingPlan(b, scene.lights, scene.ambient) for _, b in pairs]
        sizes = [len(m.faces) for m in self.meshes]
        self.face_offset = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        v_offset = np.cumsum([0] + [len(m.vertices) for m in self.meshes])
        self.vertices = (np.concatenate([m.vertices for m in self.meshes])
                         if self.meshes else np.zeros((0, 3)))
        self.faces = (np.concatenate([m.faces + o for m, o in zip(self.meshes, v_offset)])
                      if self.meshes else np.zeros((0, 3), dtype=np.int64))
        self.normals = (np.ascontiguousarray(np.concatenate([m.normals for m in self.meshes]),
                                             dtype=np.float64)
                        if self.meshes else np.zeros((0, 3)))
        self.triangles = int(self.face_offset[-1])
        self.textures = _textures(scene, texture, meshes, len(pairs))
        self.texture_plans = [None] * len(pairs)
        if any(t is not None for t in self.textures):
            for m, (mesh, brdf) in enumerate(pairs):
                if self.textures[m] is None:
                    continue
                if mesh.uv is None:
                    raise ParameterError(f"a texture needs texture coordinates; the mesh "
                                         f"{mesh.name} has none (UV spheres and OBJ files "
                                         f"with vt have them)")
                self.texture_plans[m] = textured_plans(brdf, scene.lights, scene.ambient,
                                                       scene.channels)
        self.textured = any(p is not None for p in self.texture_plans)
        self._rendered = set()        # the strategies rendered so far (:meth:`_backend`)
        self.frame_up = frame_up(self.plans + [p for pair in self.texture_plans if pair
                                               for p in pair], self.camera)

    def _scratch(self, name, shape, dtype=np.float64):
        """An uninitialized array of ``shape``, kept from frame to frame (a fresh one each
        frame costs page faults on first touch: several ms per 10 MB)."""
        store = self.__dict__.setdefault("_store", {})
        size = math.prod(shape)
        a = store.get(name)
        if a is None or a.size < size or a.dtype != dtype:
            a = store[name] = np.empty(size + size // 8, dtype=dtype)
        return a[:size].reshape(shape)

    def _backend(self, shading):
        """"numpy" for the first frame of a strategy (``shading``) of an image of fewer than
        :data:`brdfviz.raster.twins.PARALLEL_PIXELS` pixels, else "numba". That frame runs
        the vertex stage, the triangle setup, the scan and (untextured) the fragments or
        points, the BRDF and the image pass in numpy: their twins, the same outputs bit for
        bit (but for a BRDF whose numpy reference differs from its kernel in the last bits:
        then within a float32 ulp of the image). They are slower than the kernels (21 ms for
        the setup of 16k triangles where numba takes 0.5 ms, load 4.4), but a one-off render
        (``brdfviz raster``, each strategy of ``--shading all``) then neither compiles those
        kernels on a first run (1.5-3 s for the vertex stage and setup, ~2.5 s for the scan,
        ~4 s for the fragments, 2-4 s per BRDF) nor loads them from numba's cache; the frames
        after it, which a reused scene renders, take numba's.
        """
        small = self.camera.width * self.camera.height < twins.PARALLEL_PIXELS
        return "numpy" if small and shading not in self._rendered else "numba"

    def _raster(self, backend="numba"):
        """Project, clip and scan-convert: (prepared triangles, triangle buffer (H, W)), the
        vertex stage and the setup in ``backend`` (:meth:`_backend`), and with "numpy" the scan
        too, unless beyond its budget (:func:`brdfviz.raster.twins.scan_numpy`). The buffers
        are kept from frame to frame with their row ranges (``_buffers``: zbuf, ibuf, drawn;
        :func:`brdfviz.raster.kernels.raster_kernel`), so a frame clears what the one before
        drew only."""
        cam = self.camera
        h, w = cam.height, cam.width
        buffers = getattr(self, "_buffers", None)
        if buffers is None or buffers[0].shape != (h, w):
            buffers = self._buffers = (np.empty((h, w)), np.empty((h, w), dtype=np.int32),
                                       twins.all_rows(h, w))
        tris = prepare_triangles(cam, self.vertices, self.faces, backend=backend,
                                 alloc=self._scratch)
        if backend != "numpy" or twins.raster_numpy(tris, w, h, self.cull, buffers,
                                                    self._scratch) is None:
            from .kernels import rasterize_triangles
            rasterize_triangles(tris, w, h, cull=self.cull, buffers=buffers, alloc=self._scratch,
                                backend=backend)
        return tris, buffers[1]

    def triangles_and_pixels(self):
        """Project, clip and scan-convert: (prepared triangles, covered flat pixel indices,
        the triangle drawn at each) of the (k-times larger) image."""
        from .kernels import covered_pixels
        tris, ibuf = self._raster()
        pixels, tri = covered_pixels(ibuf)          # the caller's own arrays
        # and tris too: the next frame overwrites the scene's (:meth:`_scratch`)
        return {k: np.copy(v) if isinstance(v, np.ndarray) else v
                for k, v in tris.items()}, pixels, tri

    def fragments(self):
        """(flat pixel indices (F,), global faces (F,), perspective-correct barycentrics
        (F, 3), prepared triangles) of the covered pixels."""
        from .kernels import resolve
        tris, pixels, tri = self.triangles_and_pixels()
        face, bary = resolve(pixels, tri, tris, self.camera.width)
        return pixels, face, bary, tris

    def _colours(self, shading, tris, backend="numba"):
        """Per-vertex (Gouraud) or per-face (flat) radiance (V or T, C) of all meshes, as
        :func:`brdfviz.raster.shade.shade_gouraud` / ``shade_flat`` compute it, through
        :func:`brdfviz.raster.shade.shade_points`; only for the faces the last scan
        conversion may have drawn (those whose triangles have pixel rows and columns to visit,
        from the setup), 0 elsewhere."""
        bounds = self._scratch("setup_bounds", (len(tris["sx"]), 4), np.int64)   # as set up
        drawn = (bounds[:, 0] <= bounds[:, 1]) & (bounds[:, 2] <= bounds[:, 3])
        n_faces = tris["n_faces"]
        face_drawn = np.zeros(self.triangles, dtype=bool)
        face_drawn[:n_faces] = drawn[:n_faces]
        face_drawn[tris["clipped_face"][drawn[n_faces:]]] = True
        parts = []
        for m, (mesh, plan) in enumerate(zip(self.meshes, self.plans)):
            which = np.flatnonzero(face_drawn[self.face_offset[m]:self.face_offset[m + 1]])
            if shading == "gouraud":
                used = np.zeros(len(mesh.vertices), dtype=bool)
                used[mesh.faces[which].ravel()] = True
                which = np.flatnonzero(used)
                colour = np.zeros((len(mesh.vertices), plan.channels))
                colour[which] = shade_points(plan, self.camera, mesh.vertices[which],
                                             mesh.normals[which], backend=backend)
            elif len(which):    # (no faces given means the vertices to shade_points)
                colour = np.zeros((len(mesh.faces), plan.channels))
                colour[which] = shade_points(plan, self.camera, mesh.vertices, mesh.normals,
                                             mesh.faces[which], backend=backend)
            else:
                colour = np.zeros((len(mesh.faces), plan.channels))
            parts.append(colour)
        return parts[0] if len(parts) == 1 else np.concatenate(parts)

    def _groups(self, face):
        if len(self.meshes) == 1:
            return [(0, slice(None))]
        owner = np.searchsorted(self.face_offset, face, side="right") - 1
        return [(m, np.flatnonzero(owner == m)) for m in range(len(self.meshes))]

    def _phong_fragments(self, tris, ibuf, backend="numba"):
        """Collect the covered pixels and run the fragment kernel (or with ``backend`` "numpy"
        its twin :func:`brdfviz.raster.twins.fragment_numpy`) on them: (pixels, triangles,
        wo in the tangent frames, every light's wi in them (K, F, 3) and irradiance (K, F, C),
        the rows' first fragments (H + 1,)). The kernel's arrays are kept from frame to frame
        (:meth:`_scratch`)."""
        cam = self.camera
        start = np.zeros(ibuf.shape[0] + 1, dtype=np.int64)
        if backend == "numpy":
            start[1:] = np.count_nonzero(ibuf >= 0, axis=1)
            np.cumsum(start, out=start)
            return (*fragment_numpy(ibuf, tris["sx"], tris["sy"], tris["inv_w"],
                                    tris["n_faces"], tris["bary"], tris["clipped_face"],
                                    self.faces, self.vertices, self.normals, cam.eye,
                                    -cam.basis[2], self.frame_up, cam.type == "perspective",
                                    self.plans[0].lights, self.scene.channels), start)
        from .kernels import covered_per_row, fragment_kernel
        table, intensity = self.plans[0].light_table()
        covered_per_row(ibuf, start)
        np.cumsum(start, out=start)
        n, k = int(start[-1]), len(table)
        pixels, tri = self._scratch("pixels", (n,), np.int64), self._scratch("tri", (n,), np.int64)
        wo, wi = self._scratch("wo", (n, 3)), self._scratch("wi", (k, n, 3))
        e = self._scratch("e", (k, n, intensity.shape[1]))
        fragment_kernel(ibuf, start, tris["sx"], tris["sy"], tris["inv_w"], tris["n_faces"],
                        tris["bary"], tris["clipped_face"], self.faces, self.vertices,
                        self.normals, cam.eye, -cam.basis[2], self.frame_up,
                        cam.type == "perspective", table, intensity, pixels, tri, wo, wi, e)
        return pixels, tri, wo, wi, e, start

    def render(self, shading="phong", *, timings=None):
        """The image, (H, W, C) float32 linear radiance (0 where no triangle is drawn).

        ``timings``, a dict, receives the seconds of ``raster`` (projection, clipping,
        scan conversion) and ``shade`` (fragments and shading). Images of fewer than
        :data:`brdfviz.raster.twins.PARALLEL_PIXELS` pixels use one numba thread (their
        first frame of a strategy, untextured, none: numba is not imported for it).
        """
        cam = self.camera
        small = cam.width * cam.height < twins.PARALLEL_PIXELS
        if self._backend(shading) == "numpy" and not self.textured:
            return self._render(shading, timings)        # numpy's twins: numba not imported
        import numba

        # one frame of this scene at a time: a frame writes the arrays the scene keeps
        # (_scratch, _buffers). Frames of other scenes may run beside it: its kernels run in
        # bands on threads of ours, no parallel region of numba's
        with self.__dict__.setdefault("_frame_lock", threading.Lock()):
            threads = numba.get_num_threads()
            if not small or threads == 1:
                return self._render(shading, timings)
            numba.set_num_threads(1)
            try:
                return self._render(shading, timings)
            finally:
                numba.set_num_threads(threads)

    def _fused(self, shading):
        """The fused per-pixel kernel and its material's rows (:func:`.shade.fused_phong`)
        for ``phong`` shading of one untextured mesh in an image of at least
        :data:`brdfviz.raster.twins.FUSED_PIXELS` pixels, else None."""
        if (shading != "phong" or self.textured or len(self.meshes) != 1 or not self.triangles
                or self.camera.width * self.camera.height < twins.FUSED_PIXELS):
            return None
        if "_fused_phong" not in self.__dict__:
            self._fused_phong = fused_phong(self.plans[0])
        return self._fused_phong

    def _planes(self, tris):
        """The screen-space planes of the prepared triangles ``tris`` as the last scan
        conversion set them up (:func:`brdfviz.raster.kernels.plane_kernel`), in an array kept
        from frame to frame."""
        from .kernels import PLANE_COLUMNS, plane_kernel
        planes = self._scratch("planes", (len(tris["sx"]), PLANE_COLUMNS))
        plane_kernel(tris["sx"], tris["sy"], tris["inv_w"], tris["n_faces"], tris["bary"],
                     tris["clipped_face"], self.faces, self.vertices, self.normals,
                     self._scratch("setup_bounds", (len(tris["sx"]), 4), np.int64),
                     self.camera.width, self.camera.height, planes)
        return planes

    def _render(self, shading, timings):
        if shading not in STRATEGIES:
            raise ParameterError(f"shading={shading!r} is not one of {', '.join(STRATEGIES)}")
        t0 = time.perf_counter()
        cam, c = self.camera, self.scene.channels
        backend = self._backend(shading)
        self._rendered.add(shading)
        # per pixel, several threads: the first light's pass writes every pixel (shade_into's
        # rows); on one thread scattering into a zeroed image is faster (untouched pages of
        # numpy.zeros cost nothing)
        one_pass = (backend == "numba" and self.triangles and shading == "phong"
                    and not self.textured and len(self.meshes) == 1 and _threads() > 1)
        t1 = t0
        if self.triangles and shading != "phong" and not self.textured:
            # one pass over the triangle buffer writes every pixel
            tris, ibuf = self._raster(backend)
            t1 = time.perf_counter()
            colour = self._colours(shading, tris, backend)
            out = np.empty((cam.height * cam.width, c), dtype=np.float32)
            numpy = backend == "numpy"
            if not numpy:
                from .kernels import flat_image_kernel, gouraud_image_kernel
            # the kernels skip what lies outside the scan's row ranges (numpy's twins do not)
            drawn = {} if numpy else {"drawn": self._buffers[2]}
            if shading == "gouraud":
                (gouraud_image_numpy if numpy else gouraud_image_kernel)(
                    ibuf, tris["sx"], tris["sy"], tris["inv_w"], tris["n_faces"], tris["bary"],
                    tris["clipped_face"], self.faces, colour, out, **drawn)
            else:
                (flat_image_numpy if numpy else flat_image_kernel)(
                    ibuf, tris["n_faces"], tris["clipped_face"], colour, out, **drawn)
        elif self._fused(shading) is not None:
            # one pass writes every pixel: fragments, lights, BRDF, image
            kernel, colours, scalars = self._fused(shading)
            tris, ibuf = self._raster(backend)
            t1 = time.perf_counter()
            plan = self.plans[0]
            table, intensity = plan.light_table()
            base = (np.zeros(c) if plan.ambient_term is None
                    else np.asarray(plan.ambient_term, dtype=np.float64).reshape(-1))
            base = np.ascontiguousarray(np.broadcast_to(base, (c,)), dtype=np.float64)
            out = np.empty((cam.height * cam.width, c), dtype=np.float32)
            kernel(ibuf, self._buffers[2], self._planes(tris), tris["n_faces"],
                   tris["clipped_face"], self.faces, self.vertices, cam.eye, -cam.basis[2],
                   self.frame_up, cam.type == "perspective", table, intensity, base, colours,
                   scalars, out)
        elif one_pass:
            out = np.empty((cam.height * cam.width, c), dtype=np.float32)
        else:
            out = np.zeros((cam.height * cam.width, c), dtype=np.float32)
        if self.triangles and (shading == "phong" or self.textured) and \
                self._fused(shading) is None:
            tris, ibuf = self._raster(backend)
            t1 = time.perf_counter()
            # the numpy twins of the fragments and the BRDF: per pixel, untextured
            backend = "numpy" if backend == "numpy" and not self.textured else "numba"
            if self.textured:
                from .kernels import covered_pixels, interpolate_kernel, resolve, scatter_kernel
            if shading == "phong":
                pixels, tri, wo, wi, e, start = self._phong_fragments(tris, ibuf, backend)
            else:
                pixels, tri = covered_pixels(ibuf, alloc=self._scratch)
            face = bary = None
            if shading == "gouraud" or self.textured:
                face, bary = resolve(pixels, tri, tris, cam.width)
            elif shading == "flat" or len(self.meshes) > 1:
                face = face_of(tris, tri)
            for m, sel in self._groups(face):
                if not isinstance(sel, slice) and not len(sel):
                    continue
                mesh = self.meshes[m]
                one = isinstance(sel, slice)
                if shading == "phong":
                    wi_m, e_m = (wi, e) if one else (wi[:, sel], e[:, sel])
                if shading == "phong" and not self.textured:
                    shade_into(out, pixels[sel], self.plans[m], wi_m, e_m, wo[sel],
                               fc=self._scratch("fc", (len(pixels), c)) if one else None,
                               rows=(ibuf, start, self._buffers[2]) if one_pass else None,
                               backend=backend)
                    continue

                def radiance(plan):
                    if shading == "phong":
                        return shade_local(plan, wi_m, e_m, wo[sel])
                    return shade_fragments(shading, mesh, plan, cam,
                                           face[sel] - self.face_offset[m],
                                           None if bary is None else bary[sel])
                if self.texture_plans[m] is None:
                    value = radiance(self.plans[m])
                else:
                    l0, l1 = (radiance(plan) for plan in self.texture_plans[m])
                    f = np.ascontiguousarray(face[sel] - self.face_offset[m])
                    uv = np.empty((len(f), 2))
                    interpolate_kernel(mesh.uv, mesh.faces, f, np.ascontiguousarray(bary[sel]),
                                       uv)
                    value = l0 + self.textures[m].sample(uv) * (l1 - l0)
                scatter_kernel(out, pixels[sel], np.ascontiguousarray(value))
        image = out.reshape(cam.height, cam.width, c)
        k = self.k
        if k > 1:
            image = image.reshape(cam.height // k, k, cam.width // k, k, c).mean(axis=(1, 3),
                                                                               dtype=np.float64)
            image = image.astype(np.float32)
        if timings is not None:
            timings["raster"] = t1 - t0
            timings["shade"] = time.perf_counter() - t1
        return image


def _threads():
    """numba's thread count (importing numba)."""
    import numba
    return numba.get_num_threads()


def _textures(scene, texture, meshes, n):
    """The texture (or None) of each of the n (mesh, BRDF) pairs: ``texture`` for all; else
    the scene objects' own (in :func:`brdfviz.raster.mesh.scene_meshes` order: the spheres,
    then the meshes), or none for ``meshes`` given or ``texture=False``."""
    if texture is False:
        return [None] * n
    if texture is not None:
        return [texture if isinstance(texture, Texture) else read_texture(texture)] * n
    if meshes is not None:
        return [None] * n
    return [getattr(s, "texture", None) for s in scene.spheres] + \
        [m.get("texture") for m in scene.meshes]


def rasterize(scene, shading="phong", *, tessellation=None, samples=None, cull=True,
              meshes=None, texture=None):
    """Rasterize a scene: its meshes and its spheres tessellated as UV spheres.

    Parameters
    ----------
    scene : brdfviz.scene.Scene
    shading : {"phong", "gouraud", "flat"}, optional
        Per pixel (default), per vertex or per triangle (:mod:`brdfviz.raster.shade`).
    tessellation : int, optional
        UV-sphere segments of the scene's spheres (default
        :data:`brdfviz.raster.mesh.DEFAULT_TESSELLATION`, 128).
    samples : int, optional
        k x k samples per pixel (default the scene's).
    cull : bool, optional
        Back-face culling (default True).
    meshes : sequence of (Mesh, BRDF), optional
        Draw these instead of the scene's objects.
    texture : brdfviz.textures.Texture or path or False, optional
        A UV-mapped image as spatially varying kd / reflectance (and ka) of every object;
        e.g. ``brdfviz.textures.CHECKER_PATH``. Default: the scene objects' own
        ``texture``; ``False``: none.

    Returns
    -------
    numpy.ndarray, (H, W, C) float32
        Linear radiance, row 0 at the top, 0 where nothing is drawn.

    Raises
    ------
    ParameterError, InputError
        See :class:`RasterScene`.
    """
    return RasterScene(scene, tessellation=tessellation, meshes=meshes, samples=samples,
                       cull=cull, texture=texture).render(shading)
