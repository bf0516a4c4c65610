"""Convergence of the implicit Helmholtz-Hodge decomposition under grid refinement (issue 11).

Analytic fields with known parts on the sphere and the torus (R = 1, r = 0.4), extended
constantly along the normals (evaluated at the closest surface point): the surface gradient
``grad_S f`` of a smooth function, its rotated gradient ``n x grad_S f``, a normal component
``w n``, and on the torus the two harmonic fields ``h1 = e_phi / rho`` (the gradient of the
azimuth) and ``h2 = n x h1``. Each band is decomposed with the default settings
(``weights="surface"``, written out; the remainder in ``ker H2`` joins the curl-free part), the
parts restricted to the level-set mesh M0 (``result.surface``) are compared with the analytic
parts at the M0 face centroids and with the explicit decomposition of M0
(``hodge.Decomposer(band.V0, band.F0)``). Errors are area-weighted L2 norms on M0 relative to
the analytic part; slopes are least-squares fits of log(error) against log(h) over 5
resolutions, asserted >= 0.9, and the error at the finest resolution is asserted below a bound
about 1.25x the measured value (numbers in the docstrings, measured on 2 shared cores).

The report's volume weights (``weights="volume"``) are kept as pinned findings: on the torus
their parts do not converge.
"""

from functools import cache
from types import SimpleNamespace

import numpy as np
import pytest

import meshing
from hodge import Decomposer
from hodge import operators as ops
from hodge.implicit import ImplicitDecomposer

R_TORUS, r_TORUS = 1.0, 0.4
# spacing 0.217 .. 0.065 (1872 .. 20424 tets) and 0.219 .. 0.062 (2216 .. 27524 tets)
RESOLUTIONS = {"sphere": (12, 16, 22, 30, 40), "torus": (16, 22, 30, 40, 56)}
MIN_SLOPE = 0.9
# the mixture of the analytic fields decomposed on every level (the harmonic part on the torus)
H_COEF = (0.7, -1.3)


# ================================================================================ fields
def tangent(w, n):
    return w - np.einsum("ij,ij->i", w, n)[:, None] * n


def closest_point(kind, X):
    """Closest point on the exact surface and the unit outward normal there (sphere: x/|x|;
    torus: the nearest point of the tube around the core circle of radius R)."""
    if kind == "sphere":
        n = X / np.linalg.norm(X, axis=1)[:, None]
        return n, n
    rho = np.hypot(X[:, 0], X[:, 1])
    core = np.column_stack([R_TORUS * X[:, 0] / rho, R_TORUS * X[:, 1] / rho,
                            np.zeros(len(X))])
    n = (X - core) / np.linalg.norm(X - core, axis=1)[:, None]
    return core + r_TORUS * n, n


def analytic(kind, X):
    """The analytic fields at the points X (via their closest surface points): ``f``, ``grad``
    = grad_S f, ``rot`` = n x grad_S f, ``normal`` = (1 + xz/2) n and, on the torus, ``h1`` =
    e_phi/rho = (-y, x, 0)/rho^2 and ``h2`` = n x h1. Sphere: f = xy + x^2 + z^3; torus:
    f = xy + yz."""
    p, n = closest_point(kind, X)
    x, y, z = p.T
    if kind == "sphere":
        f, grad = x * y + x ** 2 + z ** 3, np.stack([y + 2 * x, x, 3 * z ** 2], axis=1)
    else:
        f, grad = x * y + y * z, np.stack([y, x + z, y], axis=1)
    g = tangent(grad, n)
    out = {"f": f, "grad": g, "rot": np.cross(n, g), "normal": (1 + 0.5 * x * z)[:, None] * n}
    if kind == "torus":
        rho2 = x ** 2 + y ** 2
        out["h1"] = np.stack([-y / rho2, x / rho2, np.zeros_like(x)], axis=1)
        out["h2"] = np.cross(n, out["h1"])
    return out


def mixture(fields):
    """grad + rot + normal (+ 0.7 h1 - 1.3 h2 on the torus) and its expected parts."""
    parts = {"curl_free": fields["grad"], "div_free": fields["rot"], "normal": fields["normal"]}
    if "h1" in fields:
        parts["harmonic"] = H_COEF[0] * fields["h1"] + H_COEF[1] * fields["h2"]
    return sum(parts.values()), parts


