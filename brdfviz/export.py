r"""Materials for other renderers: brdfviz models as Mitsuba 3 BSDFs and pbrt-v4 materials.

:func:`export_material` turns a model into the renderer's description of the same f_r, or
says in one line why the renderer has none. A model is first split into the lobes both
renderers know (:func:`lobes`): a Lambertian part ρ_d/π (Lambert, Oren-Nayar with σ = 0, the
``reflectance`` of Cook-Torrance, the Lambert components of a sum) and microfacet lobes
(Cook-Torrance, with the diffuse part taken out). Then:

============================  =========================================  =====================================
brdfviz                       Mitsuba 3                                  pbrt-v4
============================  =========================================  =====================================
lambert                       ``diffuse`` (exact)                        ``diffuse`` (exact)
cook-torrance, F none         ``roughconductor``, material none (exact)  ``conductor``, η 1, k 10⁴ (approx.)
cook-torrance, F dielectric   ``roughconductor``, η, k = 0 (exact)       ``conductor``, η, k = 0 (approx.)
cook-torrance, F conductor    ``roughconductor``, η, k (exact)           ``conductor``, η, k (approx.)
cook-torrance, F schlick      roughconductor, (η, k) fitted (approx.)    conductor, (η, k) fitted (approx.)
lambert + cook-torrance       ``blendbsdf`` of the two, scaled (exact)   ``coateddiffuse`` (approx.; F
(a sum, or ``reflectance``)                                              dielectric only)
oren-nayar σ > 0, phong,      none                                       none
blinn-phong, *-normalized,
ward, tabulated
============================  =========================================  =====================================

Conventions that carry over unchanged: ``alpha`` is the raw microfacet α in Mitsuba
(``alpha``, or ``alpha_u``/``alpha_v`` along the first and second tangent, as brdfviz's
``alpha_x``/``alpha_y``); pbrt-v4 remaps its ``roughness`` to α = √roughness unless
``remaproughness`` is false, so the pbrt text always says ``"bool remaproughness" false`` and
writes α itself. Both renderers put the first tangent along ∂p/∂u of the surface (on their
spheres, along the circles of latitude about the object's z axis; brdfviz's sphere puts x
along the circles of latitude about the camera's up axis, :mod:`brdfviz.sphere`). Mitsuba's
default distribution is Beckmann, brdfviz's GGX: the distribution is always written.

What makes an export approximate (refused unless ``approximate=True``):

- **Schlick's F**: neither renderer has it. The exact Fresnel term of the complex index
  (η, k) that equals f0 at normal incidence and is closest to Schlick's curve (least squares
  in cos θ) replaces it; the largest difference in F is reported.
- **pbrt-v4's masking** is the height-correlated Smith G = 1/(1 + Λ(wi) + Λ(wo)) (PBR 4th
  ed., eq. 9.22), brdfviz's and Mitsuba's the separable G1(wi) G1(wo) (Walter et al. 2007,
  eq. 23): pbrt's lobe is brighter by ΛiΛo/(1 + Λi + Λo), reported at θ = 60° and 80°. pbrt
  has only the Trowbridge-Reitz (GGX) distribution, so Beckmann has no pbrt equivalent, and it
  treats α < 10⁻³ as a perfect mirror.
- **A sum in pbrt-v4**: pbrt cannot add two materials (its ``mix`` picks one of two at random,
  an average, and its ``conductor`` has no scale factor); for a Lambertian base under a
  dielectric lobe its ``coateddiffuse`` is the nearest model, a layered one, whose diffuse
  part is seen through the coat (dimmed by the coat's transmission, with internal
  reflections), which brdfviz's plain sum is not.

Mitsuba's ``blendbsdf`` averages, (1 - w) f_a + w f_b, so a sum is written as lobes scaled by
1/w: the diffuse part gets the weight w_d = max ρ_d (its reflectance becomes ρ_d/w_d ≤ 1, as
Mitsuba requires) and the microfacet lobes share the rest, each with ``specular_reflectance``
1/w. Mitsuba evaluates the Beckmann G1 with Walter et al.'s rational approximation (eq. 27),
within 0.32 % of the exact form brdfviz uses. pbrt-v4 renders spectrally: its RGB
``reflectance``, ``eta`` and ``k`` become smooth spectra, so per-channel values agree only
approximately; Mitsuba's RGB variants (``scalar_rgb``) use them per channel, as brdfviz does.

References
----------
Jakob, W. et al. (2022). Mitsuba 3 renderer, plugin reference: ``diffuse``,
``roughconductor``, ``blendbsdf``. https://mitsuba.readthedocs.io
Pharr, M., Jakob, W. & Humphreys, G. (2023). *Physically Based Rendering*, 4th ed., Sec. 9.6
(Trowbridge-Reitz, eq. 9.16-9.22) and pbrt-v4's file format, https://pbrt.org/fileformat-v4.
Walter, B., Marschner, S. R., Li, H. & Torrance, K. E. (2007). Microfacet Models for
Refraction through Rough Surfaces. EGSR, eq. 23 and 27.

Examples
--------
>>> from brdfviz import make_brdf
>>> out = export_material(make_brdf("lambert", reflectance=0.8), "mitsuba")
>>> out.mitsuba
{'type': 'diffuse', 'reflectance': 0.8}
>>> print(out.xml)
<bsdf type="diffuse">
    <float name="reflectance" value="0.8" />
</bsdf>
>>> print(export_material(make_brdf("lambert", reflectance=[0.6, 0.3, 0.1]), "pbrt").pbrt, end="")
Material "diffuse"
    "rgb reflectance" [0.6 0.3 0.1]
"""

