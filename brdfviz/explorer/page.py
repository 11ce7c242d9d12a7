"""The explorer's page: a drawer of controls (material A, material B, light, views) beside the
views (the 3D lobe, the polar plot, the exact and the tessellated lit sphere, the θh/θd
slices, the albedo curve), built with trame-vuetify's Vuetify 3 components.

A material's controls are data (the list :func:`brdfviz.explorer.controls.controls` makes,
in the state as ``ctl_a`` / ``ctl_b``), drawn by one template, so changing the model redraws
its controls without rebuilding the page. Elements that tests and scripts look for have
ids: ``view-<name>`` for each view, ``read-<a|b>-<quantity>`` for the numbers shown.
"""

__all__ = ["build"]


def _material_panel(v3, html, ex, key):
    """The model menu, the parameter controls, the messages and the table loader of
    material ``key``."""
    on_control, on_component = ex.on_control, ex.on_component
    with html.Div(classes="pa-2"):
        with html.Div(v_for=f"c in ctl_{key}", key="c.path", classes="mb-1"):
            with html.Div(v_if="c.type === 'header'",
                          classes="d-flex align-center mt-3 text-subtitle-2"):
                html.Span("{{ c.label }}")
                v3.VSpacer()
                v3.VBtn("remove", v_if="c.removable", size="x-small", variant="text",
                        click=(on_component, f"['{key}', 'remove', c.path]"))
            v3.VBtn("{{ c.label }}", v_if="c.type === 'add'", size="small", variant="tonal",
                    block=True, classes="mt-2", id=f"add-{key}",
                    click=(on_component, f"['{key}', 'add', c.path]"))
            v3.VSelect(v_if="c.type === 'select' || c.type === 'table'", label=("c.label",),
                       items=("c.items",), model_value=("c.value",), density="compact",
                       hide_details=True, variant="outlined", classes="mt-2",
                       id=(f"'{key}-' + c.path",), title=("c.doc",),
                       update_modelValue=(on_control, f"['{key}', c.path, $event]"))
            with html.Div(v_if="c.type === 'slider' || c.type === 'optional'", title=("c.doc",)):
                with html.Div(classes="d-flex align-center text-body-2 mt-1"):
                    html.Span("{{ c.label }} = ", classes="mr-1")
                    html.Span("{{ vals_" + key + "[c.path] }}", id=(f"'val-{key}-' + c.path",))
                    html.Span("{{ c.unit !== '1' && c.unit !== '-' ? ' ' + c.unit : '' }}",
                              classes="ml-1 text-medium-emphasis")
                    html.Span("{{ c.scale !== 'linear' ? '(log slider)' : '' }}",
                              classes="ml-1 text-caption text-medium-emphasis")
                    v3.VSpacer()
                    v3.VSwitch(v_if="c.type === 'optional'", model_value=("c.enabled",),
                               density="compact", hide_details=True, color="primary",
                               inset=True, id=(f"'opt-{key}-' + c.path",),
                               update_modelValue=(on_control, f"['{key}', c.path, $event]"))
                # the position is the page's own (pos_a / pos_b, set here as the slider
                # moves); the server sends it only when the controls change or a value is
                # refused, so a dragged slider never jumps back to a position already past
                v3.VSlider(v_if="c.type === 'slider' || c.enabled",
                           model_value=(f"pos_{key}[c.path]",),
                           min=("c.min",), max=("c.max",), step=("c.step",),
                           density="compact", hide_details=True, color="primary",
                           id=(f"'{key}-' + c.path",),
                           update_modelValue=f"pos_{key} = {{...pos_{key}, [c.path]: $event}}; "
                                             f"trigger('on_control', ['{key}', c.path, $event])")
            with html.Div(v_if="c.type === 'color'", classes="d-flex align-center mt-1",
                          title=("c.doc",)):
                html.Span("{{ c.label }}", classes="text-body-2 mr-2")
                html.Input(type="color", value=("c.hex",), id=(f"'{key}-' + c.path",),
                           style="width: 42px; height: 26px; border: none; padding: 0",
                           input=(on_control, f"['{key}', c.path, $event.target.value]"))
                html.Span("{{ vals_" + key + "[c.path] }}", classes="ml-2 text-caption",
                          id=(f"'val-{key}-' + c.path",))
        html.Div("{{ msg_" + key + " }}", v_if=f"msg_{key}", classes="text-caption text-error",
                 id=f"msg-{key}")
        with html.Div(classes="d-flex align-center mt-3"):
            v3.VSelect(label="load a table", items=("table_names",), v_model=("table_pick",),
                       density="compact", hide_details=True, variant="outlined",
                       id=f"table-{key}", no_data_text="no tables in the start-up directory")
            v3.VBtn("load", size="small", classes="ml-2", id=f"load-{key}",
                    disabled=("!table_pick",),
                    click=(ex.load_table, f"['{key}', table_pick]"))
        html.Div("tables from {{ table_root || '(none: start with --tables DIR)' }}",
                 classes="text-caption text-medium-emphasis mt-1")
        v3.VBtn("save material (TOML)", size="small", variant="tonal", classes="mt-3",
                block=True, id=f"save-{key}",
                click=f"utils.download('material_{key}.toml', trigger('material_toml', "
                      f"['{key}']), 'application/toml')")


