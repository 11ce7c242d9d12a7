"""The explorer's 3D lobe: the picture of :class:`brdfviz.plots.lobe.LobeFigure` (the lobe
coloured by f_r with a colour bar, or several lobes in distinct colours with a legend; arrows
for the normal, the light and the mirror direction; the ground disc and the plane of
incidence), kept in one off-screen VTK window whose actors are updated in place.

``LobeFigure.update`` adds every actor anew, and pyvista renders once per actor added: about
ten renders and 0.4 s per change here, too slow for a slider. :class:`LiveLobe` builds its
actors once and then only moves data: the lobe's points, normals and values (the grid stays
the same while the resolution does), the arrows, disc and plane through their transforms, the
labels and the title through their text. One render follows, done by whoever shows the window
(the web view pushes the image it renders; :meth:`LiveLobe.screenshot` renders for a PNG).

The camera is :func:`brdfviz.plots.lobe.camera_for` (the plane of incidence face on, the light
on the right) until the user turns the view; from then on each update keeps the direction the
user looks from and only refits the distance to the new lobe, until :meth:`reset_camera`.
"""

import functools
import math

import numpy as np

from ..plots.lobe import (ARROW_COLORS, BACKGROUND, CMAP, FONT, LOBE_COLORS, VIEW_ANGLE_DEG,
                          LobeFigure, camera_for, value_title)

__all__ = ["LiveLobe", "live_lobe_mesh", "vertex_normals", "frame_matrix"]


@functools.lru_cache(maxsize=4)
def _grid(resolution):
    from ..plots.lobe import lobe_grid
    wo, faces = lobe_grid(resolution)
    wo.flags.writeable = faces.flags.writeable = False
    return wo, faces


def live_lobe_mesh(brdf, theta_i, phi_i=0.0, *, resolution=64, cos=False, log=False):
    """:func:`brdfviz.plots.lobe.lobe_mesh` (the mean of the channels) for a slider: the grid
    kept per resolution (8-16 ms to make at 64 rings) and f_r from the model's kernel
    (``brdf.f``; 0.5 ms at 64 rings where the numpy reference takes 15-25 ms, with the same
    values for data/materials/plastic). Call it where the explorer runs numba (its fast
    lane)."""
    from ..errors import InputError
    from ..plots.lobe import (LobeMesh, check_lobe_resolution, incident_direction,
                              is_isotropic, reduce_channels)
    wi = incident_direction(theta_i, phi_i)
    wo, faces = _grid(check_lobe_resolution(resolution, brdf.channels))
    f = np.asarray(brdf.f(wi, wo), dtype=np.float64)
    if not np.all(np.isfinite(f)):
        raise InputError(f"{brdf.name}: f_r is not finite for some directions at θi = "
                         f"{theta_i:g}°")
    value = reduce_channels(f) * (wo[:, 2] if cos else 1.0)
    if log:
        value = np.log10(1.0 + value)
    return LobeMesh(points=value[:, None] * wo, faces=faces, wo=wo, f=f, value=value, wi=wi,
                    cos=bool(cos), log=bool(log), channel="mean",
                    isotropic=is_isotropic(brdf))


def vertex_normals(points, faces):
    """Unit vertex normals (V, 3): the area-weighted sum of the adjacent faces' normals; (0, 0,
    1) where every adjacent face has zero area (the lobe collapses to the origin at the
    horizon, where f_r = 0)."""
    a, b, c = (points[faces[:, k]] for k in range(3))
    fn = np.cross(b - a, c - a)                          # twice the area times the unit normal
    corners = faces.ravel()                              # each face's normal to its 3 corners
    n = np.stack([np.bincount(corners, weights=np.repeat(fn[:, j], 3), minlength=len(points))
                  for j in range(3)], axis=1)
    length = np.sqrt(np.einsum("ij,ij->i", n, n))
    flat = length <= 1e-300
    n[flat] = (0.0, 0.0, 1.0)
    length[flat] = 1.0
    return n / length[:, None]


