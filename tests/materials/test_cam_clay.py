"""Mesh-free tests of hyperelastic Modified Cam clay (Houlsby elasticity, Sloan / IMPLEX).

References: ../shared/references.md "Modified Cam Clay at a Gauss point" (NCL/URL, undrained
critical state for alpha = 0); for alpha > 0 the critical-state equations are solved here
(scipy); the stress path is checked against an independent backward-Euler return mapping
written in this file (numpy + scipy, sharing no code with the kernels).
"""

import itertools
import math

import numpy as np
import pytest
from scipy.optimize import fsolve

from gpfem_fenicsx.case import CaseError
from gpfem_fenicsx.case.schema import CamClay
from gpfem_fenicsx.material_test import run_material_test
from gpfem_fenicsx.materials import bind

# Seed-like soil (kPa scaled to Pa); alpha = 0 where the closed forms need it
KAP, LAM, M = 0.016, 0.1, 1.0
SOIL = dict(kappa_star=KAP, lambda_star=LAM, G0=4.0e6, p0=1.0e5, M=M)


def _spec(**changes):
    values = {**SOIL, "alpha": 0.0, "sigma_v0": 1.0e5, "sigma_h0": 1.0e5, "pc0": 1.0e5}
    values.update(changes)
    spec = CamClay(**values)
    spec.validate()
    return spec


def test_isotropic_compression_follows_ncl_and_url():
    """ln J = -lambda* ln(p/p0) on loading and -kappa* ln(p/p_max) on unloading (Kirchhoff p).

    Closed form exact for any alpha on an isotropic path (no deviatoric strain); tolerance 1e-9
    in ln J (the issue asks for 1e-6).
    """
    r = run_material_test(_spec(alpha=23.5), "isotropic", [0.1, 0.05], 50)
    J = np.exp(-r["eps_v"])
    p_kirchhoff = r["p"] * J
    load, unload = slice(0, 51), slice(50, None)
    assert np.max(np.abs(-np.log(J[load]) - LAM * np.log(p_kirchhoff[load] / 1e5))) < 1e-9
    p_max = p_kirchhoff[50]
    drop = -np.log(J[unload]) + np.log(J[50])
    assert np.max(np.abs(drop - KAP * np.log(p_kirchhoff[unload] / p_max))) < 1e-9
    assert np.max(np.abs(r["pc"][load] - p_kirchhoff[load])) < 1e-6 * p_max  # on the NCL
    assert np.all(r["pc"][unload] == pytest.approx(r["pc"][50], rel=1e-12))  # URL elastic


@pytest.mark.parametrize("R0", [1.0, 1.5, 4.0])
def test_undrained_triaxial_reaches_the_critical_state_alpha_zero(R0):
    """p'_f = p'_0 (R0/2)^L, q_f = M p'_f; on the surface q/p' = M sqrt(R0 (p0/p)^(1/L) - 1)."""
    r = run_material_test(_spec(pc0=R0 * 1e5), "undrained_triaxial", [0.6], 400)
    Lam = 1.0 - KAP / LAM
    p_f = 1e5 * (R0 / 2.0) ** Lam
    assert r["p"][-1] == pytest.approx(p_f, rel=1e-8)
    assert r["q"][-1] == pytest.approx(M * p_f, rel=1e-8)
    assert np.max(np.abs(r["eps_v"])) < 1e-13  # isochoric
    plastic = r["plastic_volumetric_strain"] != 0
    p, q = r["p"][plastic], r["q"][plastic]
    assert np.max(np.abs(q / p - M * np.sqrt(R0 * (1e5 / p) ** (1.0 / Lam) - 1.0))) < 1e-8


