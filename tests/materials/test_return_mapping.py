"""The implicit (backward-Euler) return mapping in principal log strains.

Closed forms: Tresca's plane-strain flow (flat side: (tau_1 - tau_2)/2 = Su, exact in one
step), von Mises radial return with linear hardening (exact in one step against the explicit
integration at STOL 1e-10), the Cam clay undrained critical state of references.md (alpha = 0,
independent of the integrator because f = 0 and eps_v^e + eps_v^p = const hold exactly), and
first-order convergence of the stress path with the step size.  The projection itself must
converge (no explicit fallback) on every state used here.
"""

import itertools

import numpy as np
import pytest

from gpfem_fenicsx.case.schema import CamClay, Tresca, VonMises
from gpfem_fenicsx.material_test import run_material_test
from gpfem_fenicsx.materials import bind
from gpfem_fenicsx.materials.backward_euler import implicit_point, projection_workspace
from gpfem_fenicsx.materials.elasticity import HENCKY, elastic_stress
from gpfem_fenicsx.materials.sloan import trial_is_elastic, workspace
from gpfem_fenicsx.materials.yield_surfaces import yield_function, yield_scale

SU = 10.0
KAP, LAM, M = 0.016, 0.1, 1.0


def _material(spec):
    spec.validate()
    return bind(spec)


def _update(m, f, h):
    s, t, ht = np.zeros((1, 4)), np.zeros((1, 4, 5)), np.zeros_like(h)
    assert m.kernel(f, h, m.parameters, s, t, ht) == 0
    return s, t, ht


def _principal(s):
    w = np.linalg.eigvalsh(np.array([[s[0], s[2]], [s[2], s[1]]]))
    return np.array([w[1], w[0], s[3]])


@pytest.mark.parametrize("dgamma", [0.01, 0.05, 0.3])
def test_tresca_plane_strain_shear_is_on_the_flat_side_in_one_step(dgamma):
    """One large simple-shear step: (tau_1 - tau_2)/2 = Su to 1e-9, the projection converges."""
    m = _material(Tresca(E=1.0e4, nu=0.3, Su=SU, integration="implicit"))
    h = m.initial_history(1)
    f = np.array([1.0, dgamma, 0.0, 1.0, 1.0])
    s, t, ht = np.zeros(4), np.zeros((4, 5)), np.zeros(5)
    assert implicit_point(f, h[0], m.parameters, s, t, ht, True, *projection_workspace())
    tau = _principal(s)
    assert 0.5 * (tau[0] - tau[1]) == pytest.approx(SU, rel=1e-9)
    assert tau[0] >= tau[2] >= tau[1]  # the out-of-plane stress is the intermediate one
    assert ht[4] > 0.0


def test_von_mises_radial_return_matches_the_explicit_integration():
    """J2 + linear hardening, one large step from the virgin state (a radial deviatoric path):
    the radial return is exact, so it matches the explicit integration (STOL 1e-8) to 1e-6.
    """
    kw = dict(E=1.0e4, nu=0.3, Su=SU, H=200.0)
    implicit = _material(VonMises(**kw, integration="implicit"))
    explicit = _material(VonMises(**kw, tolerance=1e-8))
    h = implicit.initial_history(1)
    for f in ([1.0, 0.02, 0.0, 1.0, 1.0], [1.01, 0.004, -0.002, 0.985, 1.003]):
        f = np.array([f])
        s_i, _, h_i = _update(implicit, f, h)
        s_e, _, h_e = _update(explicit, f, h)
        assert h_i[0, 4] > 0.0
        assert np.allclose(s_i, s_e, rtol=0, atol=1e-6 * np.abs(s_e).max())
        assert h_i[0, 4] == pytest.approx(h_e[0, 4], rel=1e-6)


def _clay(**changes):
    values = dict(kappa_star=KAP, lambda_star=LAM, G0=4.0e6, p0=1.0e5, M=M, alpha=0.0,
                  sigma_v0=1.0e5, sigma_h0=1.0e5, pc0=1.0e5, integration="implicit")  # fmt: skip
    values.update(changes)
    spec = CamClay(**values)
    spec.validate()
    return spec


