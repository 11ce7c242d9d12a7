"""brdfviz.export and ``brdfviz export``: materials for Mitsuba 3 and pbrt-v4.

Mitsuba 3 (a test extra, ``scalar_rgb``) checks the exports for real: every exported BSDF is
evaluated on direction pairs with ``bsdf.eval`` (which returns f_r cos θ of its ``wo``
argument: we pass our wi there, so the peer value is our ``f_cos(wi, wo)``), and whole scenes
are rendered and held against ``render_sphere`` pixel by pixel.

pbrt-v4 cannot be installed here, so its text is checked against pbrt-v4's syntax and
parameter names: the statement grammar of its parser (``src/pbrt/parser.cpp``: a directive,
a quoted type, then ``"type name" value`` or ``"type name" [values]``, ``true``/``false``
bare, ``#`` comments) and the names, types and ranges each material's ``Create`` reads
(``src/pbrt/materials.cpp``, ``src/pbrt/paramdict.cpp``: an ``rgb`` albedo in [0, 1], an
unbounded ``rgb`` for eta and k), as the file format documentation
(https://pbrt.org/fileformat-v4.html, "Materials") lists them.
"""

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from brdfviz import make_brdf
from brdfviz.brdf import brdf_from_dict
from brdfviz.brdf.facets import fresnel_conductor, fresnel_schlick, g1_over_cos_ggx
from brdfviz.errors import ParameterError
from brdfviz.export import (export_format, export_material, lobes, mitsuba_scene_xml,
                            pbrt_masking_excess, schlick_as_fresnel)
from conftest import assert_one_line_error, directions, ok, run

MATERIALS = Path(__file__).resolve().parents[1] / "data" / "materials"

PLASTIC = {"model": "sum", "components": [
    {"model": "lambert", "reflectance": [0.6, 0.08, 0.05]},
    {"model": "cook-torrance", "alpha": 0.15, "fresnel": "dielectric", "eta": 1.5}]}
GOLD = {"model": "cook-torrance", "alpha": 0.2, "fresnel": "conductor",
        "eta": [0.143, 0.375, 1.442], "k": [3.98, 2.39, 1.60]}
BRUSHED = {"model": "cook-torrance", "alpha_x": 0.05, "alpha_y": 0.35, "fresnel": "conductor",
           "eta": [0.2, 0.9, 1.1], "k": [3.9, 2.4, 2.2], "reflectance": 0.05}

#: every model Mitsuba 3 has exactly, with what it becomes
EXACT_MITSUBA = {
    "lambert": ({"model": "lambert", "reflectance": [0.6, 0.3, 0.1]}, "diffuse"),
    "oren-nayar sigma=0": ({"model": "oren-nayar", "sigma": 0, "reflectance": 0.4}, "diffuse"),
    "gold": (GOLD, "roughconductor"),
    "F none": ({"model": "cook-torrance", "alpha": 0.1}, "roughconductor"),
    "dielectric 1.5": ({"model": "cook-torrance", "alpha": 0.3, "fresnel": "dielectric",
                        "eta": 1.5}, "roughconductor"),
    "dielectric 0.7": ({"model": "cook-torrance", "alpha": 0.3, "fresnel": "dielectric",
                        "eta": 0.7}, "roughconductor"),
    "anisotropic": ({**BRUSHED, "reflectance": 0.0}, "roughconductor"),
    "with diffuse": (BRUSHED, "blendbsdf"),
    "plastic": (PLASTIC, "blendbsdf"),
    "three lobes": ({"model": "sum", "components": [
        {"model": "lambert", "reflectance": 0.3},
        {"model": "cook-torrance", "alpha": 0.05, "fresnel": "dielectric", "eta": 1.5},
        {"model": "cook-torrance", "alpha": 0.5, "fresnel": "conductor", "eta": 0.2, "k": 3,
         "reflectance": [0.1, 0.2, 0.0]}]}, "blendbsdf"),
}