def test_undrained_critical_state_with_shear_coupling():
    """alpha = 23.5: the final state solves p' = pc/2, q = M p', eps_v^e + eps_v^p = eps_v0^e."""
    kw = dict(alpha=23.5, G0=4.0e5, p0=1.0e4, sigma_v0=5e4, sigma_h0=5e4, pc0=6e4)
    spec = _spec(**kw)
    eps0 = 0.5 * np.log(bind(spec).initial_row[[0, 1, 3]])
    ev0 = eps0.sum()

    def equations(x):
        eve, S, ln_pc = x
        pc = math.exp(ln_pc)
        w = kw["p0"] * math.exp(-eve / KAP)
        p = w * (1 + kw["alpha"] * S / KAP)
        q = math.sqrt(6 * S) * (kw["G0"] + kw["alpha"] * w)
        evp = -(LAM - KAP) * math.log(pc / kw["pc0"])
        return [p / (pc / 2) - 1, q / (M * p) - 1, 10 * (eve + evp - ev0)]

    _, _, ln_pc = fsolve(equations, [ev0, 1e-4, math.log(kw["pc0"])], xtol=1e-13)
    p_f = math.exp(ln_pc) / 2  # 33800.9 Pa for these parameters
    r = run_material_test(spec, "undrained_triaxial", [0.6], 400)
    assert r["p"][-1] == pytest.approx(p_f, rel=1e-7)
    assert r["q"][-1] == pytest.approx(M * p_f, rel=1e-7)


# --------------------------------------------------------------- independent implicit path
def _houlsby(eps, alpha, G0, p0):
    ev = eps.sum()
    e = eps - ev / 3
    S = e @ e
    w = p0 * np.exp(-ev / KAP)
    return -w * (1 + alpha * S / KAP) + 2 * (G0 + alpha * w) * e


def _mcc(tau, pc):
    p = -tau.mean()
    s = tau - tau.mean()
    q2 = 1.5 * (s @ s)
    return q2 / M**2 + p * (p - pc), 3 * s / M**2 - (2 * p - pc) / 3


def _implicit_undrained(kw, eps_a, steps):
    """Backward-Euler closest-point return in principal log strains (fixed triaxial axes)."""
    from scipy.optimize import root

    spec = _spec(**kw)
    eps = 0.5 * np.log(bind(spec).initial_row[[0, 1, 3]])
    evp = 0.0
    out = []
    d = eps_a / steps

    def pc_of(v):
        return kw["pc0"] * np.exp(-v / (LAM - KAP))

    for _ in range(steps):
        eps_tr = eps + np.array([0.5 * d, -d, 0.5 * d])
        tau_tr = _houlsby(eps_tr, kw["alpha"], kw["G0"], kw["p0"])
        if _mcc(tau_tr, pc_of(evp))[0] <= 0:
            eps = eps_tr
        else:

            def residual(x, eps_tr=eps_tr, evp_n=evp):
                e, dlam, v = x[:3], x[3], x[4]
                tau = _houlsby(e, kw["alpha"], kw["G0"], kw["p0"])
                f, a = _mcc(tau, pc_of(v))
                pc = pc_of(v)
                return np.concatenate(
                    [e - eps_tr + dlam * a, [f / pc**2, v - evp_n - dlam * a.sum()]]
                )

            sol = root(residual, np.concatenate([eps, [1e-12, evp]]), tol=1e-13, method="hybr")
            assert np.max(np.abs(residual(sol.x))) < 1e-11
            eps, evp = sol.x[:3], sol.x[4]
        tau = _houlsby(eps, kw["alpha"], kw["G0"], kw["p0"])
        out.append((-tau.mean(), math.sqrt(1.5 * np.sum((tau - tau.mean()) ** 2))))
    return np.array(out)


def test_stress_path_against_independent_implicit_integration():
    """Lightly overconsolidated coupled clay: the explicit path equals the implicit one.

    Backward Euler is first order in the step: its difference to the explicit result
    (STOL = 1e-8) falls ~4x from 200 to 800 steps, and the Richardson extrapolation
    (4 I_800 - I_200)/3 matches the explicit path to 5e-5 p'_0 at every common point
    (measured 2e-5, at the elastic-plastic transition; the raw 800-step difference is 5e-4).
    """
    kw = dict(alpha=23.5, G0=4.0e5, p0=1.0e4, sigma_v0=5e4, sigma_h0=5e4, pc0=6e4)
    ref = run_material_test(_spec(**kw, tolerance=1e-8), "undrained_triaxial", [0.1], 800)
    ref_pq = np.stack([ref["p"], ref["q"]], axis=1)[1:][3::4]  # the 200-step grid
    coarse = _implicit_undrained(kw, 0.1, 200)
    fine = _implicit_undrained(kw, 0.1, 800)[3::4]
    err_coarse = np.max(np.abs(coarse - ref_pq)) / 5e4
    err_fine = np.max(np.abs(fine - ref_pq)) / 5e4
    assert 3.0 < err_coarse / err_fine < 5.0, (err_coarse, err_fine)
    assert np.max(np.abs((4 * fine - coarse) / 3 - ref_pq)) / 5e4 < 5e-5


