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
>>> from brdfviz.scene import load_scene, default_scene_path
>>> scene = load_scene(default_scene_path())
>>> image = rasterize(scene, shading="phong", tessellation=32)
>>> image.shape, image.dtype, bool(image[128, 128, 0] > 0), float(image[0, 0, 0])
((256, 256, 3), dtype('float32'), True, 0.0)
"""

import dataclasses
import time

import numpy as np

from ..errors import ParameterError
from .shade import STRATEGIES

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
    texture : brdfviz.raster.texture.Texture or path, optional
        A UV-mapped image replacing every material's kd / reflectance (and ka)
        (:mod:`brdfviz.raster.texture`); the meshes need texture coordinates.

    Raises
    ------
    InputError
        A mesh file is missing, empty or has non-finite vertices; the camera is inside a mesh.
    ParameterError
        A zero-size viewport, bad samples.
    """

    def __init__(self, scene, *, tessellation=None, meshes=None, samples=None, cull=True,
                 check_inside=True, texture=None):
        from ..shading import ShadingPlan
        from ..sphere import _samples
        from .mesh import scene_meshes
        from .transform import check_outside
        cam = scene.camera
        if cam.width < 1 or cam.height < 1:
            raise ParameterError(f"the viewport is {cam.width}x{cam.height} pixels; width and "
                                 f"height must be at least 1")
        if tessellation is not None and (isinstance(tessellation, bool) or int(tessellation)
                                         != tessellation or not 3 <= tessellation <= 4096):
            raise ParameterError(f"tessellation={tessellation!r} is not an integer in "
                                 f"[3, 4096] (UV-sphere segments)")
        self.k = _samples(scene.samples if samples is None else samples)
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
        from .shade import constant_lights
        self.light_info = constant_lights(self.plans[0]) if self.plans else []
        self.texture = self.texture_plans = None
        if texture is not None:
            from .texture import Texture, read_texture, textured_plans
            self.texture = texture if isinstance(texture, Texture) else read_texture(texture)
            for mesh in self.meshes:
                if mesh.uv is None:
                    raise ParameterError(f"a texture needs texture coordinates; the mesh "
                                         f"{mesh.name} has none (UV spheres and OBJ files "
                                         f"with vt have them)")
            self.texture_plans = [textured_plans(b, scene.lights, scene.ambient,
                                                 scene.channels) for _, b in pairs]

    def triangles_and_pixels(self):
        """Project, clip and scan-convert: (prepared triangles, covered flat pixel indices,
        the triangle drawn at each) of the (k-times larger) image."""
        from .kernels import covered_pixels, rasterize_triangles
        from .transform import prepare_triangles
        cam = self.camera
        tris = prepare_triangles(cam, self.vertices, self.faces)
        self._buffers = rasterize_triangles(tris, cam.width, cam.height, cull=self.cull,
                                            buffers=getattr(self, "_buffers", None))
        pixels, tri = covered_pixels(self._buffers[1])
        return tris, pixels, tri

    def fragments(self):
        """(flat pixel indices (F,), global faces (F,), perspective-correct barycentrics
        (F, 3), prepared triangles) of the covered pixels."""
        from .kernels import resolve
        tris, pixels, tri = self.triangles_and_pixels()
        face, bary = resolve(pixels, tri, tris, self.camera.width)
        return pixels, face, bary, tris

    def _groups(self, face):
        if len(self.meshes) == 1:
            return [(0, slice(None))]
        owner = np.searchsorted(self.face_offset, face, side="right") - 1
        return [(m, np.flatnonzero(owner == m)) for m in range(len(self.meshes))]

    def _phong_fragments(self, tris, pixels, tri, need_points):
        """Fragment kernel outputs: (points, unit normals, wo in the tangent frames, the
        constant lights' wi in them (K, F, 3)); points and normals only if ``need_points``."""
        from .kernels import fragment_kernel
        cam, n = self.camera, len(pixels)
        right, up, forward = cam.basis
        dirs = np.array([info[0] for info in self.light_info if info is not None],
                        dtype=np.float64).reshape(-1, 3)
        m = n if need_points else 0
        p, nn = np.empty((m, 3)), np.empty((m, 3))
        wo, wi = np.empty((n, 3)), np.empty((len(dirs), n, 3))
        fragment_kernel(pixels, tri, tris["sx"], tris["sy"], tris["q"], tris["n_plain"], tris["bary"],
               tris["face_extra"], self.faces, self.vertices, self.normals, cam.width,
               cam.eye, -forward, up, cam.type == "perspective", dirs, p, nn, wo, wi)
        return p, nn, wo, wi

    def render(self, shading="phong", *, timings=None):
        """The image, (H, W, C) float32 linear radiance (0 where no triangle is drawn).

        ``timings``, a dict, receives the seconds of ``raster`` (projection, clipping,
        scan conversion) and ``shade`` (fragments and shading). Images of fewer than
        :data:`brdfviz.raster.kernels.PARALLEL_PIXELS` pixels use one numba thread.
        """
        import numba
        from .kernels import PARALLEL_PIXELS
        cam = self.camera
        if cam.width * cam.height >= PARALLEL_PIXELS or numba.get_num_threads() == 1:
            return self._render(shading, timings)
        threads = numba.get_num_threads()
        numba.set_num_threads(1)
        try:
            return self._render(shading, timings)
        finally:
            numba.set_num_threads(threads)

    def _render(self, shading, timings):
        from .kernels import interpolate_kernel, resolve, scatter_kernel
        from .shade import shade_fragments, shade_into, shade_local
        from .transform import face_of
        if shading not in STRATEGIES:
            raise ParameterError(f"shading={shading!r} is not one of {', '.join(STRATEGIES)}")
        t0 = time.perf_counter()
        cam, c = self.camera, self.scene.channels
        out = np.zeros((cam.height * cam.width, c), dtype=np.float32)
        t1 = t0
        if self.triangles:
            tris, pixels, tri = self.triangles_and_pixels()
            t1 = time.perf_counter()
            face = bary = None
            if shading == "gouraud" or self.texture is not None:
                face, bary = resolve(pixels, tri, tris, cam.width)
            elif shading == "flat" or len(self.meshes) > 1:
                face = face_of(tris, tri)
            if shading == "phong":
                need_points = self.texture is not None or None in self.light_info
                p, nn, wo, wi = self._phong_fragments(tris, pixels, tri, need_points)
                up = cam.basis[1]
            for m, sel in self._groups(face):
                if not isinstance(sel, slice) and not len(sel):
                    continue
                mesh = self.meshes[m]
                if shading == "phong" and self.texture is None:
                    shade_into(out, pixels[sel], self.plans[m], self.light_info,
                               [w[sel] for w in wi], p[sel] if len(p) else p,
                               nn[sel] if len(nn) else nn, wo[sel], up)
                    continue

                def radiance(plan):
                    if shading == "phong":
                        return shade_local(plan, p[sel], nn[sel], wo[sel], up)
                    return shade_fragments(shading, mesh, plan, cam,
                                           face[sel] - self.face_offset[m],
                                           None if bary is None else bary[sel])
                if self.texture is None:
                    value = radiance(self.plans[m])
                else:
                    l0, l1 = (radiance(plan) for plan in self.texture_plans[m])
                    f = np.ascontiguousarray(face[sel] - self.face_offset[m])
                    uv = np.empty((len(f), 2))
                    interpolate_kernel(mesh.uv, mesh.faces, f, np.ascontiguousarray(bary[sel]),
                                       uv)
                    value = l0 + self.texture.sample(uv) * (l1 - l0)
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


def rasterize(scene, shading="phong", *, tessellation=None, samples=None, cull=True,
              meshes=None, texture=None):
    """Rasterize a scene: its meshes and its spheres tessellated as UV spheres.

    Parameters
    ----------
    scene : brdfviz.scene.Scene
    shading : {"phong", "gouraud", "flat"}, optional
        Per pixel (default), per vertex or per triangle (:mod:`brdfviz.raster.shade`).
    tessellation : int, optional
        UV-sphere segments of the scene's spheres (default 64).
    samples : int, optional
        k x k samples per pixel (default the scene's).
    cull : bool, optional
        Back-face culling (default True).
    meshes : sequence of (Mesh, BRDF), optional
        Draw these instead of the scene's objects.
    texture : brdfviz.raster.texture.Texture or path, optional
        A UV-mapped image as spatially varying kd / reflectance (and ka); e.g.
        ``brdfviz.raster.texture.CHECKER_PATH``.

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