def model(d):
    return brdf_from_dict(d, "test")


def pairs(n=120, seed=3):
    rng = np.random.default_rng(seed)
    wi, wo = directions(rng, 4 * n), directions(rng, 4 * n)
    keep = (wi[:, 2] > 0.05) & (wo[:, 2] > 0.05)   # float32 rounding in the peer at grazing
    return wi[keep][:n], wo[keep][:n]


# -- the lobes ---------------------------------------------------------------------------------

class TestLobes:
    def test_value(self):
        rho, spec = lobes(model(EXACT_MITSUBA["three lobes"][0]))
        np.testing.assert_allclose(rho, [0.4, 0.5, 0.3])
        assert [(s.alpha_x, s.fresnel) for s in spec] == [(0.05, "dielectric"), (0.5, "conductor")]

    def test_anisotropic(self):
        (s,) = lobes(model(BRUSHED))[1]
        assert (s.alpha_x, s.alpha_y) == (0.05, 0.35)

    @pytest.mark.parametrize("name, reason", [
        ("phong", "per unit light radiance"), ("blinn-phong", "per unit light radiance"),
        ("phong-normalized", "no Phong lobe"), ("blinn-phong-normalized", "no Blinn-Phong"),
        ("ward", "no Ward lobe"), ("oren-nayar", "no Oren-Nayar")])
    def test_no_equivalent(self, name, reason):
        for to in ("mitsuba", "pbrt"):
            with pytest.raises(ParameterError, match=reason) as e:
                export_material(make_brdf(name), to)
            assert "\n" not in str(e.value) and name in str(e.value)

    def test_component_named(self):
        spec = {"model": "sum", "components": [{"model": "lambert", "reflectance": 0.1}, {"model": "ward"}]}
        with pytest.raises(ParameterError, match="sum: its ward component"):
            export_material(model(spec), "mitsuba")

    def test_tabulated(self, tmp_path):
        from brdfviz.gonio.instrument import Instrument
        from brdfviz.gonio.measure import measure
        from brdfviz.tables import write_table
        path = tmp_path / "t.csv"
        write_table(measure(make_brdf("lambert"), Instrument(dims=(4, 4, 8))), path)
        with pytest.raises(ParameterError, match="RGL format"):
            export_material(make_brdf("tabulated", path=str(path)), "mitsuba")

    def test_bad_renderer(self):
        with pytest.raises(ParameterError, match="mitsuba, pbrt"):
            export_material(make_brdf("lambert"), "blender")


# -- Mitsuba 3, for real ----------------------------------------------------------------------

@pytest.fixture(scope="module")
def mi():
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    return mi


def peer_eval(mi, bsdf, wi, wo):
    ctx, out = mi.BSDFContext(), []
    for a, b in zip(wi, wo):
        si = mi.SurfaceInteraction3f()
        si.wi = mi.Vector3f(*b)
        out.append(list(bsdf.eval(ctx, si, mi.Vector3f(*a))))
    return np.array(out)


def assert_close_f32(ours, peer, rtol=2e-5):
    big = ours > 1e-3 * ours.max()
    np.testing.assert_allclose(peer[big], ours[big], rtol=rtol)
    np.testing.assert_allclose(peer[~big], ours[~big], atol=2e-6 * ours.max())