# ================================================================================ levels
@cache
def level(kind, resolution):
    """Band, analytic fields on tets / M0 faces / M0 vertices, and the M0 quadrature."""
    shape = meshing.shapes.sphere() if kind == "sphere" else \
        meshing.shapes.torus(R_TORUS, r_TORUS)
    band = meshing.tet_band(shape, resolution=resolution)
    V0, F0 = band.V0, band.F0
    area = ops.face_areas(V0, F0)
    return SimpleNamespace(
        kind=kind, band=band, h=band.spacing, area=area, n0=ops.face_normals(V0, F0),
        vertex_area=np.bincount(F0.ravel(), weights=np.repeat(area / 3, 3),
                                minlength=len(V0)),
        on_tets=analytic(kind, band.V[band.T].mean(axis=1)),
        on_m0=analytic(kind, V0[F0].mean(axis=1)), at_v0=analytic(kind, V0))


def m0_norm(lev, u):
    """Area-weighted L2 norm of a face field on M0."""
    return float(np.sqrt((lev.area * (u ** 2).sum(1)).sum()))


def m0_error(lev, got, want):
    return m0_norm(lev, got - want) / m0_norm(lev, want)


def slope(hs, errs):
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


SINGLE = {"sphere": ("grad", "rot"), "torus": ("grad", "rot", "h1", "h2")}
PART_OF = {"grad": "curl_free", "rot": "div_free", "h1": "harmonic", "h2": "harmonic"}


@cache
def decomposed(kind, resolution):
    """Default-settings implicit decomposition of the mixture and of each single tangent field,
    and the explicit decomposition of the mixture's tangent part on M0."""
    lev = level(kind, resolution)
    dcp = ImplicitDecomposer(lev.band, weights="surface")
    v, _ = mixture(lev.on_tets)
    v0, _ = mixture(lev.on_m0)
    explicit = Decomposer(lev.band.V0, lev.band.F0).decompose(tangent(v0, lev.n0))
    return SimpleNamespace(
        level=lev, mix=dcp.decompose(v), explicit=explicit,
        single={name: dcp.decompose(lev.on_tets[name]) for name in SINGLE[kind]})


@pytest.fixture(scope="module", params=["sphere", "torus"])
def levels(request):
    return [decomposed(request.param, res) for res in RESOLUTIONS[request.param]]


def check_convergence(hs, errs, finest_max, what):
    """Slope >= MIN_SLOPE over all resolutions, the finest error below its bound."""
    errs = np.asarray(errs)
    s = slope(hs, errs)
    assert s >= MIN_SLOPE, (what, s, errs.tolist())
    assert errs[-1] < finest_max, (what, errs.tolist())
    return s


# ================================================================================ tests
def test_the_convergence_tests_use_the_default_weights():
    assert ImplicitDecomposer(level("sphere", 12).band).weights == "surface"


# finest-resolution bounds, about 1.25x the measured errors (docstrings)
FINEST = {
    "sphere": {"curl_free": 0.047, "div_free": 0.050, "normal": 0.037},
    "torus": {"curl_free": 0.063, "div_free": 0.077, "normal": 0.084, "harmonic": 0.046},
}


def test_every_part_converges(levels):
    """Every part of the mixture grad_S f + n x grad_S f + w n (+ 0.7 h1 - 1.3 h2) at O(h).
    Measured errors on M0, resolutions 12..40 / 16..56:

    ======  =========  =====================================  =====
    shape   part       errors                                 slope
    ======  =========  =====================================  =====
    sphere  curl-free  0.124 0.0945 0.0685 0.0502 0.0375      0.995
    sphere  div-free   0.133 0.101  0.0744 0.0540 0.0403      0.993
    sphere  normal     0.100 0.0728 0.0536 0.0407 0.0292      1.000
    torus   curl-free  0.173 0.129  0.0943 0.0701 0.0501      0.993
    torus   div-free   0.219 0.158  0.118  0.0858 0.0615      1.013
    torus   normal     0.236 0.173  0.127  0.0949 0.0670      1.006
    torus   harmonic   0.125 0.0945 0.0674 0.0513 0.0365      0.991
    ======  =========  =====================================  =====

    The normal part is compared on the tets cut by M0 (``result.parts["normal"]`` at
    ``face_tet``); the sphere has no harmonic part (exactly zero)."""
    kind = levels[0].level.kind
    hs = [t.level.h for t in levels]
    for name, bound in FINEST[kind].items():
        errs = []
        for t in levels:
            lev = t.level
            got = t.mix.parts["normal"][lev.band.surface.face_tet] if name == "normal" else \
                t.mix.surface[name]
            errs.append(m0_error(lev, got, mixture(lev.on_m0)[1][name]))
        check_convergence(hs, errs, bound, (kind, name))
    if kind == "sphere":
        for t in levels:
            assert t.mix.report["harmonic_dim"] == 0
            assert not np.any(t.mix.harmonic)