import json
import math
import os
import pprint
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from .brdf.facets import fresnel_conductor, fresnel_schlick
from .errors import ParameterError
from .lights import Directional, Point, Spot

__all__ = ["RENDERERS", "FORMATS", "Specular", "MaterialExport", "export_material",
           "export_format", "lobes", "schlick_as_fresnel", "pbrt_masking_excess",
           "mitsuba_scene_xml"]

RENDERERS = {"mitsuba": "Mitsuba 3", "pbrt": "pbrt-v4"}

#: file suffixes of each renderer's export and the text each holds (:meth:`MaterialExport.text`)
FORMATS = {"mitsuba": {".xml": "xml", ".py": "python", ".json": "json"},
           "pbrt": {".pbrt": "pbrt"}}

#: k of the conductor standing in for F = 1: with η = 1, 1 - F is at most 1/k = 1e-4 (at
#: cos θ = 1/k; 4/k² at normal incidence)
K_MIRROR = 1e4

#: pbrt-v4 treats a lobe with min(α) below this as a perfect mirror
PBRT_SMOOTH_ALPHA = 1e-3

#: why a model has no counterpart in either renderer
NO_EQUIVALENT = {
    "phong": "the lecture's Phong, c = c_l k_s (R·e)^p, is defined per unit light radiance (as "
             "a BRDF it carries 1/(n·L)); no physically based renderer has it",
    "blinn-phong": "the lecture's Blinn-Phong, c = c_l k_s (h·n)^s, is defined per unit light "
                   "radiance (as a BRDF it carries 1/(n·L)); no physically based renderer has it",
    "phong-normalized": "{renderer} has no Phong lobe (Mitsuba 0.6's phong was not carried over "
                        "to Mitsuba 3, pbrt-v4 never had one)",
    "blinn-phong-normalized": "{renderer} has no Blinn-Phong lobe",
    "ward": "{renderer} has no Ward lobe",
    "tabulated": "{renderer}'s measured material reads the RGL format of Dupuy & Jakob (2018), "
                 "not a half/difference table such as MERL's",
    "principled": "{renderer} takes no Disney principled material here (pbrt-v4 has none; "
                  "Mitsuba 3's principled exports on its own, not inside a sum)",
    "oren-nayar": "{renderer} has no Oren-Nayar model (Mitsuba 3 has no roughdiffuse, pbrt-v4's "
                  "diffuse is Lambertian); sigma = 0 (Lambert) exports",
}
#: models a fitted Cook-Torrance can stand in for
FIT_INSTEAD = ("phong-normalized", "blinn-phong-normalized", "ward", "principled")

#: brdfviz's principled parameters named otherwise in Mitsuba 3's principled (the rest agree)
MITSUBA_PRINCIPLED = {"specular_tint": "spec_tint", "subsurface": "flatness"}


# -- lobes ---------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Specular:
    """One microfacet lobe F D G1 G1 / (4 cos θi cos θo), as brdfviz's Cook-Torrance has it
    (without its diffuse term). ``eta``, ``k``, ``f0`` are (3,) arrays; ``fresnel`` is
    none | schlick | dielectric | conductor."""

    distribution: str
    alpha_x: float
    alpha_y: float
    fresnel: str
    eta: np.ndarray
    k: np.ndarray
    f0: np.ndarray


def _no_equivalent(name, renderer, what):
    reason = NO_EQUIVALENT[name].format(renderer=RENDERERS[renderer])
    advice = "; fit a cook-torrance to it (brdfviz fit) and export that" \
        if name in FIT_INSTEAD else ""
    return ParameterError(f"{what} has no {RENDERERS[renderer]} equivalent: {reason}{advice}")