class TestMitsubaPairs:
    """Each exported BSDF, as a dict, as XML and as Python text, against f_r cos θi."""

    @pytest.mark.parametrize("name", list(EXACT_MITSUBA))
    def test_exact(self, mi, name):
        spec, plugin = EXACT_MITSUBA[name]
        brdf, (wi, wo) = model(spec), pairs()
        out = export_material(brdf, "mitsuba")
        assert out.exact and out.mitsuba["type"] == plugin
        ours = brdf.f_cos(wi, wo)
        peer = peer_eval(mi, mi.load_dict(out.mitsuba), wi, wo)
        assert_close_f32(ours, peer)
        from_xml = mi.load_string(out.xml.replace("<bsdf ", '<bsdf version="3.0.0" ', 1))
        np.testing.assert_array_equal(peer_eval(mi, from_xml, wi, wo), peer)
        namespace = {}
        exec(out.python, namespace)
        assert namespace["bsdf"] == out.mitsuba
        assert json.loads(out.text("json")) == out.mitsuba

    def test_beckmann(self, mi):
        """Mitsuba's Beckmann G1 is Walter's rational approximation: 0.32 % per direction."""
        brdf, (wi, wo) = model({"model": "cook-torrance", "distribution": "beckmann",
                                "alpha": 0.25, "fresnel": "conductor", "eta": 0.2, "k": 3}), pairs()
        out = export_material(brdf, "mitsuba")
        assert out.exact and any("rational" in n for n in out.notes)
        ours, peer = brdf.f_cos(wi, wo), peer_eval(mi, mi.load_dict(out.mitsuba), wi, wo)
        big = ours > 1e-3 * ours.max()
        assert np.max(np.abs(peer[big] / ours[big] - 1)) < 2 * 0.0032 + 1e-4

    def test_schlick(self, mi):
        """Schlick's F is refused, then written as the fitted exact F, which Mitsuba evaluates
        as our conductor of that (η, k) does; the stated bound holds for the f_r too."""
        brdf = make_brdf("cook-torrance", alpha=0.2, fresnel="schlick", f0=[0.04, 0.5, 0.9])
        with pytest.raises(ParameterError, match="no exact Mitsuba 3 .*--approximate"):
            export_material(brdf, "mitsuba")
        out = export_material(brdf, "mitsuba", approximate=True)
        assert not out.exact and any("Schlick" in n for n in out.notes)
        eta, k, worst = schlick_as_fresnel([0.04, 0.5, 0.9])
        wi, wo = pairs()
        peer = peer_eval(mi, mi.load_dict(out.mitsuba), wi, wo)
        same = make_brdf("cook-torrance", alpha=0.2, fresnel="conductor", eta=eta, k=k)
        assert_close_f32(same.f_cos(wi, wo), peer, rtol=1e-4)
        white = make_brdf("cook-torrance", alpha=0.2).f_cos(wi, wo)       # F = 1: D G / 4 cos
        assert np.all(np.abs(peer - brdf.f_cos(wi, wo)) <= worst * white + 1e-6)

    def test_sum_needs_weight(self):
        spec = {"model": "sum", "components": [{"model": "lambert", "reflectance": 1.0},
                                               {"model": "cook-torrance"}]}
        with pytest.raises(ParameterError, match="no weight for the specular lobe"):
            export_material(model(spec), "mitsuba")

    def test_diffuse_above_one(self):
        spec = {"model": "sum", "components": [{"model": "lambert", "reflectance": 0.7}] * 2}
        with pytest.warns(Warning):
            m = model(spec)
        with pytest.raises(ParameterError, match="1.4 > 1"):
            export_material(m, "mitsuba")