@pytest.mark.parametrize("R0", [1.0, 1.5, 4.0])
def test_cam_clay_undrained_critical_state(R0):
    """p'_f = p'_0 (R0/2)^L, q_f = M p'_f; on the surface q/p' = M sqrt(R0 (p0/p)^(1/L) - 1).

    Same closed form and tolerances as the explicit kernel's test; 40 steps instead of 400
    (backward Euler stays on the surface and on the undrained constraint at any step size).
    """
    r = run_material_test(_clay(pc0=R0 * 1e5), "undrained_triaxial", [0.6], 40)
    Lam = 1.0 - KAP / LAM
    p_f = 1e5 * (R0 / 2.0) ** Lam
    assert r["p"][-1] == pytest.approx(p_f, rel=1e-6)
    assert r["q"][-1] == pytest.approx(M * p_f, rel=1e-6)
    plastic = r["plastic_volumetric_strain"] != 0
    p, q = r["p"][plastic], r["q"][plastic]
    assert np.max(np.abs(q / p - M * np.sqrt(R0 * (1e5 / p) ** (1.0 / Lam) - 1.0))) < 1e-8


def test_cam_clay_path_converges_at_first_order():
    """Error in q at eps_a = 0.05 (reference: explicit STOL 1e-8, 1000 steps) halves per halving.

    Backward Euler is first order: the ratio of successive errors must be in [1.6, 2.6].
    """
    kw = dict(alpha=23.5, G0=4e5, p0=1e4, sigma_v0=5e4, sigma_h0=5e4, pc0=6e4)
    reference = _clay(**kw, integration="explicit", tolerance=1e-8)
    ref = run_material_test(reference, "undrained_triaxial", [0.05], 1000)["q"][-1]
    errors = []
    for steps in (10, 20, 40, 80):
        r = run_material_test(_clay(**kw), "undrained_triaxial", [0.05], steps)
        errors.append(abs(r["q"][-1] - ref) / ref)
    rates = [a / b for a, b in itertools.pairwise(errors)]
    assert all(1.6 < k < 2.6 for k in rates), (errors, rates)


@pytest.mark.parametrize("model", ["tresca", "von_mises", "cam_clay"])
def test_projection_converges_on_random_plastic_steps(model):
    """Random non-proportional plastic steps: the Newton projection converges, f = 0 after."""
    if model == "cam_clay":
        spec = _clay(alpha=23.5, G0=4e5, p0=1e4, sigma_v0=5e4, sigma_h0=4e4, pc0=6e4)
    else:
        spec = {"tresca": Tresca, "von_mises": VonMises}[model](
            E=1.0e4, nu=0.3, Su=SU, integration="implicit"
        )
    m = _material(spec)
    rng = np.random.default_rng(3)
    h0 = m.initial_history(1)[0]
    _, _, _, W, _, W5, _, _ = workspace(5)
    model_id = int(m.parameters[0])
    plastic = 0
    for _ in range(60):
        g = 0.03 * rng.standard_normal(5)
        f = np.array([1 + g[0], g[1], g[2], 1 + g[3], 1 + 0.3 * g[4]])
        if trial_is_elastic(f, h0, m.parameters, W, W5):
            continue
        plastic += 1
        s, t, ht = np.zeros(4), np.zeros((4, 5)), np.zeros(5)
        assert implicit_point(f, h0, m.parameters, s, t, ht, True, *projection_workspace()), f
        fval = yield_function(model_id, _principal(s), ht[4], m.parameters, np.zeros(3))[0]
        assert abs(fval) <= 1e-8 * yield_scale(model_id, ht[4], m.parameters)
        assert np.isfinite(t).all()
    assert plastic >= 30