def lobes(brdf, renderer="mitsuba"):
    """The model as (ρ_d, [Specular, ...]): the total diffuse albedo, a (3,) array (zeros when
    there is none), and its microfacet lobes.

    Raises
    ------
    ParameterError
        A model (or a component of a sum) with no counterpart in ``renderer``, or a model of
        other than 3 channels; the message says why.

    Examples
    --------
    >>> from brdfviz import make_brdf
    >>> rho, spec = lobes(make_brdf("cook-torrance", reflectance=0.25, alpha=0.3))
    >>> rho.tolist(), [(s.distribution, s.alpha_x, s.fresnel) for s in spec]
    ([0.25, 0.25, 0.25], [('ggx', 0.3, 'none')])
    """
    if brdf.channels != 3:
        raise ParameterError(f"{brdf.name}: only RGB models (3 channels) export, not "
                             f"{brdf.channels} channels")
    rho, spec = np.zeros(3), []
    for part in _flatten(brdf):
        p = part.params
        if part.name == "lambert" or (part.name == "oren-nayar" and p["sigma"] == 0):
            rho = rho + p["reflectance"]
        elif part.name == "cook-torrance":
            rho = rho + p["reflectance"]
            ax, ay = part.alphas
            spec.append(Specular(p["distribution"], ax, ay, p["fresnel"], p["eta"], p["k"],
                                 p["f0"]))
        else:
            what = part.name if part is brdf else f"{brdf.name}: its {part.name} component"
            raise _no_equivalent(part.name, renderer, what)
    return rho, spec


def _flatten(brdf):
    if brdf.name == "sum":
        return [c for part in brdf.params["components"] for c in _flatten(part)]
    return [brdf]


# -- differences, measured -----------------------------------------------------------------

def schlick_as_fresnel(f0):
    """The exact conductor Fresnel term closest to Schlick's with reflectance ``f0``.

    Of the complex indices η + ik whose F at normal incidence equals f0 (for k in
    [0, 2√f0/(1 - f0)], ((η - 1)² + k²)/((η + 1)² + k²) = f0 has two real roots η), the one
    whose F(cos θ) is closest to f0 + (1 - f0)(1 - cos θ)⁵ in the least-squares sense over cos θ
    in [0, 1] (Fresnel: PBR 4th ed. Sec. 9.5, FrComplex; Schlick 1994 eq. 24).

    Parameters
    ----------
    f0 : array_like, shape (3,)
        Reflectance at normal incidence per channel, in [0, 1].

    Returns
    -------
    eta, k : numpy.ndarray, shape (3,)
    max_difference : float
        The largest |F_exact - F_Schlick| over cos θ in [0, 1] and the channels.

    Examples
    --------
    >>> eta, k, d = schlick_as_fresnel([0.04, 0.04, 0.04])
    >>> round(float(eta[0]), 2), round(float(k[0]), 2), round(d, 3)
    (1.44, 0.21, 0.027)
    """
    c = np.linspace(0, 1, 401)
    etas, ks, worst = [], [], 0.0
    for f in np.asarray(f0, dtype=float).ravel():
        s = fresnel_schlick(c, f)
        eta, k = (1.0, K_MIRROR) if f >= 1 - 1e-9 else _closest_fresnel(f, c, s)
        etas.append(eta), ks.append(k)
        worst = max(worst, float(np.max(np.abs(fresnel_conductor(c, eta, k) - s))))
    return np.array(etas), np.array(ks), worst


def _closest_fresnel(f, c, s):
    """(η, k) of :func:`schlick_as_fresnel` for one f0 < 1: a bounded 1-D search over k on each
    of the two branches of η(k)."""
    from scipy.optimize import minimize_scalar  # here: scipy takes 0.2 s to import
    k_max = 2 * math.sqrt(f) / (1 - f)

    def eta_of(k, sign):
        disc = max((1 + f) ** 2 - (1 - f) ** 2 * (1 + k * k), 0.0)
        return ((1 + f) + sign * math.sqrt(disc)) / (1 - f)

    best = None
    for sign in (1, -1):
        def cost(t, sign=sign):
            return float(np.sum((fresnel_conductor(c, eta_of(t * k_max, sign), t * k_max) - s) ** 2))
        r = minimize_scalar(cost, bounds=(0, 1), method="bounded", options={"xatol": 1e-9})
        if best is None or r.fun < best[0]:
            best = (r.fun, eta_of(r.x * k_max, sign), r.x * k_max)
    return best[1], best[2]


