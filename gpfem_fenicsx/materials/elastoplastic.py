"""Multiplicative elastoplasticity (F = Fe Fp) with explicit Sloan et al (2001) integration.

Kinematics (Simo 1998; the G-PFEM slides): the trial elastic left Cauchy-Green tensor
b_tr = f b^e_n f^T is decomposed spectrally (2x2 block + 33, see ``tensors``); the elastic
log strains eps = 1/2 ln b^e evolve in the trial principal frame by the exponential update

    eps_{n+1} = eps_tr - sum_k dlambda_k m_k,      b^e_{n+1} = sum_i exp(2 eps_i) n_i (x) n_i,

i.e. the exponential map of the seed with the flow direction m = df/dtau (associated) taken
at the substep's state (explicit).  The strain path from eps_start (ln b^e_n projected on
the trial axes) to eps_tr is integrated by the modified-Euler scheme with error control of
Sloan, Abbo & Sheng (2001):

* yield check of the trial state; if it is plastic, the elastic fraction alpha of the path
  is found by the Pegasus method (elastic -> plastic transition), also when the start is on
  the surface and the step first unloads (cos(angle(df/dtau, D deps)) < -LTOL: the path is
  scanned for the re-crossing);
* the plastic part is split into substeps dT; for each, two Euler estimates give the local
  error R = |D (deps_2 - deps_1)| / (2 |tau|); accepted when R <= STOL, and the next size
  is q dT with q = 0.9 sqrt(STOL/R) in [0.1, 1.1];
* after every accepted substep the state is drift-corrected back to the surface by the
  consistent correction dlambda = f / (a.D a + H) (Sloan et al 2001, eq. 37), repeated while
  |f| > FTOL.

Tangent (numerical, consistent): d tau / d f by central differences of the whole update with
the base run's substep sequence and drift-correction counts replayed (no error control in the
perturbed runs), so the differentiated map is smooth; step 1e-7 in f.  Elastic points use the
analytic Hencky tangent.  Newton therefore converges quadratically on the discrete update
(plane-strain block: 2 iterations a step).

Known limitations (open in the material issue):
* eps_start keeps only the diagonal of ln(b^e_n)/2 in the trial axes: the rotation of the
  principal axes within one step is dropped from the *path* (the elastic part, eps_tr, is
  exact).  Exact for fixed principal axes; first order in the axis rotation of a step
  otherwise.  The remedy is to split f itself into substeps (trial frame per substep).
* On a proportional path the error estimate is zero, so the adaptive substep count jumps
  between neighbouring inputs; the replayed tangent is then the derivative of one branch
  (axisymmetric triaxial block: 4.5 (Tresca) and 11.6 (von Mises) iterations a step).
"""

import math

import numba
import numpy as np

from .hencky import hencky_point
from .tensors import eig_sym2
from .yield_surfaces import hencky_apply_modulus, hencky_principal_stress, yield_function

MAX_SUBSTEPS = 5000
# parameter vector layout: model, E, nu, Su, H, theta_T, STOL, FTOL(relative to Su)
P_MODEL, P_E, P_NU, P_SU, P_H, P_THETA, P_STOL, P_FTOL = range(8)
FD_STEP = 1.0e-7
LTOL = 1.0e-6


@numba.njit(cache=True)
def _f_at(model, eps, kappa, lam, G, sp, tau, grad):
    hencky_principal_stress(eps, lam, G, tau)
    return yield_function(model, tau, kappa, sp[P_SU], sp[P_H], sp[P_THETA], grad)


@numba.njit(cache=True)
def _plastic_rate(model, eps, kappa, deps, lam, G, sp, out_deps_e):
    """Elastoplastic split of a strain increment: returns dlambda, writes deps^e."""
    tau = np.empty(3)
    a = np.empty(3)
    Da = np.empty(3)
    Dde = np.empty(3)
    _, Hmod = _f_at(model, eps, kappa, lam, G, sp, tau, a)
    hencky_apply_modulus(lam, G, a, Da)
    hencky_apply_modulus(lam, G, deps, Dde)
    num = a[0] * Dde[0] + a[1] * Dde[1] + a[2] * Dde[2]
    den = a[0] * Da[0] + a[1] * Da[1] + a[2] * Da[2] + Hmod
    dlam = num / den if (num > 0.0 and den > 0.0) else 0.0
    for i in range(3):
        out_deps_e[i] = deps[i] - dlam * a[i]
    return dlam