# finest-resolution bounds (own part, leak), about 1.25x the measured errors (docstring)
SINGLE_FINEST = {
    "sphere": {"grad": (0.044, 0.035), "rot": (0.031, 0.010)},
    "torus": {"grad": (0.056, 0.041), "rot": (0.045, 0.0068), "h1": (0.043, 0.029),
              "h2": (0.046, 0.021)},
}


def test_each_analytic_field_lands_in_its_part(levels):
    """Each analytic field alone: the part it belongs to recovers it, and what leaks into the
    other two tangential parts vanishes, both at O(h). Measured (relative M0 errors):

    ======  ====  ==========================================  =====
    shape   v     own part error / leak                       slope
    ======  ====  ==========================================  =====
    sphere  grad  0.116  0.0890 0.0648 0.0471 0.0353          0.993
                  0.0932 0.0709 0.0504 0.0368 0.0276          1.018
    sphere  rot   0.0777 0.0596 0.0455 0.0328 0.0244          0.959
                  0.0268 0.0206 0.0137 0.0105 0.00792         1.027
    torus   grad  0.150  0.114  0.0859 0.0631 0.0450          0.966
                  0.118  0.0866 0.0640 0.0465 0.0330          1.018
    torus   rot   0.124  0.0915 0.0678 0.0512 0.0364          0.980
                  0.0213 0.0143 0.00982 0.00733 0.00546       1.091
    torus   h1    0.120  0.0898 0.0641 0.0481 0.0340          1.015
                  0.0811 0.0610 0.0425 0.0323 0.0229          1.020
    torus   h2    0.127  0.0959 0.0683 0.0522 0.0372          0.985
                  0.0643 0.0434 0.0290 0.0221 0.0166          1.088
    ======  ====  ==========================================  =====
    """
    kind = levels[0].level.kind
    hs = [t.level.h for t in levels]
    for name in SINGLE[kind]:
        own = PART_OF[name]
        errs, leaks = [], []
        for t in levels:
            lev, res = t.level, t.single[name]
            want = lev.on_m0[name]
            errs.append(m0_error(lev, res.surface[own], want))
            others = sum(res.surface[p] for p in ("curl_free", "div_free", "harmonic")
                         if p != own)
            leaks.append(m0_norm(lev, others) / m0_norm(lev, want))
        err_max, leak_max = SINGLE_FINEST[kind][name]
        check_convergence(hs, errs, err_max, (kind, name, own))
        check_convergence(hs, leaks, leak_max, (kind, name, "leak"))


def test_implicit_parts_approach_the_explicit_ones_on_m0(levels):
    """|implicit part on M0 - explicit part of M0| relative to the analytic part falls at
    O(h), and the explicit parts themselves (the yardstick: ``hodge.Decomposer`` on M0 of the
    mixture projected onto the face planes) converge at O(h). Measured:

    ======  =========  ====================  =====================================  =====
    shape   part       what                  errors                                 slope
    ======  =========  ====================  =====================================  =====
    sphere  curl-free  implicit - explicit   0.0969 0.0746 0.0560 0.0399 0.0298    0.982
    sphere  curl-free  explicit              0.0979 0.0726 0.0519 0.0389 0.0288    1.011
    sphere  div-free   implicit - explicit   0.101  0.0785 0.0602 0.0428 0.0318    0.963
    sphere  div-free   explicit              0.0945 0.0715 0.0502 0.0374 0.0282    1.009
    torus   curl-free  implicit - explicit   0.133  0.107  0.0800 0.0583 0.0420    0.935
    torus   curl-free  explicit              0.153  0.114  0.0839 0.0623 0.0445    0.991
    torus   div-free   implicit - explicit   0.136  0.108  0.0779 0.0588 0.0419    0.956
    torus   div-free   explicit              0.176  0.120  0.0922 0.0661 0.0480    1.030
    torus   harmonic   implicit - explicit   0.0548 0.0426 0.0254 0.0209 0.0151    1.059
    torus   harmonic   explicit              0.113  0.0846 0.0624 0.0469 0.0332    0.978
    ======  =========  ====================  =====================================  =====
    """
    kind = levels[0].level.kind
    hs = [t.level.h for t in levels]
    names = ["curl_free", "div_free"] + (["harmonic"] if kind == "torus" else [])
    diff_max = {"sphere": {"curl_free": 0.037, "div_free": 0.040},
                "torus": {"curl_free": 0.053, "div_free": 0.053, "harmonic": 0.019}}[kind]
    explicit_max = {"sphere": {"curl_free": 0.036, "div_free": 0.035},
                    "torus": {"curl_free": 0.056, "div_free": 0.060, "harmonic": 0.042}}[kind]
    for name in names:
        want = [mixture(t.level.on_m0)[1][name] for t in levels]
        diffs = [m0_norm(t.level, t.mix.surface[name] - getattr(t.explicit, name))
                 / m0_norm(t.level, w) for t, w in zip(levels, want, strict=True)]
        check_convergence(hs, diffs, diff_max[name], (kind, name, "implicit - explicit"))
        yard = [m0_error(t.level, getattr(t.explicit, name), w)
                for t, w in zip(levels, want, strict=True)]
        check_convergence(hs, yard, explicit_max[name], (kind, name, "explicit"))