def pbrt_masking_excess(alpha, theta_deg):
    """How much brighter pbrt-v4's GGX lobe is than brdfviz's at θi = θo = ``theta_deg``: the
    ratio of the height-correlated Smith G to the separable one, minus 1,
    ΛiΛo/(1 + Λi + Λo), with Λ = (√(1 + α² tan²θ) - 1)/2 (PBR 4th ed. eq. 9.22 and 9.20;
    Walter et al. 2007 eq. 23 and 34). The excess grows with θ, so this is its largest value
    for θi, θo ≤ ``theta_deg``.

    Examples
    --------
    >>> round(pbrt_masking_excess(0.2, 60), 4)
    0.0008
    """
    lam = (math.sqrt(1 + (alpha * math.tan(math.radians(theta_deg))) ** 2) - 1) / 2
    return lam * lam / (1 + 2 * lam)


# -- the result -----------------------------------------------------------------------------

@dataclass(frozen=True)
class MaterialExport:
    """A model as another renderer's material.

    Attributes
    ----------
    renderer : str
        ``"mitsuba"`` or ``"pbrt"``.
    source : dict
        The brdfviz model (:meth:`brdfviz.brdf.base.BRDF.to_dict`).
    exact : bool
        True when the renderer evaluates the same f_r (up to float32 and the notes' remarks).
    notes : tuple of str
        One line each: the conventions of the mapping and every difference, with its size.
    mitsuba : dict or None
        The Mitsuba 3 BSDF as a plugin dict (``mitsuba.load_dict`` takes it).
    pbrt : str or None
        The pbrt-v4 ``Material`` statement.
    """

    renderer: str
    source: dict
    exact: bool
    notes: tuple
    mitsuba: dict | None = None
    pbrt: str | None = None

    @property
    def xml(self):
        """The Mitsuba 3 BSDF as an XML fragment (a ``<bsdf>`` element for a scene file)."""
        return _xml_text(_bsdf_element(self.mitsuba))

    @property
    def python(self):
        """The Mitsuba 3 BSDF as Python source: ``bsdf = {...}`` for ``mitsuba.load_dict``."""
        return "bsdf = " + pprint.pformat(self.mitsuba, sort_dicts=False, width=92) + "\n"

    def text(self, fmt):
        """The export as file text, the notes as comments: ``fmt`` is ``xml``, ``python`` or
        ``json`` (Mitsuba; JSON has no comments: the dict alone) or ``pbrt``."""
        if fmt == "json":
            return json.dumps(self.mitsuba, indent=2, ensure_ascii=False) + "\n"
        comment = {"xml": ("<!-- ", " -->"), "python": ("# ", ""), "pbrt": ("# ", "")}[fmt]
        body = {"xml": lambda: self.xml, "python": lambda: self.python,
                "pbrt": lambda: self.pbrt}[fmt]()
        head = [f"brdfviz export to {RENDERERS[self.renderer]} "
                f"({'exact' if self.exact else 'approximate'}) of {json.dumps(self.source)}",
                *self.notes]
        lines = [f"{comment[0]}{_comment_safe(h, fmt)}{comment[1]}" for h in head]
        return "\n".join(lines) + "\n" + body.rstrip("\n") + "\n"


def _comment_safe(text, fmt):
    return text.replace("--", "- -") if fmt == "xml" else text


def export_material(brdf, to, *, approximate=False):
    """The model ``brdf`` as a ``to`` (``"mitsuba"`` or ``"pbrt"``) material.

    Parameters
    ----------
    brdf : brdfviz.brdf.base.BRDF
        An RGB model.
    to : {"mitsuba", "pbrt"}
    approximate : bool, optional
        Accept a near equivalent (the module docstring says which are); by default only an
        export that evaluates the same f_r is written.

    Returns
    -------
    MaterialExport

    Raises
    ------
    ParameterError
        The renderer has no equivalent (the message says why), or only a near one and
        ``approximate`` is False (the message says what differs and by how much).

    Examples
    --------
    >>> from brdfviz import make_brdf
    >>> gold = make_brdf("cook-torrance", alpha=0.2, fresnel="conductor", eta=[0.14, 0.37, 1.44],
    ...                  k=[3.98, 2.39, 1.60])
    >>> out = export_material(gold, "mitsuba")
    >>> out.exact, out.mitsuba["type"], out.mitsuba["distribution"], out.mitsuba["alpha"]
    (True, 'roughconductor', 'ggx', 0.2)
    >>> export_material(make_brdf("phong"), "pbrt")
    Traceback (most recent call last):
    ...
    brdfviz.errors.ParameterError: phong has no pbrt-v4 equivalent: the lecture's Phong, ...
    """
    if to not in RENDERERS:
        raise ParameterError(f"to={to!r} is not a renderer brdfviz exports to; use one of "
                             f"{', '.join(RENDERERS)}")
    if to == "mitsuba":
        bsdf, exact, notes = (_mitsuba_principled(brdf) if brdf.name == "principled"
                              else _mitsuba(*lobes(brdf, to), brdf.name))
        result = MaterialExport("mitsuba", brdf.to_dict(), exact, tuple(notes), mitsuba=bsdf)
    else:
        text, exact, notes = _pbrt(*lobes(brdf, to), brdf.name)
        result = MaterialExport("pbrt", brdf.to_dict(), exact, tuple(notes), pbrt=text)
    if not exact and not approximate:
        differences = "; ".join(n for n in notes if n.startswith("approximate"))
        raise ParameterError(f"{brdf.name} has no exact {RENDERERS[to]} equivalent "
                             f"({differences}); pass --approximate (approximate=True) to "
                             f"export the nearest one")
    return result