# ----------------------------------------------------------------------------- integration
def test_drift_stays_below_the_tolerance_after_every_step():
    """|f| / pc^2 <= FTOL at every plastic state of a drained triaxial and a simple shear."""
    for path in ("drained_triaxial", "simple_shear"):
        spec = _spec(alpha=23.5, G0=4e5, p0=1e4, sigma_v0=5e4, sigma_h0=5e4, pc0=6e4)
        r = run_material_test(spec, path, [0.2], 100)
        plastic = r["plastic_volumetric_strain"] != 0
        assert plastic.sum() > 50
        assert np.max(np.abs(r["yield_ratio"][plastic])) <= spec.yield_tolerance
        assert np.all(r["yield_ratio"][~plastic] <= spec.yield_tolerance)


def test_substep_error_decreases_with_tolerance():
    """One large undrained step (eps_a = 2 %): the error against STOL = 1e-8 falls with STOL.

    The update runs the error-controlled count rounded up to a power of two, uniformly, so
    neighbouring tolerances may share a plan: the error never grows and falls 100-fold.
    """
    kw = dict(alpha=23.5, G0=4e5, p0=1e4, sigma_v0=5e4, sigma_h0=5e4, pc0=6e4)
    ref = run_material_test(_spec(**kw, tolerance=1e-8), "undrained_triaxial", [0.02], 1)
    errors = []
    for tol in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6):
        r = run_material_test(_spec(**kw, tolerance=tol), "undrained_triaxial", [0.02], 1)
        errors.append(abs(r["q"][-1] - ref["q"][-1]) / ref["q"][-1])
    assert all(b <= a for a, b in itertools.pairwise(errors)), errors
    assert errors[-1] < 1e-2 * errors[0] and errors[-1] < 1e-5


def test_lode_dependent_slope_in_extension():
    """With M(theta) of Sheng et al (2000), triaxial extension ends at q = M_e p'_f."""
    spec = _spec(lode="sheng")
    r = run_material_test(spec, "undrained_triaxial", [-0.8], 400)
    sin_phi = 3 * M / (6 + M)
    Me = M * (3 - sin_phi) / (3 + sin_phi)
    p_f = 1e5 * 0.5 ** (1 - KAP / LAM)  # alpha = 0: independent of M
    assert r["p"][-1] == pytest.approx(p_f, rel=1e-6)
    assert r["q"][-1] == pytest.approx(Me * p_f, rel=1e-6)
    compression = run_material_test(spec, "undrained_triaxial", [0.6], 400)
    assert compression["q"][-1] == pytest.approx(M * p_f, rel=1e-6)


def test_implex_converges_to_explicit_as_the_step_shrinks():
    """IMPLEX error in q at eps_a = 0.05 falls at least linearly with the step size.

    (Oliver et al 2008 prove first order; on this smooth hardening path the extrapolation
    error cancels to second order: measured ratios ~4.1 per halving.)
    """
    kw = dict(alpha=23.5, G0=4e5, p0=1e4, sigma_v0=5e4, sigma_h0=5e4, pc0=6e4)
    ref = run_material_test(_spec(**kw), "undrained_triaxial", [0.05], 1000)["q"][-1]
    errors = []
    for steps in (25, 50, 100, 200):
        r = run_material_test(_spec(**kw, integration="implex"), "undrained_triaxial",
                              [0.05], steps)  # fmt: skip
        errors.append(abs(r["q"][-1] - ref) / ref)
    rates = [a / b for a, b in itertools.pairwise(errors)]
    assert all(k > 1.8 for k in rates), (errors, rates)
    assert errors[-1] < 5e-3