def test_curl_free_potential_converges_to_the_function(levels):
    """The potential restricted to M0 (``surface["f0"] = B_V f``) of grad_S f is f up to a
    constant, at O(h^2) (measured sphere 0.0156 .. 0.0014, slope 2.00; torus 0.0254 ..
    0.0024, slope 1.89; relative vertex-area-weighted L2 errors after removing the means). A
    flipped sign of the potential would give errors near 2."""
    kind = levels[0].level.kind
    hs = [t.level.h for t in levels]
    errs = []
    for t in levels:
        lev, w = t.level, t.level.vertex_area
        f = lev.at_v0["f"]
        d = t.single["grad"].surface["f0"] - f
        d = d - (w * d).sum() / w.sum()
        ref = f - (w * f).sum() / w.sum()
        errs.append(float(np.sqrt((w * d ** 2).sum() / (w * ref ** 2).sum())))
    s = slope(hs, errs)
    assert s >= 1.5, (kind, s, errs)
    assert errs[-1] < 0.004, (kind, errs)


# ================================================================================ volume weights
@pytest.fixture(scope="module")
def torus_volume():
    out = []
    for res in RESOLUTIONS["torus"][:4]:
        lev = level("torus", res)
        dcp = ImplicitDecomposer(lev.band, weights="volume")
        out.append((lev, dcp.decompose(mixture(lev.on_tets)[0])))
    return out


def test_volume_weights_of_the_report_do_not_converge(torus_volume):
    """The report's M_T (tet volumes) weights each tet by its volume, whose ratio to the M0
    area inside it varies by 2-3 orders of magnitude at the grid scale on a crossing-tet band:
    rotated gradients and harmonic fields leak into Im G_phi at O(1). This pins that finding
    (docs/implicit.md): it fails if the volume weights start to converge. Measured errors on
    M0 (the mixture, resolutions 16, 22, 30, 40): curl-free 0.523, 0.430, 0.476, 0.458
    (slope 0.10), divergence-free 0.360, 0.278, 0.264, 0.270 (0.30), harmonic 0.311, 0.259,
    0.297, 0.272 (0.09)."""
    hs = [lev.h for lev, _ in torus_volume]
    for name in ("curl_free", "div_free", "harmonic"):
        errs = [m0_error(lev, res.surface[name], mixture(lev.on_m0)[1][name])
                for lev, res in torus_volume]
        assert min(errs) > 0.15 and slope(hs, errs) < 0.4, (name, slope(hs, errs), errs)


def test_volume_weights_still_converge_for_a_pure_gradient_on_the_sphere():
    """With volume weights a pure surface gradient on the sphere is still recovered at O(h)
    (nothing to leak into Im G_phi). Measured, resolutions 12, 16, 22, 30: 0.122, 0.0914,
    0.0670, 0.0489 (slope 0.995)."""
    hs, errs = [], []
    for res in RESOLUTIONS["sphere"][:4]:
        lev = level("sphere", res)
        res_v = ImplicitDecomposer(lev.band, weights="volume").decompose(lev.on_tets["grad"])
        hs.append(lev.h)
        errs.append(m0_error(lev, res_v.surface["curl_free"], lev.on_m0["grad"]))
    check_convergence(hs, errs, 0.061, "sphere, volume weights, gradient")