def export_format(path, to, flag="--out"):
    """The text format (:meth:`MaterialExport.text`) that ``path``'s suffix asks for.

    Examples
    --------
    >>> export_format("gold.xml", "mitsuba"), export_format("gold.pbrt", "pbrt")
    ('xml', 'pbrt')
    """
    suffix = os.path.splitext(os.fspath(path))[1].lower()
    allowed = FORMATS[to]
    if suffix not in allowed:
        raise ParameterError(f"{flag} {path}: a {RENDERERS[to]} export is written as "
                             f"{', '.join(allowed)}, not {suffix or 'a file without suffix'}")
    return allowed[suffix]


def _grey(v):
    """A colour as one float when its channels are equal, else a list of three."""
    v = [float(x) for x in np.ravel(v)]
    return v[0] if len(set(v)) == 1 else v


def _fresnel_of(s, notes, who):
    """(η, k) of the exact Fresnel term standing in for ``s``'s, or None for F = 1; an
    approximation is noted."""
    if s.fresnel == "none":
        return None
    if s.fresnel == "dielectric":
        return s.eta, np.zeros(3)
    if s.fresnel == "conductor":
        return s.eta, s.k
    eta, k, worst = schlick_as_fresnel(s.f0)
    notes.append(f"approximate: {who} has no Schlick Fresnel term; the exact one of "
                 f"η = {_triple(eta)}, k = {_triple(k)} (equal at normal incidence) differs "
                 f"from it by up to {worst:.3f} in F")
    return eta, k


def _triple(v):
    g = _grey(v)
    return f"{g:.4g}" if isinstance(g, float) else "[" + ", ".join(f"{x:.4g}" for x in g) + "]"


# -- Mitsuba 3 ------------------------------------------------------------------------------

def _rgb(v):
    g = _grey(v)
    return g if isinstance(g, float) else {"type": "rgb", "value": g}


def _mitsuba_lobe(s, notes, scale):
    d = {"type": "roughconductor", "distribution": s.distribution}
    if s.alpha_x == s.alpha_y:
        d["alpha"] = float(s.alpha_x)
    else:
        d["alpha_u"], d["alpha_v"] = float(s.alpha_x), float(s.alpha_y)
    fresnel = _fresnel_of(s, notes, "Mitsuba 3")
    if fresnel is None:
        d["material"] = "none"            # Mitsuba's F = 1 mirror
    else:
        d["eta"], d["k"] = _rgb(fresnel[0]), _rgb(fresnel[1])
    if scale != 1:
        d["specular_reflectance"] = float(scale)
    return d


def _mitsuba(rho, spec, name):
    notes = ["alpha is the raw microfacet α in Mitsuba as in brdfviz (alpha_u, alpha_v along "
             "the surface's first and second tangent)"] if spec else []
    if any(s.distribution == "beckmann" for s in spec):
        notes.append("Mitsuba's Beckmann G1 is Walter et al.'s rational approximation, within "
                     "0.32 % per direction of the exact one brdfviz uses")
    rho_max = float(np.max(rho))
    if not spec:
        if rho_max > 1:
            raise ParameterError(f"{name}: its diffuse albedo adds up to {rho_max:g} > 1, which "
                                 f"Mitsuba 3's diffuse refuses (its reflectance is in [0, 1])")
        return {"type": "diffuse", "reflectance": _rgb(rho)}, True, notes
    if rho_max >= 1:
        raise ParameterError(f"{name} has no Mitsuba 3 equivalent: a diffuse albedo of "
                             f"{rho_max:g} leaves blendbsdf no weight for the specular lobe "
                             f"(Mitsuba's diffuse reflectance is at most 1)")
    parts = []                                              # (weight, dict)
    if rho_max > 0:
        parts.append((rho_max, {"type": "diffuse", "reflectance": _rgb(rho / rho_max)}))
    share = (1 - rho_max) / len(spec)
    parts += [(share, _mitsuba_lobe(s, notes, 1 / share)) for s in spec]
    if len(parts) > 1:
        notes.append("blendbsdf averages its two BSDFs, (1 - weight) bsdf_0 + weight bsdf_1; "
                     "each lobe is scaled by the inverse of its weight so that they add up")
    exact = not any(n.startswith("approximate") for n in notes)
    return _nest(parts), exact, notes