class TestPrincipled:
    """Mitsuba 3's principled: a near equivalent, exported only with approximate=True."""

    def test_exact_refused_pbrt_has_none(self):
        with pytest.raises(ParameterError, match="--approximate") as e:
            export_material(make_brdf("principled"), "mitsuba")
        assert "Schlick" in str(e.value) and "\n" not in str(e.value)
        with pytest.raises(ParameterError, match="pbrt-v4 has none"):
            export_material(make_brdf("principled"), "pbrt")
        inside = {"model": "sum", "components": [{"model": "lambert", "reflectance": 0.1},
                                                 {"model": "principled"}]}
        with pytest.raises(ParameterError, match="not inside a sum"):
            export_material(model(inside), "mitsuba", approximate=True)

    def test_every_parameter_carried(self):
        brdf = make_brdf("principled", base_color=[0.9, 0.2, 0.05], metallic=0.4,
                         subsurface=0.7, roughness=0.3, specular_tint=0.6, anisotropic=0.8,
                         sheen=1.0, sheen_tint=0.3, clearcoat=0.5, clearcoat_gloss=0.2)
        d = export_material(brdf, "mitsuba", approximate=True).mitsuba
        assert d["base_color"] == {"type": "rgb", "value": [0.9, 0.2, 0.05]}
        assert (d["spec_trans"], d["flatness"], d["spec_tint"], d["metallic"]) == \
            (0.0, 0.7, 0.6, 0.4)
        assert len(d) == 2 + len(brdf.PARAMS)      # type, spec_trans and one per parameter

    @pytest.mark.parametrize("roughness, anisotropic", [(0.3, 0.0), (0.6, 0.9)])
    def test_metallic_lobe_agrees(self, mi, roughness, anisotropic):
        """Where the formulations agree (metallic = 1: GGX with Schlick on the base colour)."""
        brdf = make_brdf("principled", base_color=[0.9, 0.6, 0.2], metallic=1.0,
                         roughness=roughness, anisotropic=anisotropic)
        out = export_material(brdf, "mitsuba", approximate=True)
        wi, wo = pairs()
        assert_close_f32(brdf.f_cos(wi, wo), peer_eval(mi, mi.load_dict(out.mitsuba), wi, wo))


class TestSchlickAsFresnel:
    @pytest.mark.parametrize("f0", [0.02, 0.04, 0.3, 0.9, 0.99])
    def test_value(self, f0):
        """Equal at normal incidence; the stated worst difference is the largest on a finer
        grid (to its resolution), and a few hundredths at most."""
        eta, k, worst = schlick_as_fresnel([f0] * 3)
        c = np.linspace(0, 1, 20001)
        diff = np.abs(fresnel_conductor(c, eta[0], k[0]) - fresnel_schlick(c, f0))
        assert fresnel_conductor(np.array([1.0]), eta[0], k[0])[0] == pytest.approx(f0, abs=1e-9)
        assert diff.max() == pytest.approx(worst, abs=2e-4)
        assert worst < 0.035

    def test_mirror(self):
        eta, k, worst = schlick_as_fresnel([1.0, 1.0, 1.0])
        assert 1 - fresnel_conductor(np.linspace(0, 1, 100001), eta[0], k[0]).min() <= 1.0001e-4
        assert worst <= 1e-4

    def test_nan(self):
        with pytest.raises(ParameterError):
            make_brdf("cook-torrance", fresnel="schlick", f0=math.nan)


def sphere_scene(material, light, up=(0, 1, 0)):
    from brdfviz.scene_file import scene_from_dict
    return scene_from_dict({
        "camera": {"type": "perspective", "eye": [0, 0, 5], "target": [0, 0, 0], "up": list(up),
                   "fov_deg": 32.5, "width": 64, "height": 48},      # not square: fov_axis x
        "objects": [{"type": "sphere", "center": [0.1, -0.05, 0], "radius": 0.9,
                     "material": "m"}],
        "materials": {"m": material}, "lights": [light]})