@pytest.mark.parametrize("spec, s3_range", [
    (VonMises(E=1e4, nu=0.3, Su=SU, H=50.0), (-1.0, 1.0)),
    (Tresca(E=1e4, nu=0.3, Su=SU, H=50.0), (-0.99, 0.99)),  # flat sides: a is constant
    (Tresca(E=1e4, nu=0.3, Su=SU, H=50.0), (0.9946, 1.0)),  # rounded corner
    (Tresca(E=1e4, nu=0.3, Su=SU, H=50.0), (-1.0, -0.9946)),
    (CamClay(kappa_star=KAP, lambda_star=LAM, M=M, G0=400e3, p0=10e3, pc0=70e3,
             sigma_v0=57.5e3, sigma_h0=28.9e3), (-1.0, 1.0)),
])  # fmt: skip
def test_closed_form_return_jacobian_matches_finite_differences(spec, s3_range):
    """dR/dx of the return equations in closed form (``_jacobian_of``: von Mises, Tresca,
    Cam clay with a constant M) against central differences of R at random states (h = 1e-7
    of the unknowns' scale), to 1e-6 of the largest entry."""
    from gpfem_fenicsx.materials import backward_euler as rm

    m = _material(spec)
    params, model = m.parameters, int(m.parameters[0])
    rng = np.random.default_rng(3)
    tau, a, r, rp, rm_ = np.empty(3), np.empty(3), np.empty(5), np.empty(5), np.empty(5)
    D, J = np.empty((3, 3)), np.empty((5, 5))
    checked = 0
    while checked < 20:
        eps = 3e-3 * rng.standard_normal(3)
        mean = eps.mean()
        dev = eps - mean
        s3 = -1.5 * np.sqrt(3) * np.prod(dev) / (0.5 * dev @ dev) ** 1.5
        if not s3_range[0] <= s3 <= s3_range[1]:
            continue
        x = np.array([*eps, 0.01 * rng.random(), 1e-3 * rng.random()])
        eps_tr, q_n = eps + 1e-3 * rng.standard_normal(3), 0.0
        scale = yield_scale(model, q_n, params)
        V = np.empty((rm.N_VECTORS, 5))
        rm._jacobian_of(model, x, r, eps_tr, q_n, params, scale, np.zeros(5), tau, a, rp, rm_,
                        J, V, D)  # fmt: skip
        fd = np.empty((5, 5))
        for k in range(5):
            step = 1e-7 * max(abs(x[k]), 1e-3)
            xp, xm = x.copy(), x.copy()
            xp[k] += step
            xm[k] -= step
            rm._residual(model, xp, eps_tr, q_n, params, scale, tau, a, rp)
            rm._residual(model, xm, eps_tr, q_n, params, scale, tau, a, rm_)
            fd[:, k] = (rp - rm_) / (2 * step)
        assert np.abs(J - fd).max() <= 1e-6 * np.abs(fd).max(), (s3, J - fd)
        checked += 1


def test_tresca_corner_start_lies_on_the_sharp_edge():
    """A trial state beyond a Tresca corner starts Newton on the sharp edge: two principal
    stresses equal and (tau_max - tau_min)/2 = Su + H dlambda (closed form, de Souza Neto et
    al box 8.1).  A trial state that returns to a flat side keeps the trial start."""
    from gpfem_fenicsx.materials.backward_euler import _tresca_corner_start

    m = _material(Tresca(E=1e4, nu=0.3, Su=SU, H=50.0))
    params = m.parameters
    tau, x = np.empty(3), np.empty(5)
    # near triaxial compression (two equal principal strains) and far beyond yield
    assert _tresca_corner_start(np.array([1e-2, 1e-2 - 1e-4, -2e-2]), 0.0, params, tau, x)
    elastic_stress(HENCKY, x[:3], params, tau)
    t = np.sort(tau)
    assert min(t[2] - t[1], t[1] - t[0]) == pytest.approx(0.0, abs=1e-9 * SU)
    assert 0.5 * (t[2] - t[0]) == pytest.approx(SU + 50.0 * x[4], rel=1e-12)
    assert x[3] == pytest.approx(x[4]) and x[4] > 0.0
    # plane strain shear (middle stress halfway): a flat-side return
    assert not _tresca_corner_start(np.array([1e-2, -1e-2, 0.0]), 0.0, params, tau, x)