def frame_matrix(direction, length, origin=(0.0, 0.0, 0.0)):
    """A 4x4 matrix taking +x to ``direction`` (unit) scaled by ``length`` (a uniform scale),
    moved to ``origin``: how the unit arrow along +x is placed."""
    d = np.asarray(direction, dtype=np.float64)
    helper = np.array([0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    y = np.cross(helper, d)
    y /= np.linalg.norm(y)
    z = np.cross(d, y)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = d * length, y * length, z * length
    m[:3, 3] = origin
    return m


class LiveLobe:
    """One or more lobes (:class:`brdfviz.plots.lobe.LobeMesh`) in an off-screen window.

    Parameters
    ----------
    size : (int, int)
        Width and height of the window in pixels (the web view resizes it to fit the page).
    """

    def __init__(self, size=(560, 440)):
        from ..plots.vtk import import_pyvista
        self.pv = pv = import_pyvista()
        pl = pv.Plotter(off_screen=True, window_size=list(size))
        pl.set_background(BACKGROUND)
        pl.disable_anti_aliasing()
        self.plotter = pl
        self._key = None                # (number of lobes, vertices): the actors' layout
        self._lobes = []
        self._texts = []
        self._camera_set = None         # the last camera this class placed
        self._user_view = False
        self._arrows = {}
        for key in ("normal", "light", "mirror"):
            arrow = pv.Arrow(start=(0, 0, 0), direction=(1, 0, 0), scale=1.0, tip_length=0.12,
                             tip_radius=0.035, shaft_radius=0.012 if key != "mirror" else 0.007)
            actor = pl.add_mesh(arrow, color=ARROW_COLORS[key], smooth_shading=True,
                                reset_camera=False, render=False)
            self._arrows[key] = actor
        disc = pv.Disc(center=(0, 0, 0), inner=0, outer=1, normal=(0, 0, 1), r_res=1, c_res=120)
        self._ground = pl.add_mesh(disc, color="#d9d9d9", ambient=0.3, reset_camera=False,
                                   render=False)
        line = pv.Line((-1.0, 0, 0), (1.0, 0, 0))
        self._plane = pl.add_mesh(line, color="#999999", line_width=1, reset_camera=False,
                                  render=False)
        from vtkmodules.vtkRenderingCore import vtkTextActor
        self._tips = {}
        for key, text in (("normal", "n"), ("light", "light"), ("mirror", "mirror")):
            tip = vtkTextActor()            # 2D text placed at a 3D point: cheaper to draw
            tip.SetInput(text)              # than a billboard (10 ms a frame here)
            tip.GetPositionCoordinate().SetCoordinateSystemToWorld()
            prop = tip.GetTextProperty()
            prop.SetColor(0, 0, 0)
            prop.SetFontSize(15)
            prop.SetJustificationToCentered()
            prop.SetVerticalJustificationToCentered()
            if FONT:
                prop.SetFontFamily(4)               # VTK_FONT_FILE
                prop.SetFontFile(FONT)
            pl.renderer.AddActor(tip)
            self._tips[key] = tip
        # a text actor, not pyvista's corner annotation, which fits its font anew each frame
        # (10 ms a frame here)
        self._title = pl.add_text(" ", position=(6, 6), font_size=9, color="black",
                                  font_file=FONT, render=False)
        self._title.GetPositionCoordinate().SetCoordinateSystemToNormalizedViewport()
        self._title.GetPositionCoordinate().SetValue(0.01, 0.985)
        self._title.GetTextProperty().SetVerticalJustificationToTop()
        self._title.GetTextProperty().SetFontSize(12)

    # -- contents ---------------------------------------------------------------------------
    def update(self, meshes, labels, phi_i=0.0, title=None, normals=None):
        """Show ``meshes`` (all for one light direction) with their ``labels``; ``phi_i`` in
        degrees places the camera; ``normals``: each mesh's :func:`vertex_normals` if already
        computed (the explorer does it on a worker thread). Returns the largest radius shown."""
        meshes = list(meshes)
        if normals is None:
            normals = [vertex_normals(m.points, m.faces) for m in meshes]
        key = (len(meshes), len(meshes[0].points))
        if key != self._key:
            self._rebuild(meshes, labels)
        scale = max(float(np.max(m.value, initial=0.0)) for m in meshes)
        scale = scale if scale > 0 else 1.0
        for slot, m, n in zip(self._lobes, meshes, normals):
            # into the arrays VTK already has (the grid, and so the faces, are the same)
            for view, data, array in ((slot["points"], m.points, slot["poly"].GetPoints()),
                                      (slot["value"], m.value, slot["value_array"]),
                                      (slot["normals"], n, slot["normals_array"])):
                view[...] = data
                array.Modified()                # (and so the mesh's time of change)
        if len(meshes) == 1:
            self._lobes[0]["actor"].mapper.scalar_range = (0.0, scale)
            q = "f_r cos θo" if meshes[0].cos else "f_r"
            self._bar_title.SetInput(f"log10(1 + {q})\n{q} in 1/sr" if meshes[0].log
                                     else f"{q}\nin 1/sr")
        for text, label in zip(self._texts, labels):
            text.SetInput(f"— {label if len(label) <= 48 else label[:47] + '…'}")
        self._place(meshes, scale, float(phi_i), labels, title)
        return scale

    def _rebuild(self, meshes, labels):
        pl, pv = self.plotter, self.pv
        for slot in self._lobes:
            pl.remove_actor(slot["actor"], render=False)
        for actor in self._texts:
            pl.remove_actor(actor, render=False)
        pl.remove_scalar_bar() if pl.scalar_bars else None
        if getattr(self, "_bar_title", None) is not None:
            pl.remove_actor(self._bar_title, render=False)
            self._bar_title = None
        self._lobes, self._texts = [], []
        w, h = pl.window_size
        for k, m in enumerate(meshes):
            faces = np.hstack([np.full((len(m.faces), 1), 3, np.int64), m.faces]).ravel()
            poly = pv.PolyData(np.ascontiguousarray(m.points), faces)
            poly.point_data["value"] = m.value
            if len(meshes) == 1:
                actor = pl.add_mesh(poly, scalars="value", cmap=CMAP, clim=[0.0, 1.0],
                                    specular=0.2, show_scalar_bar=True, reset_camera=False,
                                    render=False, scalar_bar_args={
                                        "title": "", "vertical": True, "position_x": 0.87,
                                        "position_y": 0.1, "width": 0.055, "height": 0.68,
                                        "color": "black", "fmt": "%.3g", "n_labels": 6,
                                        "unique_bar": True, "label_font_size": 12})
                self._bar_title = pl.add_text(" ", position=(w - 6, 0.80 * h), font_size=9,
                                              color="black", font_file=FONT, render=False)
                self._bar_title.GetTextProperty().SetJustificationToRight()
                self._bar_title.GetTextProperty().SetFontSize(12)
            else:
                color = LOBE_COLORS[k % len(LOBE_COLORS)]
                actor = pl.add_mesh(poly, color=color, opacity=0.55, specular=0.2,
                                    reset_camera=False, render=False)
                text = pl.add_text(" ", position=(12, h - 60 - 18 * k), font_size=8,
                                   color=color, font_file=FONT, render=False)
                text.GetTextProperty().SetFontSize(13)
                self._texts.append(text)
            actor.prop.interpolation = "gouraud"
            poly.point_data.set_array(vertex_normals(m.points, m.faces), "Normals")
            poly.point_data.active_normals_name = "Normals"
            pd = poly.GetPointData()
            self._lobes.append({"poly": poly, "actor": actor, "points": poly.points,
                                "value": poly.point_data["value"],
                                "value_array": pd.GetArray("value"),
                                "normals": poly.point_data["Normals"],
                                "normals_array": pd.GetArray("Normals")})
        if len(meshes) > 1:
            pl.enable_depth_peeling()
        else:
            pl.disable_depth_peeling()
        self._key = (len(meshes), len(meshes[0].points))

    def _place(self, meshes, s, phi_i, labels, title):
        wi = np.asarray(meshes[0].wi, dtype=np.float64)
        mirror = np.array([-wi[0], -wi[1], wi[2]])
        length = 1.2 * s
        tips = []
        for key, d in (("normal", np.array([0.0, 0.0, 1.0])), ("light", wi), ("mirror", mirror)):
            self._arrows[key].user_matrix = frame_matrix(d, length)
            tip = 1.07 * length * d
            self._tips[key].GetPositionCoordinate().SetValue(*tip)
            tips.append(tip)
        pts = np.concatenate([m.points for m in meshes])
        reach = max(float(np.hypot(pts[:, 0], pts[:, 1]).max(initial=0.0)), 1e-300)
        radius = max(1.1 * reach, 0.9 * length)
        disc = np.diag([radius, radius, 1.0, 1.0])
        disc[2, 3] = -1e-3 * s
        self._ground.user_matrix = disc
        u = np.array([math.cos(math.radians(phi_i)), math.sin(math.radians(phi_i)), 0.0])
        self._plane.user_matrix = frame_matrix(u, radius, (0.0, 0.0, 1e-4 * s))
        m = meshes[0]
        theta = math.degrees(math.atan2(math.hypot(wi[0], wi[1]), wi[2]))
        head = title or (labels[0] if len(meshes) == 1 else f"{len(meshes)} lobes")
        quantity = value_title(m.cos, m.log, m.channel, m.f.shape[-1])
        self._title.SetInput(f"{head}\nradius: {quantity}; light at θi = {theta:.4g}°, "
                             f"φi = {phi_i:.4g}°")
        corners = np.concatenate([pts, np.array(tips), [[radius, 0, 0], [-radius, 0, 0],
                                                        [0, radius, 0], [0, -radius, 0]]])
        w, h = self.plotter.window_size
        pos, focal, up = camera_for(corners, phi_i, aspect=w / max(h, 1))
        cam = self.plotter.camera
        if self._camera_set is not None and not self._user_view:
            self._user_view = not np.allclose(cam.position, self._camera_set[0], rtol=1e-6,
                                              atol=1e-9 * s)
        if self._user_view:                     # keep the user's direction, refit the distance
            old_pos, old_focal = np.array(cam.position), np.array(cam.focal_point)
            d = old_pos - old_focal
            d /= np.linalg.norm(d)
            dist = float(np.linalg.norm(np.array(pos) - np.array(focal)))
            pos, up = tuple(np.array(focal) + dist * d), tuple(cam.up)
        # VTK's own setters: pyvista's refit the clipping range after each of them
        cam.SetViewAngle(VIEW_ANGLE_DEG)
        cam.SetPosition(*pos)
        cam.SetFocalPoint(*focal)
        cam.SetViewUp(*up)
        self.plotter.renderer.camera_set = True
        self.plotter.renderer.ResetCameraClippingRange()
        self._camera_set = (np.array(cam.GetPosition()),)

    def reset_camera(self):
        """Go back to the deterministic camera at the next :meth:`update`."""
        self._user_view = False
        self._camera_set = None

    # -- output -----------------------------------------------------------------------------
    @property
    def render_window(self):
        return self.plotter.render_window

    def frame(self):
        """Render now and read the picture back, (H, W, 3) uint8, row 0 at the top (what
        :meth:`screenshot` gives, without pyvista's second render and image filter)."""
        from vtkmodules.util.numpy_support import vtk_to_numpy
        from vtkmodules.vtkCommonCore import vtkUnsignedCharArray
        window = self.render_window
        window.Render()
        w, h = window.GetSize()
        pixels = vtkUnsignedCharArray()
        window.GetPixelData(0, 0, w - 1, h - 1, 0, pixels, 0)     # the back buffer
        return np.ascontiguousarray(vtk_to_numpy(pixels).reshape(h, w, 3)[::-1])

    # the picture (H, W, 3) uint8 and closing, as LobeFigure's (both only use self.plotter)
    screenshot = LobeFigure.screenshot
    close = LobeFigure.close