@numba.njit(cache=True)
def _drift_correct(model, eps, kappa, lam, G, sp, ftol, max_iter):
    """Consistent correction back to f = 0; returns (kappa, iterations used).

    At least one correction is always made, so that the map (and its finite-difference
    tangent) is the projected one whatever the size of the drift; with ftol < 0 exactly
    ``max_iter`` corrections are made (replay of a recorded count).
    """
    tau = np.empty(3)
    a = np.empty(3)
    Da = np.empty(3)
    used = 0
    for _ in range(max_iter):
        f, Hmod = _f_at(model, eps, kappa, lam, G, sp, tau, a)
        if used > 0 and ftol > 0.0 and abs(f) <= ftol:
            break
        hencky_apply_modulus(lam, G, a, Da)
        den = a[0] * Da[0] + a[1] * Da[1] + a[2] * Da[2] + Hmod
        dl = f / den
        for i in range(3):
            eps[i] -= dl * a[i]
        kappa += dl
        used += 1
    return kappa, used


@numba.njit(cache=True)
def _pegasus(model, eps0, deps, kappa, lam, G, sp, a0, a1, ftol):
    """Find alpha in [a0, a1] with f(eps0 + alpha deps) = 0 (f(a0) < 0 < f(a1))."""
    tau = np.empty(3)
    g = np.empty(3)
    e = np.empty(3)
    for i in range(3):
        e[i] = eps0[i] + a0 * deps[i]
    f0, _ = _f_at(model, e, kappa, lam, G, sp, tau, g)
    for i in range(3):
        e[i] = eps0[i] + a1 * deps[i]
    f1, _ = _f_at(model, e, kappa, lam, G, sp, tau, g)
    alpha = a1
    for _ in range(60):
        alpha = a1 - f1 * (a1 - a0) / (f1 - f0)
        for i in range(3):
            e[i] = eps0[i] + alpha * deps[i]
        fa, _ = _f_at(model, e, kappa, lam, G, sp, tau, g)
        if abs(fa) <= ftol:
            break
        if fa * f1 < 0.0:
            a0, f0 = a1, f1
        else:
            f0 = f0 * f1 / (f1 + fa)
        a1, f1 = alpha, fa
    return alpha