class TestMitsubaRender:
    """The round trip: a scene rendered by ``render_sphere`` (8 x 8 stratified samples per
    pixel, the pixel's box) and by Mitsuba 3 from :func:`mitsuba_scene_xml` (64 stratified
    samples, box filter, direct integrator). Tolerance, as fractions of the image's peak:
    pixels whose 3 x 3 neighbourhood is on the sphere in both images within 2 %, silhouette
    pixels within 5 % (coverage of a partly covered pixel), the mean |difference| within
    0.05 %. Measured: 0.15-1.0 %, 0.04-1.6 % and at most 0.012 %; the difference is pixel
    sampling (it falls as 1/spp, to 0.2 % at 256 samples), and swapping the tangents of the
    brushed lobe makes it 86 %."""

    def render_both(self, mi, scene):
        from brdfviz.sphere import render_sphere
        ours = render_sphere(scene, samples=8)
        peer = np.array(mi.render(mi.load_string(mitsuba_scene_xml(scene, spp=64))))
        return ours, peer

    def check(self, ours, peer):
        from scipy.ndimage import minimum_filter
        assert ours.shape == peer.shape
        peak = ours.max()
        diff = np.abs(ours - peer).max(axis=-1) / peak
        interior = minimum_filter((ours.max(-1) > 0) & (peer.max(-1) > 0), size=3)
        assert interior.sum() > 500
        assert diff[interior].max() < 0.02
        assert diff[~interior].max() < 0.05
        assert diff.mean() < 5e-4

    @pytest.mark.parametrize("material, light, up", [
        (PLASTIC, {"type": "point", "position": [-3, 3, 4], "intensity": 100}, (0, 1, 0)),
        (BRUSHED, {"type": "directional", "direction": [0.5, -0.4, -1], "irradiance": 3},
         (1, 1, 0)),
        (GOLD, {"type": "spot", "position": [2, 2, 4], "direction": [-2, -2, -4],
                "intensity": 60, "cone_deg": 20, "falloff": "linear"}, (0, 1, 0))],
        ids=["plastic-point", "brushed-directional", "gold-spot"])
    def test_round_trip(self, mi, material, light, up):
        self.check(*self.render_both(mi, sphere_scene(material, light, up)))

    def test_not_exportable(self):
        from brdfviz.scene_file import scene_from_dict
        scene = scene_from_dict({"objects": [{"type": "sphere", "material": "m"}],
                                 "materials": {"m": {"model": "lambert"}},
                                 "ambient": {"color": 0.1}})
        with pytest.raises(ParameterError, match="ambient"):
            mitsuba_scene_xml(scene)
        spot = sphere_scene(GOLD, {"type": "spot", "position": [0, 0, 5], "direction": [0, 0, -1]})
        with pytest.raises(ParameterError, match="falloff"):
            mitsuba_scene_xml(spot)


# -- pbrt-v4, against its syntax and parameter names --------------------------------------------

#: pbrt-v4's materials.cpp: the parameters each material's Create reads: name -> (types, kind)
SPECTRUM = ("rgb", "spectrum", "blackbody")
PBRT_MATERIALS = {
    "diffuse": {"reflectance": (SPECTRUM, "albedo"), "displacement": (("float",), "float")},
    "conductor": {"eta": (SPECTRUM, "unbounded"), "k": (SPECTRUM, "unbounded"),
                  "reflectance": (SPECTRUM, "albedo"), "roughness": (("float",), "float"),
                  "uroughness": (("float",), "float"), "vroughness": (("float",), "float"),
                  "remaproughness": (("bool",), "bool"), "displacement": (("float",), "float")},
    "coateddiffuse": {"reflectance": (SPECTRUM, "albedo"), "roughness": (("float",), "float"),
                      "uroughness": (("float",), "float"), "vroughness": (("float",), "float"),
                      "thickness": (("float",), "float"), "eta": (("float",) + SPECTRUM, "unbounded"),
                      "maxdepth": (("integer",), "int"), "nsamples": (("integer",), "int"),
                      "g": (("float",), "float"), "albedo": (SPECTRUM, "albedo"),
                      "remaproughness": (("bool",), "bool"), "displacement": (("float",), "float")},
}
TOKEN = re.compile(r'"[^"]*"|\[|\]|[^\s\[\]"]+')


def parse_pbrt(text):
    """The one Material statement of ``text`` as (type, {name: (param type, [values])}),
    following pbrt-v4's parser; fails on anything it would reject."""
    tokens = TOKEN.findall("\n".join(line.split("#")[0] for line in text.splitlines()))
    assert tokens[0] == "Material", tokens[:1]
    kind = tokens[1]
    assert kind.startswith('"') and kind.endswith('"')
    kind, params, i = kind.strip('"'), {}, 2
    while i < len(tokens):
        decl = tokens[i].strip('"').split()
        assert tokens[i].startswith('"') and len(decl) == 2, tokens[i]
        i += 1
        if tokens[i] == "[":
            end = tokens.index("]", i)
            values, i = tokens[i + 1:end], end + 1
        else:
            values, i = [tokens[i]], i + 1
        assert decl[1] not in params, f"{decl[1]} given twice"
        params[decl[1]] = (decl[0], values)
    return kind, params