def _mitsuba_principled(brdf):
    """Mitsuba 3's ``principled`` with ``spec_trans = 0``: the same parameters (two renamed,
    :data:`MITSUBA_PRINCIPLED`), a near equivalent only (brdfviz.brdf.principled says where the
    two formulations differ, and tests/test_principled_mitsuba.py holds them to it)."""
    p = brdf.params
    bsdf = {"type": "principled", "spec_trans": 0.0, "base_color": _rgb(p["base_color"])}
    bsdf.update({MITSUBA_PRINCIPLED.get(k, k): float(p[k]) for k in
                 (q.name for q in brdf.PARAMS) if k != "base_color"})
    notes = ["approximate: Mitsuba 3's principled is Burley's 2015 formulation: its specular "
             "lobe has the exact dielectric Fresnel term of eta = 2/(1 - sqrt(0.08 specular)) - 1 "
             "where brdfviz has Schlick's (brdfviz's is 0.77 to 1.065 times Mitsuba's at "
             "specular 0.5), its tints are normalized by Rec. 709 luminance and its clearcoat "
             "lacks the 1/(4 cos θi cos θo); the diffuse, retro-reflection, subsurface "
             "(flatness), GGX and metallic terms agree to float32 rounding"]
    return bsdf, False, notes


def _nest(parts):
    """Lobes with weights summing to 1 as nested blendbsdfs: Σ w_i f_i."""
    bsdf, rest = parts[-1][1], parts[-1][0]
    for w, d in reversed(parts[:-1]):
        total = rest + w
        bsdf = {"type": "blendbsdf", "weight": rest / total, "bsdf_0": d, "bsdf_1": bsdf}
        rest = total
    return bsdf


# -- Mitsuba XML -----------------------------------------------------------------------------

def _value_element(name, v):
    if isinstance(v, dict) and v.get("type") == "rgb":
        return ET.Element("rgb", name=name, value=", ".join(f"{x:.9g}" for x in v["value"]))
    if isinstance(v, dict):
        return _bsdf_element(v)          # a nested BSDF (blendbsdf's two): no name needed
    if isinstance(v, bool):
        return ET.Element("boolean", name=name, value="true" if v else "false")
    if isinstance(v, str):
        return ET.Element("string", name=name, value=v)
    return ET.Element("float", name=name, value=f"{v:.9g}")


def _bsdf_element(d):
    el = ET.Element("bsdf", type=d["type"])
    for key, v in d.items():
        if key != "type":
            el.append(_value_element(key, v))
    return el


def _xml_text(el):
    ET.indent(el, space="    ")
    return ET.tostring(el, encoding="unicode")


# -- pbrt-v4 ---------------------------------------------------------------------------------

def _pbrt_list(v):
    return "[" + " ".join(f"{float(x):.9g}" for x in np.ravel(v)) + "]"


def _pbrt_roughness(s):
    if s.alpha_x == s.alpha_y:
        return [f'"float roughness" [{s.alpha_x:.9g}]']
    return [f'"float uroughness" [{s.alpha_x:.9g}]', f'"float vroughness" [{s.alpha_y:.9g}]']