def _slider(v3, html, label, name, low, high, step, unit="", ident=None):
    with html.Div(classes="mt-1"):
        html.Div(f"{label} = {{{{ {name} }}}} {unit}", classes="text-body-2",
                 id=f"val-{ident or name}")
        v3.VSlider(v_model=(name,), min=low, max=high, step=step, density="compact",
                   hide_details=True, color="primary", id=ident or name)


def _light_panel(v3, html, ex):
    with html.Div(classes="pa-2"):
        html.Div("Lobe, polar plot and albedo: light direction", classes="text-subtitle-2")
        _slider(v3, html, "θi", "theta_i", 0, 90, 0.5, "°")
        _slider(v3, html, "φi", "phi_i", 0, 360, 1, "°")
        v3.VSwitch(v_model=("lobe_log",), label="log scale: log10(1 + value)",
                   density="compact", hide_details=True, color="primary", id="lobe_log")
        v3.VSwitch(v_model=("lobe_cos",), label="times cos θo (reflected radiance)",
                   density="compact", hide_details=True, color="primary", id="lobe_cos")
        _slider(v3, html, "lobe resolution", "lobe_res", 8, 128, 1, "rings")
        html.Div("Lit spheres: light (camera frame; or drag on a sphere)",
                 classes="text-subtitle-2 mt-4")
        v3.VSelect(v_model=("light_kind",), items=("light_kinds",), label="light",
                   density="compact", hide_details=True, variant="outlined", id="light_kind",
                   classes="mt-2")
        _slider(v3, html, "θ from the view axis", "light_theta", 0, 180, 0.5, "°")
        _slider(v3, html, "φ from the right", "light_phi", 0, 360, 1, "°")
        with html.Div(v_if="light_kind !== 'directional'"):
            _slider(v3, html, "distance", "light_distance", 1.1, 20, 0.1, "m")
        with html.Div(v_if="light_kind === 'spot'"):
            _slider(v3, html, "cone θmax", "light_cone", 1, 90, 0.5, "°")
            _slider(v3, html, "exponent f", "light_exponent", 0, 1000, 0.5)
        _slider(v3, html, "exposure", "exposure", -8, 8, 0.25, "EV")
        html.Div("Tessellated sphere", classes="text-subtitle-2 mt-4")
        v3.VSelect(v_model=("shading",), items=("shadings",), label="shading",
                   density="compact", hide_details=True, variant="outlined", id="shading",
                   classes="mt-2")
        _slider(v3, html, "tessellation", "tessellation", 3, 256, 1, "segments")
        html.Div("θh/θd slices", classes="text-subtitle-2 mt-4")
        _slider(v3, html, "φd", "phi_d", 0, 180, 1, "°")


def _card(v3, html, title, view, **extra):
    """A card holding a view, with a button saving it as PNG."""
    card = v3.VCard(classes="ma-2", elevation=1, **extra)
    with card:
        with v3.VCardTitle(classes="d-flex align-center text-subtitle-1"):
            html.Span(title)
            v3.VSpacer()
            v3.VBtn("PNG", size="x-small", variant="tonal", id=f"png-{view}",
                    click=f"utils.download('{view}.png', trigger('view_png', ['{view}']), "
                          f"'image/png')")
    return card


def _image(html, view, **extra):
    html.Img(src=(f"img_{view}",), id=f"view-{view}", draggable="false",
             style="display: block", **{"data-ver": (f"ver.{view} || 0",)}, **extra)