def check_pbrt(text):
    """``text`` against pbrt-v4's syntax, names, types, counts and ranges; returns the
    parameters as numbers."""
    kind, params = parse_pbrt(text)
    assert kind in PBRT_MATERIALS, kind
    known, out = PBRT_MATERIALS[kind], {}
    for name, (ptype, values) in params.items():
        assert name in known, f"{kind} has no parameter {name}"
        types, what = known[name]
        assert ptype in types, f"{name}: {ptype} is not one of {types}"
        if ptype == "bool":
            assert values in (["true"], ["false"]), values
            out[name] = values == ["true"]
            continue
        numbers = [float(v) for v in values]
        assert all(math.isfinite(x) for x in numbers)
        if ptype == "rgb":
            assert len(numbers) == 3 and min(numbers) >= 0, (name, numbers)
            if what == "albedo":
                assert max(numbers) <= 1, (name, numbers)
        else:
            assert len(numbers) == 1, (name, numbers)
        out[name] = numbers
    return kind, out


class TestPbrt:
    def test_diffuse(self):
        out = export_material(make_brdf("lambert", reflectance=[0.6, 0.3, 0.1]), "pbrt")
        assert out.exact
        kind, p = check_pbrt(out.text("pbrt"))
        assert kind == "diffuse" and p == {"reflectance": [0.6, 0.3, 0.1]}

    def test_conductor(self):
        with pytest.raises(ParameterError, match="height-correlated.*--approximate"):
            export_material(model(GOLD), "pbrt")
        out = export_material(model(GOLD), "pbrt", approximate=True)
        kind, p = check_pbrt(out.text("pbrt"))
        assert kind == "conductor" and p["remaproughness"] is False
        assert p["roughness"] == [0.2] and p["eta"] == GOLD["eta"] and p["k"] == GOLD["k"]

    def test_anisotropic(self):
        spec = {**BRUSHED, "reflectance": 0.0}
        _, p = check_pbrt(export_material(model(spec), "pbrt", approximate=True).pbrt)
        assert (p["uroughness"], p["vroughness"]) == ([0.05], [0.35]) and "roughness" not in p

    def test_dielectric_and_none(self):
        d = export_material(make_brdf("cook-torrance", fresnel="dielectric", eta=1.33), "pbrt",
                            approximate=True)
        _, p = check_pbrt(d.pbrt)
        assert p["eta"] == [1.33] * 3 and p["k"] == [0.0] * 3
        _, p = check_pbrt(export_material(make_brdf("cook-torrance", alpha=5e-4), "pbrt",
                                          approximate=True).pbrt)
        eta, k = p["eta"][0], p["k"][0]
        assert 1 - fresnel_conductor(np.linspace(0, 1, 10001), eta, k).min() < 1.0001e-4

    def test_mirror_note(self):
        out = export_material(make_brdf("cook-torrance", alpha=5e-4), "pbrt", approximate=True)
        assert any("perfect mirror" in n for n in out.notes)

    def test_plastic(self):
        out = export_material(model(PLASTIC), "pbrt", approximate=True)
        kind, p = check_pbrt(out.text("pbrt"))
        assert kind == "coateddiffuse" and p["eta"] == [1.5] and p["roughness"] == [0.15]
        assert p["reflectance"] == [0.6, 0.08, 0.05] and any("layered" in n for n in out.notes)

    @pytest.mark.parametrize("spec, reason", [
        ({"model": "cook-torrance", "distribution": "beckmann"}, "Trowbridge-Reitz"),
        (GOLD | {"reflectance": 0.2}, "cannot add materials"),
        (EXACT_MITSUBA["three lobes"][0], "cannot add materials")])
    def test_none(self, spec, reason):
        with pytest.raises(ParameterError, match=reason):
            export_material(model(spec), "pbrt", approximate=True)