def _pbrt(rho, spec, name):
    notes = []
    rho_max = float(np.max(rho))
    if not spec:
        if rho_max > 1:
            raise ParameterError(f"{name}: its diffuse albedo adds up to {rho_max:g} > 1, which "
                                 f"pbrt-v4's diffuse refuses (an RGB reflectance is in [0, 1])")
        notes.append("pbrt-v4 renders spectrally: the RGB reflectance becomes a smooth "
                     "spectrum (RGBAlbedoSpectrum)")
        return _statement("diffuse", [f'"rgb reflectance" {_pbrt_list(rho)}']), True, notes
    if len(spec) > 1 or (rho_max > 0 and spec[0].fresnel != "dielectric"):
        raise ParameterError(
            f"{name} has no pbrt-v4 equivalent: pbrt cannot add materials (its mix picks one of "
            f"two at random) and has no diffuse base under a "
            f"{'second lobe' if len(spec) > 1 else spec[0].fresnel + ' lobe'}; only one "
            f"microfacet lobe, or a Lambertian base under one dielectric lobe (coateddiffuse), "
            f"exports")
    s = spec[0]
    if s.distribution != "ggx":
        raise ParameterError(f"{name} has no pbrt-v4 equivalent: pbrt-v4's only microfacet "
                             f"distribution is Trowbridge-Reitz (GGX), not {s.distribution}")
    a = max(s.alpha_x, s.alpha_y)
    notes.append("roughness is the raw GGX α (remaproughness false; pbrt's default remaps "
                 "roughness to α = sqrt(roughness)); uroughness and vroughness lie along the "
                 "surface's ∂p/∂u and ∂p/∂v")
    notes.append(f"approximate: pbrt-v4's masking is the height-correlated Smith G, brdfviz's "
                 f"the separable G1 G1: pbrt's lobe is brighter by up to "
                 f"{100 * pbrt_masking_excess(a, 60):.2g} % for θi, θo ≤ 60° "
                 f"({100 * pbrt_masking_excess(a, 80):.2g} % at 80°)")
    if min(s.alpha_x, s.alpha_y) < PBRT_SMOOTH_ALPHA:
        notes.append(f"approximate: pbrt-v4 treats α < {PBRT_SMOOTH_ALPHA:g} as a perfect "
                     f"mirror (a delta lobe, dark under point and directional lights)")
    if rho_max > 0:
        notes.append("approximate: coateddiffuse is layered: its diffuse base is seen through "
                     "the dielectric coat (dimmed by the coat's transmission, with internal "
                     "reflections), where brdfviz adds ρ_d/π; thickness 0.0001 and albedo 0 "
                     "keep the layer between them clear")
        eta = _grey(s.eta)
        eta_param = (f'"float eta" [{eta:.9g}]' if isinstance(eta, float)
                     else f'"rgb eta" {_pbrt_list(eta)}')
        params = [f'"rgb reflectance" {_pbrt_list(rho)}', *_pbrt_roughness(s), eta_param,
                  '"float thickness" [0.0001]', '"bool remaproughness" false']
        return _statement("coateddiffuse", params), False, notes
    fresnel = _fresnel_of(s, notes, "pbrt-v4")
    if fresnel is None:
        fresnel = (np.ones(3), np.full(3, K_MIRROR))
        notes.append(f"F = 1 is written as the conductor η = 1, k = {K_MIRROR:g} "
                     f"(1 - F ≤ {1 / K_MIRROR:g} at every angle)")
    notes.append("pbrt-v4 renders spectrally: RGB eta and k become smooth spectra "
                 "(RGBUnboundedSpectrum), so F per channel agrees only approximately")
    params = [f'"rgb eta" {_pbrt_list(fresnel[0])}', f'"rgb k" {_pbrt_list(fresnel[1])}',
              *_pbrt_roughness(s), '"bool remaproughness" false']
    return _statement("conductor", params), False, notes


def _statement(kind, params):
    return "\n".join([f'Material "{kind}"', *(f"    {p}" for p in params)]) + "\n"


# -- a whole scene for Mitsuba 3, for comparing renders ----------------------------------------