def _readout(html, key):
    with html.Div(classes="text-caption px-3 pb-2"):
        with html.Div():
            html.Span("f_r(ωi, mirror) = ")
            html.Span("{{ read_" + key + ".f_mirror }}", id=f"read-{key}-f")
        with html.Div():
            html.Span("albedo ρ(θi) = ")
            html.Span("{{ read_" + key + ".albedo }}", id=f"read-{key}-albedo")
        with html.Div():
            html.Span("sphere: max radiance ")
            html.Span("{{ max_sphere_" + key + " }}", id=f"read-{key}-max")


def build(ex):
    """The page of the explorer ``ex``: ``(layout, lobe_view)``."""
    from trame.ui.vuetify3 import SinglePageWithDrawerLayout
    from trame.widgets import html, vuetify3 as v3, vtk as vtkw
    server = ex.server
    for name in ("material_toml", "view_png", "on_control", "on_component", "load_table",
                 "reset_lobe_camera"):
        server.trigger(name)(getattr(ex, name))
    drag = ("($event.buttons & 1) && (light_drag = [$event.offsetX / $event.target.clientWidth,"
            " $event.offsetY / $event.target.clientHeight])")
    with SinglePageWithDrawerLayout(server, full_height=True) as layout:
        layout.title.set_text("brdfviz explore")
        layout.footer.hide()
        with layout.toolbar:
            v3.VSpacer()
            html.Div("{{ notice }}", classes="text-body-2 text-error mr-4", id="notice")
            v3.VSwitch(v_model=("compare",), label="compare with material B",
                       density="compact", hide_details=True, color="primary", id="compare",
                       classes="mr-4 flex-grow-0")
        with layout.drawer as drawer:
            drawer.width = 400
            with v3.VTabs(v_model=("tab",), density="compact", grow=True):
                v3.VTab("material A", value="a", id="tab-a", classes="text-none px-1")
                v3.VTab("material B", value="b", id="tab-b", classes="text-none px-1")
                v3.VTab("light, views", value="light", id="tab-light",
                        classes="text-none px-1")
            with v3.VWindow(v_model=("tab",)):
                with v3.VWindowItem(value="a"):
                    html.Div("{{ label_a }}", classes="px-2 pt-2 text-caption", id="label-a")
                    _material_panel(v3, html, ex, "a")
                with v3.VWindowItem(value="b"):
                    html.Div("{{ label_b }}", classes="px-2 pt-2 text-caption", id="label-b")
                    html.Div("shown with material A when 'compare' is on", v_if="!compare",
                             classes="px-2 text-caption text-medium-emphasis")
                    _material_panel(v3, html, ex, "b")
                with v3.VWindowItem(value="light"):
                    _light_panel(v3, html, ex)
        with layout.content:
            with html.Div(classes="d-flex flex-wrap pa-1"):
                with _card(v3, html, "3D lobe (drag to turn)", "lobe"):
                    with html.Div(style="width: 560px; height: 440px", id="view-lobe",
                                  **{"data-ver": ("ver.lobe || 0",)}):
                        lobe_view = vtkw.VtkRemoteView(ex._lobe.render_window, ref="lobe",
                                                       interactive_ratio=1, still_quality=92,
                                                       interactive_quality=80)
                    with html.Div(classes="text-caption px-3 pb-2 d-flex align-center"):
                        html.Div("{{ (lobe_info || []).join('; ') }}", id="read-lobe")
                        v3.VSpacer()
                        v3.VBtn("reset view", size="x-small", variant="text", id="lobe-reset",
                                click=ex.reset_lobe_camera)
                with _card(v3, html, "polar plot, plane of incidence", "polar"):
                    _image(html, "polar")
                with _card(v3, html, "lit sphere A (drag to move the light)", "sphere_a"):
                    _image(html, "sphere_a", mousedown=drag, mousemove=drag)
                    _readout(html, "a")
                with _card(v3, html, "tessellated sphere A: {{ {flat: 'flat', gouraud: "
                                     "'Gouraud', phong: 'per-pixel'}[shading] }} shading, "
                                     "{{ tessellation }} segments", "raster"):
                    _image(html, "raster", mousedown=drag, mousemove=drag)
                with _card(v3, html, "lit sphere B", "sphere_b", v_if="compare"):
                    _image(html, "sphere_b", mousedown=drag, mousemove=drag)
                    _readout(html, "b")
                with _card(v3, html, "θh/θd slice A", "slice_a"):
                    _image(html, "slice_a")
                with _card(v3, html, "θh/θd slice B", "slice_b", v_if="compare"):
                    _image(html, "slice_b")
                with _card(v3, html, "directional albedo", "albedo"):
                    _image(html, "albedo")
    return layout, lobe_view