class TestMaskingExcess:
    @pytest.mark.parametrize("alpha, theta", [(0.05, 60), (0.2, 60), (0.5, 80), (1.0, 45)])
    def test_value(self, alpha, theta):
        """Against the two G built from our G1: 1/(1/G1i + 1/G1o - 1) over G1i G1o."""
        w = np.array([[math.sin(math.radians(theta)), 0, math.cos(math.radians(theta))]])
        g1 = (g1_over_cos_ggx(w, alpha, alpha) * w[:, 2])[0]
        correlated = 1 / (2 / g1 - 1)
        assert pbrt_masking_excess(alpha, theta) == pytest.approx(correlated / g1 ** 2 - 1,
                                                                  rel=1e-9)

    def test_normal(self):
        assert pbrt_masking_excess(0.3, 0) == 0


# -- the command -------------------------------------------------------------------------------

def export(*args):
    return ok("export", *args).output


class TestCommand:
    def test_files(self, tmp_path, mi):
        for suffix in (".xml", ".py", ".json"):
            out = tmp_path / f"gold{suffix}"
            said = export("--material", MATERIALS / "gold.toml", "--to", "mitsuba", "--out", out)
            assert f"wrote {out}: Mitsuba 3 roughconductor (exact)" in said
        xml = (tmp_path / "gold.xml").read_text()
        assert xml.startswith("<!-- brdfviz export to Mitsuba 3 (exact)")
        bsdf = mi.load_string(xml.replace("<bsdf ", '<bsdf version="3.0.0" ', 1))
        assert "roughconductor" in str(bsdf).lower()
        namespace = {}
        exec((tmp_path / "gold.py").read_text(), namespace)
        assert namespace["bsdf"] == json.loads((tmp_path / "gold.json").read_text())

    def test_pbrt(self, tmp_path):
        out = tmp_path / "plastic.pbrt"
        args = ("export", "--material", MATERIALS / "plastic.toml", "--to", "pbrt", "--out", out)
        assert_one_line_error(run(*args), "no exact pbrt-v4 equivalent", "--approximate")
        assert not out.exists()
        assert "coateddiffuse (approximate)" in ok(*args, "--approximate").output
        assert check_pbrt(out.read_text())[0] == "coateddiffuse"

    def test_print_and_json(self):
        said = export("lambert", "-p", "reflectance=0.5", "--to", "mitsuba")
        assert '<bsdf type="diffuse">' in said and "bsdf = {" in said
        d = json.loads(export("cook-torrance", "-p", "alpha=0.3", "--to", "mitsuba", "--json"))
        assert d["exact"] and d["mitsuba"]["alpha"] == 0.3 and d["pbrt"] is None
        assert check_pbrt(export("lambert", "--to", "pbrt"))[0] == "diffuse"

    @pytest.mark.parametrize("args, message", [
        (("phong", "--to", "mitsuba"), "phong has no Mitsuba 3 equivalent"),
        (("--material", MATERIALS / "brushed-metal.toml", "--to", "pbrt"), "no Ward lobe"),
        (("lambert", "--to", "mitsuba", "--out", "x.pbrt"), ".xml, .py, .json, not .pbrt"),
        (("lambert", "--to", "povray"), "'povray' is not one of"),
        (("lambert",), "Missing option '--to'")])
    def test_errors(self, args, message):
        assert_one_line_error(run("export", *args), message)

    def test_format(self):
        assert export_format("a.XML", "mitsuba") == "xml"
        with pytest.raises(ParameterError, match="--out a: .*without suffix"):
            export_format("a", "pbrt")