def mitsuba_scene_xml(scene, *, spp=64, approximate=False):
    """A Mitsuba 3 scene (XML) of a brdfviz scene's spheres, lights and camera, so that a
    Mitsuba render can be held against :func:`brdfviz.sphere.render_sphere` pixel by pixel.

    The perspective camera keeps its horizontal field of view (``fov_axis`` x) and look-at
    frame; the film is ``hdrfilm`` with a box filter (each sample counts for the pixel it lands
    in, as brdfviz's k x k samples do) and a ``stratified`` sampler of ``spp`` samples; the
    integrator is ``direct`` (one bounce, as brdfviz shades). Each sphere is rotated so that its
    object z axis is the camera's up axis, making Mitsuba's first tangent brdfviz's x.
    Directional, point and Mitsuba-style spot lights (``falloff = "linear"``) carry over with
    their units (W/m² and W/sr).

    Parameters
    ----------
    scene : brdfviz.scene.Scene
        An RGB scene with a perspective camera, spheres without textures, no ambient light.
    spp : int, optional
        Samples per pixel.
    approximate : bool, optional
        Passed to :func:`export_material` for each sphere's material.

    Returns
    -------
    str
        A ``<scene version="3.0.0">`` document for ``mitsuba.load_string``.

    Raises
    ------
    ParameterError
        A part of the scene Mitsuba would draw differently (ambient light, a texture, an
        orthographic camera, a spot light of another falloff, spectral mode) or a material
        without an equivalent.
    """
    cam = scene.camera
    where = f"{scene.source}: "
    if cam.type != "perspective":
        raise ParameterError(f"{where}mitsuba_scene_xml supports perspective cameras, not "
                             f"{cam.type}")
    if scene.ambient is not None:
        raise ParameterError(f"{where}brdfviz's ambient term k_a c_a has no Mitsuba "
                             f"counterpart (a constant emitter would light every lobe); drop "
                             f"[ambient]")
    if scene.mode != "rgb":
        raise ParameterError(f"{where}only RGB scenes export to Mitsuba, not {scene.mode}")
    root = ET.Element("scene", version="3.0.0")
    root.append(ET.Element("integrator", type="direct"))
    sensor = ET.SubElement(root, "sensor", type="perspective")
    sensor.append(ET.Element("float", name="fov", value=f"{cam.fov_deg:.9g}"))
    sensor.append(ET.Element("string", name="fov_axis", value="x"))
    tr = ET.SubElement(sensor, "transform", name="to_world")
    tr.append(ET.Element("lookat", origin=_xyz(cam.eye), target=_xyz(cam.target),
                         up=_xyz(cam.up)))
    sampler = ET.SubElement(sensor, "sampler", type="stratified")
    sampler.append(ET.Element("integer", name="sample_count", value=str(int(spp))))
    film = ET.SubElement(sensor, "film", type="hdrfilm")
    film.append(ET.Element("integer", name="width", value=str(cam.width)))
    film.append(ET.Element("integer", name="height", value=str(cam.height)))
    film.append(ET.Element("string", name="pixel_format", value="rgb"))
    film.append(ET.Element("rfilter", type="box"))
    up = cam.basis[1]
    for i, s in enumerate(scene.spheres):
        if s.texture is not None:
            raise ParameterError(f"{where}sphere {i} has a texture, which does not export")
        shape = ET.SubElement(root, "shape", type="sphere")
        tr = ET.SubElement(shape, "transform", name="to_world")
        tr.append(ET.Element("matrix", value=" ".join(
            f"{x:.12g}" for x in _sphere_matrix(s.center, s.radius, up).ravel())))
        shape.append(_bsdf_element(export_material(s.brdf, "mitsuba",
                                                   approximate=approximate).mitsuba))
    for light in scene.lights:
        root.append(_emitter(light, where))
    return _xml_text(root)


def _xyz(v):
    return ", ".join(f"{float(x):.12g}" for x in v)


def _sphere_matrix(center, radius, up):
    """4x4 to_world of a sphere: object z -> ``up``, uniform scale ``radius``, translation."""
    z = np.asarray(up, float) / np.linalg.norm(up)
    helper = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    m = np.eye(4)
    m[:3, :3] = radius * np.stack([x, y, z], axis=1)
    m[:3, 3] = center
    return m


def _emitter(light, where):
    def rgb(name, v):
        return ET.Element("rgb", name=name, value=", ".join(f"{float(x):.9g}" for x in v))
    if isinstance(light, Directional):
        el = ET.Element("emitter", type="directional")
        el.append(ET.Element("vector", name="direction", value=_xyz(light.direction)))
        el.append(rgb("irradiance", light.irradiance))
        return el
    if isinstance(light, Point):
        el = ET.Element("emitter", type="point")
        el.append(ET.Element("point", name="position", value=_xyz(light.position)))
        el.append(rgb("intensity", light.intensity))
        return el
    if isinstance(light, Spot) and light.falloff == "linear":
        el = ET.Element("emitter", type="spot")
        p, d = np.asarray(light.position, float), np.asarray(light.direction, float)
        up = np.array([0, 1.0, 0]) if abs(d[1]) < 0.9 * np.linalg.norm(d) else np.array([1.0, 0, 0])
        tr = ET.SubElement(el, "transform", name="to_world")
        tr.append(ET.Element("lookat", origin=_xyz(p), target=_xyz(p + d), up=_xyz(up)))
        el.append(rgb("intensity", light.intensity))
        el.append(ET.Element("float", name="cutoff_angle", value=f"{light.cone_deg:.9g}"))
        el.append(ET.Element("float", name="beam_width", value=f"{light.beam:.9g}"))
        return el
    kind = f"a spot light of falloff {light.falloff!r}" if isinstance(light, Spot) else light.name
    raise ParameterError(f"{where}{kind} has no Mitsuba 3 counterpart (a spot must have "
                         f"falloff = \"linear\", Mitsuba's)")