@numba.njit(cache=True)
def integrate_path(model, eps_start, eps_tr, kappa, params, replay, sub_dt, sub_drift, nsub_in):
    """Integrate the principal elastic log strains along eps_start -> eps_tr.

    In the base run (replay False) the accepted substep sizes and drift-correction counts are
    written to sub_dt / sub_drift; with replay True they are read back (no error control).
    Returns (eps (3,), kappa, number of substeps, ok).
    """
    E, nu = params[P_E], params[P_NU]
    G = E / (2.0 * (1.0 + nu))
    lam = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    sp = params
    stol = params[P_STOL]
    ftol = params[P_FTOL] * params[P_SU]
    tau = np.empty(3)
    a = np.empty(3)
    deps = np.empty(3)
    eps = np.empty(3)
    for i in range(3):
        deps[i] = eps_tr[i] - eps_start[i]
        eps[i] = eps_tr[i]
    f_tr, _ = _f_at(model, eps, kappa, lam, G, sp, tau, a)
    if f_tr <= ftol:
        return eps, kappa, 0, True
    for i in range(3):
        eps[i] = eps_start[i]
    f0, _ = _f_at(model, eps, kappa, lam, G, sp, tau, a)
    alpha = 0.0
    if f0 < -ftol:
        alpha = _pegasus(model, eps_start, deps, kappa, lam, G, sp, 0.0, 1.0, ftol)
    else:
        if f0 > ftol:  # start outside (e.g. after a transfer): correct it first
            kappa, _ = _drift_correct(model, eps, kappa, lam, G, sp, ftol, 10)
        Dd = np.empty(3)
        hencky_apply_modulus(lam, G, deps, Dd)
        _f_at(model, eps, kappa, lam, G, sp, tau, a)
        na = math.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)
        nd = math.sqrt(Dd[0] ** 2 + Dd[1] ** 2 + Dd[2] ** 2)
        cosang = (a[0] * Dd[0] + a[1] * Dd[1] + a[2] * Dd[2]) / max(na * nd, 1e-300)
        if cosang < -LTOL:  # elastic unloading, then plastic reloading within the step
            nscan = 10
            prev = 0.0
            e = np.empty(3)
            for k in range(1, nscan + 1):
                s = k / nscan
                for i in range(3):
                    e[i] = eps[i] + s * deps[i]
                fs, _ = _f_at(model, e, kappa, lam, G, sp, tau, a)
                if fs > ftol:
                    alpha = _pegasus(model, eps, deps, kappa, lam, G, sp, prev, s, ftol)
                    break
                prev = s
    for i in range(3):
        eps[i] += alpha * deps[i]
        deps[i] *= 1.0 - alpha
    T, dT = 0.0, 1.0
    nsub = 0
    d1 = np.empty(3)
    d2 = np.empty(3)
    e1 = np.empty(3)
    dsub = np.empty(3)
    diff = np.empty(3)
    t_new = np.empty(3)
    failed_before = False
    while T < 1.0 - 1e-14:
        if replay:
            if nsub >= nsub_in:
                break
            dT = sub_dt[nsub]
        for i in range(3):
            dsub[i] = dT * deps[i]
        dl1 = _plastic_rate(model, eps, kappa, dsub, lam, G, sp, d1)
        for i in range(3):
            e1[i] = eps[i] + d1[i]
        dl2 = _plastic_rate(model, e1, kappa + dl1, dsub, lam, G, sp, d2)
        for i in range(3):
            diff[i] = d2[i] - d1[i]
        if not replay:
            hencky_apply_modulus(lam, G, diff, tau)
            err_tau = math.sqrt(tau[0] ** 2 + tau[1] ** 2 + tau[2] ** 2)
            for i in range(3):
                e1[i] = eps[i] + 0.5 * (d1[i] + d2[i])
            hencky_principal_stress(e1, lam, G, t_new)
            norm = max(math.sqrt(t_new[0] ** 2 + t_new[1] ** 2 + t_new[2] ** 2), params[P_SU])
            R = max(0.5 * err_tau / norm, 1e-16)
            if R > stol and dT > 1e-6:
                q = max(0.9 * math.sqrt(stol / R), 0.1)
                dT = max(q * dT, 1e-6)
                failed_before = True
                continue
        for i in range(3):
            eps[i] += 0.5 * (d1[i] + d2[i])
        kappa += 0.5 * (dl1 + dl2)
        if replay:
            kappa, _ = _drift_correct(model, eps, kappa, lam, G, sp, -1.0, sub_drift[nsub])
        else:
            kappa, used = _drift_correct(model, eps, kappa, lam, G, sp, ftol, 10)
            if nsub >= MAX_SUBSTEPS:
                return eps, kappa, nsub, False
            sub_dt[nsub] = dT
            sub_drift[nsub] = used
        nsub += 1
        T += dT
        if not replay:
            q = min(0.9 * math.sqrt(stol / R), 1.1)
            if failed_before:
                q = min(q, 1.0)
                failed_before = False
            dT = min(max(q * dT, 1e-6), 1.0 - T)
    return eps, kappa, nsub, True


@numba.njit(cache=True)
def _trial_frame(f, be_n, bt):
    """b_tr = f b_n f^T (reduced) into bt; returns eigen (x1, x2, c, s)."""
    f11, f12, f21, f22, f33 = f[0], f[1], f[2], f[3], f[4]
    n11, n22, n12, n33 = be_n[0], be_n[1], be_n[2], be_n[3]
    g11 = f11 * n11 + f12 * n12
    g12 = f11 * n12 + f12 * n22
    g21 = f21 * n11 + f22 * n12
    g22 = f21 * n12 + f22 * n22
    bt[0] = g11 * f11 + g12 * f12
    bt[1] = g21 * f21 + g22 * f22
    bt[2] = g11 * f21 + g12 * f22
    bt[3] = f33 * f33 * n33
    return eig_sym2(bt[0], bt[1], bt[2])