# ----------------------------------------------------------------------------- set-up
def test_initial_stress_and_ocr():
    """b^e_0 reproduces (sigma'_v0, sigma'_h0); pc0 = OCR p_y when pc0 is not given."""
    spec = CamClay(**SOIL, alpha=23.5, sigma_v0=57.5e3, K0=28.9 / 57.5, OCR=1.12)
    spec.validate()
    p, q = (57.5e3 + 2 * 28.9e3) / 3, 57.5e3 - 28.9e3
    assert spec.preconsolidation_pressure == pytest.approx(1.12 * (p + q**2 / (M**2 * p)))
    r = run_material_test(spec, "isotropic", [0.0], 1)
    assert r["sigma_yy"][0] == pytest.approx(-57.5e3, rel=1e-12)
    assert r["sigma_xx"][0] == pytest.approx(-28.9e3, rel=1e-12)
    assert r["sigma_zz"][0] == pytest.approx(-28.9e3, rel=1e-12)


@pytest.mark.parametrize(
    "changes, key",
    [
        ({"lambda_star": 0.01}, "material.lambda_star"),
        ({"pc0": 5e4}, "material.pc0"),
        ({"sigma_v0": 0.0, "sigma_h0": 0.0}, "material.sigma_v0"),
        ({"OCR": 0.5, "pc0": 0.0}, "material.OCR"),
        ({"G0": 0.0, "alpha": 1.0}, "material.G0"),
        ({"K0": 0.5}, "material.K0"),
        ({"integration": "runge_kutta"}, "material.integration"),
    ],
)
def test_bad_parameters_name_the_key(changes, key):
    with pytest.raises(CaseError) as err:
        _spec(**changes)
    assert err.value.key == key


def test_prescribed_deformation_history_matches_the_path_driver():
    """run_deformation_history with the undrained-triaxial F(t) gives the same table."""
    from gpfem_fenicsx.material_test import run_deformation_history

    spec = _spec(pc0=1.5e5)
    eps = np.linspace(0, 0.2, 41)[1:]
    F = np.stack([np.exp(eps / 2), 0 * eps, 0 * eps, np.exp(-eps), np.exp(eps / 2)], axis=1)
    by_gradient = run_deformation_history(spec, F)
    by_path = run_material_test(spec, "undrained_triaxial", [0.2], 40)
    for key in ("p", "q", "eps_q", "pc"):
        assert np.allclose(by_gradient[key], by_path[key], rtol=1e-9, atol=1e-9), key


def test_unloading_then_reloading_within_one_step():
    """From yield in undrained compression, one large extension step crosses the elastic
    domain (Sloan's unloading scan + Pegasus) and ends on the surface in extension."""
    spec = _spec(pc0=1.5e5)
    loaded = run_material_test(spec, "undrained_triaxial", [0.02], 20)
    assert loaded["plastic_volumetric_strain"][-1] != 0.0
    assert loaded["sigma_yy"][-1] < loaded["sigma_xx"][-1]  # compression: vertical larger
    both = run_material_test(spec, "undrained_triaxial", [0.02, -0.06], 20)
    reversal = run_material_test(spec, "undrained_triaxial", [0.02, -0.06], 1)  # one step back
    for r in (both, reversal):
        assert r["sigma_yy"][-1] > r["sigma_xx"][-1]  # extension
        assert abs(r["yield_ratio"][-1]) <= spec.yield_tolerance
        assert r["plastic_volumetric_strain"][-1] != r["plastic_volumetric_strain"][-2]


def test_the_compression_indices_are_slopes_on_the_kirchhoff_mean_stress():
    """Isotropic loading on the normal compression line, then elastic unloading (alpha = 0):
    d eps_v / d ln(J p') is lambda* and kappa* exactly (the laws' measure), and against the
    Cauchy p' that ``material-test`` prints, lambda* / (1 + lambda*) and kappa* / (1 + kappa*)."""
    from gpfem_fenicsx.case.schema import CamClay
    from gpfem_fenicsx.material_test import compression_slopes, run_material_test

    spec = CamClay(sigma_v0=1e5, sigma_h0=1e5, alpha=0.0, kappa_star=0.016, lambda_star=0.1)
    loading = run_material_test(spec, "isotropic", [0.1], 40)
    laws, cauchy = compression_slopes(loading, 40)
    assert laws == pytest.approx(0.1, rel=1e-6) and cauchy == pytest.approx(0.1 / 1.1, rel=1e-6)
    unloading = run_material_test(spec, "isotropic", [0.1, 0.08], 40)
    laws, cauchy = compression_slopes(unloading, 40)
    assert laws == pytest.approx(0.016, rel=1e-6)
    assert cauchy == pytest.approx(0.016 / 1.016, rel=1e-6)