@pytest.mark.parametrize("spec, hoop", [
    (VonMises(E=1e4, nu=0.3, Su=SU, H=50.0), 0.3),
    (VonMises(E=1e4, nu=0.3, Su=SU), 0.3),
    (Tresca(E=1e4, nu=0.3, Su=SU, H=50.0), 0.0),  # plane strain: the flat sides
    (Tresca(E=1e4, nu=0.3, Su=SU), 0.3),  # sides and corners
])  # fmt: skip
def test_closed_form_return_is_the_newton_projection(spec, hoop):
    """The closed-form returns (von Mises radial return, Tresca's flat side) give the state and
    the algorithmic modulus D_alg of the Newton projection (``project`` and J^-1) to 1e-10,
    and a Tresca state the closed form refuses (a corner) is one where Newton leaves the
    flat side (|theta| > theta_T or the principal order changes)."""
    from gpfem_fenicsx.materials import backward_euler as rm

    m = _material(spec)
    params, model = m.parameters, int(m.parameters[0])
    rng = np.random.default_rng(5)
    V, M5, M3 = rm.projection_workspace()
    tau, x_closed, D_closed = np.empty(3), np.empty(5), np.empty((3, 3))
    closed = refused = 0
    for _ in range(200):
        g = 4e-3 * rng.standard_normal(3)
        eps_tr = np.array([g[0], g[1], hoop * g[2]])
        q_n = 0.02 * rng.random()
        x = np.empty(5)
        if rm.project(model, eps_tr, q_n, params, x, M5[0], V, M5) < 0 or x[4] <= 0.0:
            continue
        D_newton = np.empty((3, 3))
        assert rm.projected_modulus(0, x, params, M5[0], M3[0], M3[1], D_newton, V[rm.V_COL],
                                    V[rm.V_RHS], M5[1])  # fmt: skip
        if rm.closed_form_return(model, eps_tr, q_n, params, tau, x_closed, D_closed):
            closed += 1
            assert np.allclose(x_closed, x, rtol=0, atol=1e-10 * np.abs(x).max())
            assert np.allclose(D_closed, D_newton, rtol=0, atol=1e-10 * np.abs(D_newton).max())
        else:
            refused += 1
            assert model == rm.TRESCA
            elastic_stress(HENCKY, x[:3], params, tau)
            t = np.sort(tau)
            d = t - t.mean()
            sin3 = -1.5 * np.sqrt(3) * np.prod(d) / (0.5 * d @ d) ** 1.5
            assert abs(sin3) > params[rm.P_CORNER_SIN3] - 1e-9
    assert closed >= 50
    if model == rm.VON_MISES:
        assert refused == 0


@pytest.mark.parametrize("H", [0.0, 50.0])
def test_tresca_corner_return_is_the_newton_projection(H):
    """The reduced corner return (deviatoric stress and dlambda, Sherman-Morrison steps) gives
    the state and D_alg of the general five-unknown projection (``project`` and J^-1) on
    every Tresca trial state the flat-side closed form refuses: the state to 1e-12, D_alg to
    1e-10 (the round-off of J^-1 by elimination; the closed forms' test uses the same)."""
    from gpfem_fenicsx.materials import backward_euler as rm

    m = _material(Tresca(E=1e4, nu=0.3, Su=SU, H=H))
    params = m.parameters
    rng = np.random.default_rng(11)
    V, M5, M3 = rm.projection_workspace()
    tau, x_side, D_side = np.empty(3), np.empty(5), np.empty((3, 3))
    x_corner, D_corner = np.empty(5), np.empty((3, 3))
    corners = 0
    for _ in range(300):
        g = 4e-3 * rng.standard_normal(3)
        eps_tr, q_n = np.array([g[0], g[1], 0.3 * g[2]]), 0.02 * rng.random()
        if rm.closed_form_return(rm.TRESCA, eps_tr, q_n, params, tau, x_side, D_side):
            continue
        x = np.empty(5)
        if rm.project(rm.TRESCA, eps_tr, q_n, params, x, M5[0], V, M5) < 0 or x[4] <= 0.0:
            continue  # elastic
        D = np.empty((3, 3))
        assert rm.projected_modulus(0, x, params, M5[0], M3[0], M3[1], D, V[rm.V_COL],
                                    V[rm.V_RHS], M5[1])  # fmt: skip
        assert rm.tresca_corner_return(eps_tr, q_n, params, x_corner, D_corner, V)
        corners += 1
        assert np.abs(x_corner - x).max() <= 1e-12 * np.abs(x).max()
        assert np.abs(D_corner - D).max() <= 1e-10 * np.abs(D).max()
    assert corners >= 100