@numba.njit(cache=True)
def _point(f, hist_n, params, replay, sub_dt, sub_drift, nsub_in, stress, hist_out):
    """One Gauss point: returns (ok, plastic, nsub)."""
    model = int(params[P_MODEL])
    if (f[0] * f[3] - f[1] * f[2]) * f[4] <= 0.0:
        return False, False, 0
    bt = np.empty(4)
    x1, x2, c, s = _trial_frame(f, hist_n, bt)
    if x2 <= 0.0 or bt[3] <= 0.0:
        return False, False, 0
    eps_tr = np.array([0.5 * math.log(x1), 0.5 * math.log(x2), 0.5 * math.log(bt[3])])
    # converged ln(b_n)/2 projected on the trial axes n1 = (c, s), n2 = (-s, c)
    y1, y2, c0, s0 = eig_sym2(hist_n[0], hist_n[1], hist_n[2])
    l1, l2 = 0.5 * math.log(y1), 0.5 * math.log(y2)
    L11 = l1 * c0 * c0 + l2 * s0 * s0
    L22 = l1 * s0 * s0 + l2 * c0 * c0
    L12 = (l1 - l2) * c0 * s0
    eps_start = np.array([
        c * c * L11 + 2 * c * s * L12 + s * s * L22,
        s * s * L11 - 2 * c * s * L12 + c * c * L22,
        0.5 * math.log(hist_n[3]),
    ])  # fmt: skip
    kappa_n = hist_n[4]
    eps, kappa, nsub, ok = integrate_path(
        model, eps_start, eps_tr, kappa_n, params, replay, sub_dt, sub_drift, nsub_in
    )
    if not ok:
        return False, True, nsub
    E, nu = params[P_E], params[P_NU]
    G = E / (2.0 * (1.0 + nu))
    lam = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    tau = np.empty(3)
    hencky_principal_stress(eps, lam, G, tau)
    E1_11, E1_22, E1_12 = c * c, s * s, c * s
    stress[0] = tau[0] * E1_11 + tau[1] * (1.0 - E1_11)
    stress[1] = tau[0] * E1_22 + tau[1] * (1.0 - E1_22)
    stress[2] = (tau[0] - tau[1]) * E1_12
    stress[3] = tau[2]
    b1, b2 = math.exp(2.0 * eps[0]), math.exp(2.0 * eps[1])
    hist_out[0] = b1 * E1_11 + b2 * (1.0 - E1_11)
    hist_out[1] = b1 * E1_22 + b2 * (1.0 - E1_22)
    hist_out[2] = (b1 - b2) * E1_12
    hist_out[3] = math.exp(2.0 * eps[2])
    hist_out[4] = kappa
    return True, kappa > kappa_n or nsub > 0, nsub


@numba.njit(cache=True)
def elastoplastic_update(f, history_n, params, stress, tangent, history_trial):
    """Batched update (same contract as ``hencky_update``); history = (b^e (4), kappa)."""
    n = f.shape[0]
    sub_dt = np.empty(MAX_SUBSTEPS + 1)
    sub_drift = np.zeros(MAX_SUBSTEPS + 1, dtype=np.int64)
    sp = np.empty(4)
    sm = np.empty(4)
    hp = np.empty(5)
    fp = np.empty(5)
    elastic_tangent = np.empty((4, 5))
    E, nu = params[P_E], params[P_NU]
    G = E / (2.0 * (1.0 + nu))
    lam = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    bad = 0
    for i in range(n):
        ok, plastic, nsub = _point(
            f[i], history_n[i], params, False, sub_dt, sub_drift, 0, stress[i], history_trial[i]
        )
        if not ok:
            bad += 1
            stress[i, :] = np.nan
            tangent[i, :, :] = np.nan
            continue
        if not plastic:
            hencky_point(f[i], history_n[i, :4], lam, G, sp, tangent[i], hp[:4])
            continue
        for k in range(5):
            for j in range(5):
                fp[j] = f[i, j]
            fp[k] += FD_STEP
            okp, _, _ = _point(fp, history_n[i], params, True, sub_dt, sub_drift, nsub, sp, hp)
            fp[k] -= 2.0 * FD_STEP
            okm, _, _ = _point(fp, history_n[i], params, True, sub_dt, sub_drift, nsub, sm, hp)
            if not (okp and okm):
                hencky_point(f[i], history_n[i, :4], lam, G, sp, elastic_tangent, hp[:4])
                for r in range(4):
                    tangent[i, r, k] = elastic_tangent[r, k]
                continue
            for r in range(4):
                tangent[i, r, k] = (sp[r] - sm[r]) / (2.0 * FD_STEP)
    return bad
