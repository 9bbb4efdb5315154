"""Implicit (backward-Euler) return mapping in principal elastic log strains.

The exponential-map closest-point projection of Simo (1992) and Borja & Tamagnini (1998)
(de Souza Neto et al 2008, sec 14.4).  With the trial b_tr = f b^e_n f^T and its principal
log strains eps_tr = 1/2 ln x_tr, associated flow coaxial with b_tr gives one implicit step
in the three principal values, whatever the rotation of the step:

    eps = eps_tr - dlambda a(tau(eps), q),      a = df/dtau
    q   = q_n + dlambda h(tau(eps), q)
    f(tau(eps), q) = 0

then tau = sum_i tau_i(eps) n_i (x) n_i and b^e = sum_i exp(2 eps_i) n_i (x) n_i with the
trial directions n_i.  The five equations in x = (eps, q, dlambda) are solved by Newton
with a backtracking line search on |R|.  The Jacobian dR/dx is in closed form for von Mises
and Tresca (``_analytic_jacobian``: their flow direction's derivative is a rank-one tensor in
the deviatoric plane, ``yield_surfaces.flow_curvature``) and formed by forward differences of
R for Cam clay (Houlsby elasticity, pc(q), the Lode-dependent M).  The consistent tangent
follows from the implicit function theorem: d eps / d eps_tr = [J^-1]_(0:3, 0:3), so the
algorithmic principal modulus is D_alg = D(eps) [J^-1]_(0:3, 0:3), and d tau / d f is the
isotropic tensor-function derivative (``tensors.isotropic_tangent``) with D_alg and the
trial eigenvalues.  Where the solution itself has a closed form (von Mises with Hencky
elasticity and linear hardening; a Tresca return to a flat side), ``closed_form_return``
writes it and D_alg without Newton; a Tresca return to a rounded corner is a Newton in the
deviatoric stress and dlambda only, with closed-form steps (``tresca_corner_return``), and
the five-unknown ``project`` takes over where that one does not converge.

For Tresca's flat sides (plane strain) and von Mises with linear hardening the projection is
exact for the whole step; elsewhere it is first order in the step, like any backward-Euler
update.  A point whose Newton iteration fails (no convergence, dlambda < 0) falls back to the
explicit Sloan update of ``sloan``.
"""

import math

import numba
import numpy as np

from .elasticity import HENCKY, elastic_modulus, elastic_stress
from .hencky import hyperelastic_point, point_workspace, spin_modulus
from .layout import (
    P_CORNER_SIN3,
    P_FTOL,
    P_HARDENING,
    P_KAPPA_STAR,
    P_LAMBDA_STAR,
    P_LAME,
    P_LODE_FIT,
    P_M,
    P_MODEL,
    P_SHEAR,
    P_SU,
    P_TANGENT,
)  # fmt: skip
from .sloan import (
    elastic_law,
    plastic_point,
    replayed_tangent,
    trial_is_elastic,
    workspace,
)
from .tensors import eig_sym2, from_principal, isotropic_tangent, push_forward
from .yield_surfaces import (
    CAM_CLAY,
    SQRT3,
    TRESCA,
    VON_MISES,
    flow_curvature,
    preconsolidation,
    yield_function,
    yield_scale,
)

MAX_ITERATIONS = 40
JACOBIAN_STEP = 1.0e-8  # forward-difference step relative to the unknown's scale


@numba.njit(cache=True)
def _residual(model, x, eps_tr, q_n, params, f_scale, tau, a, r):
    """R(x) of the backward-Euler return (module docstring), f scaled by f_scale."""
    eps = x[:3]
    elastic_stress(elastic_law(model), eps, params, tau)
    f, _, h = yield_function(model, tau, x[3], params, a)
    for i in range(3):
        r[i] = eps[i] - eps_tr[i] + x[4] * a[i]
    r[3] = x[3] - q_n - x[4] * h
    r[4] = f / f_scale


@numba.njit(cache=True)
def _norm(r):
    return math.sqrt(r[0] ** 2 + r[1] ** 2 + r[2] ** 2 + r[3] ** 2 + r[4] ** 2)


@numba.njit(cache=True)
def _jacobian(model, x, r, eps_tr, q_n, params, f_scale, steps, tau, a, rp, xp, J):
    """dR/dx by forward differences from R(x) = r (column k uses the step ``steps[k]``)."""
    for k in range(5):
        for i in range(5):
            xp[i] = x[i]
        xp[k] = x[k] + steps[k]
        _residual(model, xp, eps_tr, q_n, params, f_scale, tau, a, rp)
        for i in range(5):
            J[i, k] = (rp[i] - r[i]) / steps[k]


@numba.njit(cache=True)
def _analytic_jacobian(model, x, eps_tr, q_n, params, f_scale, tau, a, direction, D, J):
    """dR/dx in closed form for von Mises and Tresca (Hencky elasticity, h = 1, a(tau)).

    d a / d tau = c e e^T (``yield_surfaces.flow_curvature``), so with tau = D eps:
    dR_eps/deps = 1 + dlambda c e (e^T D), dR_eps/ddlambda = a, dR_q/dq = 1,
    dR_q/ddlambda = -h, dR_f/deps = a^T D / f_scale, dR_f/dq = -Hmod / f_scale.
    """
    eps = x[:3]
    law = elastic_law(model)
    elastic_stress(law, eps, params, tau)
    _, Hmod, h = yield_function(model, tau, x[3], params, a)
    elastic_modulus(law, eps, params, D)
    c = flow_curvature(model, tau, params, direction) * x[4]
    for k in range(3):
        eD = direction[0] * D[0, k] + direction[1] * D[1, k] + direction[2] * D[2, k]
        aD = a[0] * D[0, k] + a[1] * D[1, k] + a[2] * D[2, k]
        for i in range(3):
            J[i, k] = (1.0 if i == k else 0.0) + c * direction[i] * eD
        J[3, k] = 0.0
        J[4, k] = aD / f_scale
    for i in range(3):
        J[i, 3] = 0.0
        J[i, 4] = a[i]
    J[3, 3], J[3, 4] = 1.0, -h
    J[4, 3], J[4, 4] = -Hmod / f_scale, 0.0


@numba.njit(cache=True)
def _cam_clay_jacobian(model, x, params, f_scale, tau, a, D, J):
    """dR/dx in closed form for Cam clay with a constant M (Houlsby elasticity).

    f = 3 J2 / M^2 + p (p - pc(q)), a = 3 s / M^2 - (2 p - pc)/3 1, h = -(2 p - pc), so
    da/dtau = (3 / M^2)(1 - 1 1^T / 3) + (2/9) 1 1^T, da/dq = pc' / 3 1, dh/dtau = 2/3 1,
    dh/dq = pc', df/dq = -p pc' with pc' = -pc / (lambda* - kappa*).
    """
    eps = x[:3]
    law = elastic_law(model)
    elastic_stress(law, eps, params, tau)
    _, _, h = yield_function(model, tau, x[3], params, a)
    elastic_modulus(law, eps, params, D)
    M2 = params[P_M] ** 2
    dpc = -preconsolidation(x[3], params) / (params[P_LAMBDA_STAR] - params[P_KAPPA_STAR])
    p = -(tau[0] + tau[1] + tau[2]) / 3.0
    dl = x[4]
    for k in range(3):
        column = D[0, k] + D[1, k] + D[2, k]
        aD = a[0] * D[0, k] + a[1] * D[1, k] + a[2] * D[2, k]
        for i in range(3):
            # (3/M^2)(D_ik - column/3) + (2/9) column
            dadeps = 3.0 / M2 * (D[i, k] - column / 3.0) + 2.0 / 9.0 * column
            J[i, k] = (1.0 if i == k else 0.0) + dl * dadeps
        J[3, k] = -dl * 2.0 / 3.0 * column
        J[4, k] = aD / f_scale
    for i in range(3):
        J[i, 3] = dl * dpc / 3.0
        J[i, 4] = a[i]
    J[3, 3], J[3, 4] = 1.0 - dl * dpc, -h
    J[4, 3], J[4, 4] = -p * dpc / f_scale, 0.0


@numba.njit(cache=True)
def _jacobian_of(model, x, r, eps_tr, q_n, params, f_scale, steps, tau, a, rp, xp, J, V, D):
    """dR/dx: closed form, or forward differences for the Lode-dependent Cam clay.

    The closed forms cover von Mises, Tresca and Cam clay with a constant M.
    """
    if model == CAM_CLAY:
        if params[P_LODE_FIT] > 0.5:
            _jacobian(model, x, r, eps_tr, q_n, params, f_scale, steps, tau, a, rp, xp, J)
        else:
            _cam_clay_jacobian(model, x, params, f_scale, tau, a, D, J)
    else:
        _analytic_jacobian(model, x, eps_tr, q_n, params, f_scale, tau, a, V[V_DIR, :3], D, J)


@numba.njit(cache=True)
def _solve5(J, b, out, A):
    """Solve J out = b by Gaussian elimination with partial pivoting; False if singular/NaN."""
    for i in range(5):
        for j in range(5):
            A[i, j] = J[i, j]
        out[i] = b[i]
    for k in range(5):
        p = k
        for i in range(k + 1, 5):
            if abs(A[i, k]) > abs(A[p, k]):
                p = i
        pivot = A[p, k]
        if not (abs(pivot) > 1e-300) or not math.isfinite(pivot):
            return False
        if p != k:
            for j in range(5):
                A[k, j], A[p, j] = A[p, j], A[k, j]
            out[k], out[p] = out[p], out[k]
        for i in range(k + 1, 5):
            m = A[i, k] / pivot
            for j in range(k, 5):
                A[i, j] -= m * A[k, j]
            out[i] -= m * out[k]
    for k in range(4, -1, -1):
        acc = out[k]
        for j in range(k + 1, 5):
            acc -= A[k, j] * out[j]
        out[k] = acc / A[k, k]
    for k in range(5):
        if not math.isfinite(out[k]):
            return False
    return True


@numba.njit(cache=True)
def _tresca_trial(eps_tr, q_n, params, tau):
    """The trial Tresca state with Hencky elasticity: (hi, mid, lo, k_n, f_tr).

    Writes tau = tau(eps_tr); hi, mid, lo index the largest, middle and smallest principal
    stresses (hi = -1 if all three are equal); k_n = Su + H q_n; f_tr = (tau_hi - tau_lo)/2 - k_n.
    """
    elastic_stress(HENCKY, eps_tr, params, tau)
    k_n = params[P_SU] + params[P_HARDENING] * q_n
    hi = 0
    lo = 0
    for i in range(1, 3):
        if tau[i] > tau[hi]:
            hi = i
        if tau[i] < tau[lo]:
            lo = i
    if hi == lo:
        return -1, -1, -1, k_n, 0.0
    return hi, 3 - hi - lo, lo, k_n, 0.5 * (tau[hi] - tau[lo]) - k_n


@numba.njit(cache=True)
def _tresca_corner_start(eps_tr, q_n, params, tau, x):
    """Start at the sharp Tresca edge when the trial state returns to a corner.

    With Hencky elasticity the flat-side return is (tau_1 - tau_3)/2 = k, dlambda =
    f_tr / (G + H), tau_1 -= G dlambda, tau_3 += G dlambda (principal values sorted).  If that
    breaks the order, the return is to the edge tau_1 = tau_2 (or tau_2 = tau_3): two
    multipliers from [[G + H, G/2 + H], [G/2 + H, G + H]] (dl_a, dl_b) = (f_a, f_b) (de Souza
    Neto et al 2008, box 8.1, with f = (tau_i - tau_j)/2 - k).  Newton on the rounded surface
    cycles between the flat sides from the trial state; from the edge it converges at once.
    Writes x = (eps, q_n + dl_a + dl_b, dl_a + dl_b) and returns True for a corner return.
    """
    G, H = params[P_SHEAR], params[P_HARDENING]
    hi, mid, lo, k_n, f_main = _tresca_trial(eps_tr, q_n, params, tau)
    if hi < 0 or f_main <= 0.0:
        return False
    dl = f_main / (G + H)
    if tau[hi] - G * dl >= tau[mid] and tau[lo] + G * dl <= tau[mid]:
        return False  # a flat side: Newton is exact in one iteration from the trial state
    upper = tau[hi] - G * dl < tau[mid]  # the edge tau_hi = tau_mid, else tau_mid = tau_lo
    if upper:
        other_f = 0.5 * (tau[mid] - tau[lo]) - k_n
    else:
        other_f = 0.5 * (tau[hi] - tau[mid]) - k_n
    a11, a12 = G + H, 0.5 * G + H
    det = a11 * a11 - a12 * a12
    dl_a = (a11 * f_main - a12 * other_f) / det
    dl_b = (a11 * other_f - a12 * f_main) / det
    if dl_a < 0.0 or dl_b < 0.0:
        return False
    for i in range(3):
        x[i] = eps_tr[i]
    # plastic strains: dl_a (1/2)(e_hi - e_lo) + dl_b (1/2)(e_mid - e_lo) or (1/2)(e_hi - e_mid)
    x[hi] -= 0.5 * dl_a
    x[lo] += 0.5 * dl_a
    if upper:
        x[mid] -= 0.5 * dl_b
        x[lo] += 0.5 * dl_b
    else:
        x[hi] -= 0.5 * dl_b
        x[mid] += 0.5 * dl_b
    x[4] = dl_a + dl_b
    x[3] = q_n + x[4]
    return True


@numba.njit(cache=True)
def _von_mises_return(eps_tr, q_n, params, x, D_alg):
    """Radial return of von Mises with Hencky elasticity and linear hardening, in closed form.

    With e_tr the deviatoric trial strain, q_tr = sqrt(J2(tau_tr)) = sqrt(2) G |e_tr| and
    k_n = Su + H q_n, the return equations of the module docstring have the exact solution
    dlambda = (q_tr - k_n) / (sqrt(3) G + H), eps = tr(eps_tr)/3 + beta e_tr with
    beta = 1 - sqrt(3) G dlambda / q_tr, and the algorithmic modulus
    D_alg = K 1 1^T + 2 G beta (I - 1 1^T / 3) - 2 G c (k_n / q_tr) n n^T,
    c = sqrt(3) G / (sqrt(3) G + H), n = e_tr / |e_tr| (Simo & Hughes 1998, box 3.2, in
    principal log strains).  Writes x = (eps, q, dlambda) and D_alg; False (nothing usable)
    if the trial state is not beyond yield or H <= -sqrt(3) G.
    """
    lam, G = params[P_LAME], params[P_SHEAR]
    Su, H = params[P_SU], params[P_HARDENING]
    K = lam + 2.0 * G / 3.0
    stiffness = SQRT3 * G + H
    mean = (eps_tr[0] + eps_tr[1] + eps_tr[2]) / 3.0
    e0, e1, e2 = eps_tr[0] - mean, eps_tr[1] - mean, eps_tr[2] - mean
    norm_e = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
    q_tr = math.sqrt(2.0) * G * norm_e
    k_n = Su + H * q_n
    if not (stiffness > 0.0 and q_tr > k_n and k_n > 0.0):
        return False
    dlambda = (q_tr - k_n) / stiffness
    beta = 1.0 - SQRT3 * G * dlambda / q_tr
    x[0], x[1], x[2] = mean + beta * e0, mean + beta * e1, mean + beta * e2
    x[3], x[4] = q_n + dlambda, dlambda
    c = SQRT3 * G / stiffness
    radial = 2.0 * G * c * k_n / q_tr
    n0, n1, n2 = e0 / norm_e, e1 / norm_e, e2 / norm_e
    n = (n0, n1, n2)
    for i in range(3):
        for j in range(3):
            D_alg[i, j] = (K + 2.0 * G * beta * ((1.0 if i == j else 0.0) - 1.0 / 3.0)
                           - radial * n[i] * n[j])  # fmt: skip
    return True


@numba.njit(cache=True)
def _tresca_side_return(eps_tr, q_n, params, tau, x, D_alg):
    """Return of Tresca (Hencky, linear hardening) to a flat side, in closed form.

    With the trial principal stresses ordered tau_hi >= tau_mid >= tau_lo, the flow
    direction on the side (tau_hi - tau_lo)/2 = k is a = (e_hi - e_lo)/2 and D a = 2 G a, so
    dlambda = f_tr / (G + H), eps = eps_tr - dlambda a, and
    D_alg = D - G^2 / (G + H) (e_hi - e_lo)(e_hi - e_lo)^T (de Souza Neto et al 2008,
    box 8.1).  This is the exact solution of the rounded surface when the returned state keeps
    the order and lies where K(theta) = cos(theta) (|theta| <= theta_T, ``lode_factor``);
    otherwise returns False (a corner: Newton from ``_tresca_corner_start``).
    """
    lam, G, H = params[P_LAME], params[P_SHEAR], params[P_HARDENING]
    if not (G + H > 0.0):
        return False
    hi, mid, lo, k_n, f_tr = _tresca_trial(eps_tr, q_n, params, tau)
    if hi < 0 or not (f_tr > 0.0 and k_n > 0.0):
        return False
    dlambda = f_tr / (G + H)
    t_hi, t_lo, t_mid = tau[hi] - G * dlambda, tau[lo] + G * dlambda, tau[mid]
    if not (t_hi >= t_mid >= t_lo):
        return False
    mean = (t_hi + t_mid + t_lo) / 3.0
    s0, s1, s2 = t_hi - mean, t_mid - mean, t_lo - mean
    J2 = 0.5 * (s0 * s0 + s1 * s1 + s2 * s2)
    sin3 = -1.5 * SQRT3 * s0 * s1 * s2 / (J2 * math.sqrt(J2))
    if abs(sin3) > params[P_CORNER_SIN3]:
        return False
    for i in range(3):
        x[i] = eps_tr[i]
    x[hi] -= 0.5 * dlambda
    x[lo] += 0.5 * dlambda
    x[3], x[4] = q_n + dlambda, dlambda
    w = G * G / (G + H)
    for i in range(3):
        for j in range(3):
            D_alg[i, j] = lam + (2.0 * G if i == j else 0.0)
    D_alg[hi, hi] -= w
    D_alg[lo, lo] -= w
    D_alg[hi, lo] += w
    D_alg[lo, hi] += w
    return True


#: Newton iterations of the reduced corner return before the general projection takes over
CORNER_ITERATIONS = 12


@numba.njit(cache=True)
def tresca_corner_return(eps_tr, q_n, params, x, D_alg, V):
    """Return of Tresca (Hencky, linear hardening) to a rounded corner, in deviatoric stress.

    With Hencky elasticity and a deviatoric flow direction a, D a = 2 G a: the mean stress
    keeps its trial value and the return equations reduce to four unknowns (s, dlambda),

        R_s = s - s_tr + 2 G dlambda a(s) = 0,    f(s, q_n + dlambda) = 0.

    dR_s/ds = A = 1 + beta e e^T (beta = 2 G dlambda c; da/dtau = c e e^T with the unit
    deviatoric e, ``yield_surfaces.flow_curvature``), so Newton's step has a closed form by
    Sherman-Morrison, A^-1 = 1 - beta / (1 + beta) e e^T:
    d dlambda = (f - a.A^-1 R_s) / (2 G a.N + H), ds = -A^-1 R_s - 2 G N d dlambda, N = A^-1 a.
    The same block system gives the modulus D_alg = dtau/deps_tr =
    lam 1 1^T + 2 G A^-1 - 4 G^2 N N^T / (2 G a.N + H) (e and a are deviatoric).  Newton
    starts at the sharp edge (``_tresca_corner_start``), or at the flat-side return where that
    keeps the principal order; False (the general ``project`` takes over) if the trial state
    is elastic or Newton does not converge within ``CORNER_ITERATIONS`` with dlambda >= 0.
    Writes x = (eps, q, dlambda) and D_alg.
    """
    lam, G, H, Su = params[P_LAME], params[P_SHEAR], params[P_HARDENING], params[P_SU]
    tau, a, e = V[V_TAU, :3], V[V_A, :3], V[V_DIR, :3]
    if not G + H > 0.0:
        return False
    if not _tresca_corner_start(eps_tr, q_n, params, tau, x):
        # the flat-side return, which kept the principal order but ended on a rounded corner
        hi, _, lo, _, f_tr = _tresca_trial(eps_tr, q_n, params, tau)
        if hi < 0 or not f_tr > 0.0:
            return False
        x[4] = f_tr / (G + H)
        for i in range(3):
            x[i] = eps_tr[i]
        x[hi] -= 0.5 * x[4]
        x[lo] += 0.5 * x[4]
    third = (eps_tr[0] + eps_tr[1] + eps_tr[2]) / 3.0
    mean = (3.0 * lam + 2.0 * G) * third
    st0, st1, st2 = 2.0 * G * (eps_tr[0] - third), 2.0 * G * (eps_tr[1] - third), 2.0 * G * (
        eps_tr[2] - third)  # fmt: skip
    s0, s1, s2 = 2.0 * G * (x[0] - third), 2.0 * G * (x[1] - third), 2.0 * G * (x[2] - third)
    dl = x[4]
    strain_scale = max(abs(eps_tr[0]), abs(eps_tr[1]), abs(eps_tr[2]), 1e-3)
    stress_tolerance = 2.0 * G * 1e-12 * strain_scale
    f_tolerance = params[P_FTOL] * Su
    converged = False
    w = 0.0
    for _ in range(CORNER_ITERATIONS):
        tau[0], tau[1], tau[2] = s0 + mean, s1 + mean, s2 + mean
        f, _, _ = yield_function(TRESCA, tau, q_n + dl, params, a)
        c = flow_curvature(TRESCA, tau, params, e)
        r0, r1, r2 = s0 - st0 + 2.0 * G * dl * a[0], s1 - st1 + 2.0 * G * dl * a[1], (
            s2 - st2 + 2.0 * G * dl * a[2])  # fmt: skip
        beta = 2.0 * G * dl * c
        w = beta / (1.0 + beta)
        if (abs(f) <= f_tolerance and max(abs(r0), abs(r1), abs(r2)) <= stress_tolerance
                and 1.0 + beta > 0.0):  # fmt: skip
            converged = True
            break
        ea = e[0] * a[0] + e[1] * a[1] + e[2] * a[2]
        er = e[0] * r0 + e[1] * r1 + e[2] * r2
        n0, n1, n2 = a[0] - w * ea * e[0], a[1] - w * ea * e[1], a[2] - w * ea * e[2]
        denominator = 2.0 * G * (a[0] * n0 + a[1] * n1 + a[2] * n2) + H
        if not (abs(denominator) > 0.0 and math.isfinite(denominator)):
            return False
        ar = a[0] * r0 + a[1] * r1 + a[2] * r2 - w * ea * er
        ddl = (f - ar) / denominator
        s0 -= r0 - w * er * e[0] + 2.0 * G * n0 * ddl
        s1 -= r1 - w * er * e[1] + 2.0 * G * n1 * ddl
        s2 -= r2 - w * er * e[2] + 2.0 * G * n2 * ddl
        dl += ddl
    if not (converged and dl >= 0.0 and math.isfinite(dl)):
        return False
    x[0], x[1], x[2] = s0 / (2.0 * G) + third, s1 / (2.0 * G) + third, s2 / (2.0 * G) + third
    x[3], x[4] = q_n + dl, dl
    ea = e[0] * a[0] + e[1] * a[1] + e[2] * a[2]
    n = (a[0] - w * ea * e[0], a[1] - w * ea * e[1], a[2] - w * ea * e[2])
    stiffness = 2.0 * G * (a[0] * n[0] + a[1] * n[1] + a[2] * n[2]) + H
    for i in range(3):
        for j in range(3):
            D_alg[i, j] = (lam + 2.0 * G * ((1.0 if i == j else 0.0) - w * e[i] * e[j])
                           - 4.0 * G * G * n[i] * n[j] / stiffness)  # fmt: skip
    return True


@numba.njit(cache=True)
def closed_form_return(model, eps_tr, q_n, params, tau, x, D_alg):
    """The backward-Euler return and its modulus D_alg in closed form where one exists.

    Von Mises always (``_von_mises_return``), Tresca on a flat side (``_tresca_side_return``);
    False for Cam clay and Tresca's corners, which ``project`` solves by Newton.
    """
    if model == VON_MISES:
        return _von_mises_return(eps_tr, q_n, params, x, D_alg)
    if model == TRESCA:
        return _tresca_side_return(eps_tr, q_n, params, tau, x, D_alg)
    return False


@numba.njit(cache=True)
def projected_modulus(law, x, params, J, D, deps, D_alg, column, e, A):
    """D_alg = D(eps) [J^-1]_(0:3, 0:3) from the Jacobian of the converged projection."""
    elastic_modulus(law, x[:3], params, D)
    for k in range(3):  # d eps / d eps_tr: the first three columns of J^-1
        for i in range(5):
            e[i] = 1.0 if i == k else 0.0
        if not _solve5(J, e, column, A):
            return False
        for i in range(3):
            deps[i, k] = column[i]
    for i in range(3):
        for k in range(3):
            D_alg[i, k] = D[i, 0] * deps[0, k] + D[i, 1] * deps[1, k] + D[i, 2] * deps[2, k]
    return True


# rows of the (N_VECTORS, 5) workspace of one batch
(V_TAU, V_A, V_R, V_RP, V_XP, V_XT, V_STEPS, V_DX, V_RHS, V_X, V_EPS_TR, V_XTR, V_COL,
 V_BT, V_DIR) = range(15)  # fmt: skip
N_VECTORS = 15


@numba.njit(cache=True)
def projection_workspace():
    """Scratch of the return mapping: vector rows, J, its elimination copy, three 3x3 matrices."""
    return np.empty((N_VECTORS, 5)), np.empty((3, 5, 5)), np.empty((3, 3, 3))


@numba.njit(cache=True)
def project(model, eps_tr, q_n, params, x, J, V, M):
    """Solve the return equations from the trial state; x = (eps, q, dlambda) on exit.

    Returns the Newton iterations used on convergence with dlambda >= 0 (J, dR/dx at the
    solution, filled), or -1.  V, M: ``projection_workspace()`` rows and matrices.
    """
    ftol = params[P_FTOL]
    f_scale = yield_scale(model, q_n, params)
    tau, a, r, rp, xp, xt = V[V_TAU, :3], V[V_A, :3], V[V_R], V[V_RP], V[V_XP], V[V_XT]
    steps, dx, rhs, A, D = V[V_STEPS], V[V_DX], V[V_RHS], M[1], M[2, :3, :3]
    if not (model == TRESCA and _tresca_corner_start(eps_tr, q_n, params, tau, x)):
        for i in range(3):
            x[i] = eps_tr[i]
        x[3] = q_n
        x[4] = 0.0
    strain_scale = max(abs(eps_tr[0]), abs(eps_tr[1]), abs(eps_tr[2]), 1e-3)
    steps[0] = steps[1] = steps[2] = JACOBIAN_STEP * strain_scale
    steps[3] = JACOBIAN_STEP * max(abs(q_n), strain_scale)
    steps[4] = JACOBIAN_STEP * strain_scale
    _residual(model, x, eps_tr, q_n, params, f_scale, tau, a, r)
    norm = _norm(r)
    for iteration in range(MAX_ITERATIONS):
        _jacobian_of(model, x, r, eps_tr, q_n, params, f_scale, steps, tau, a, rp, xp, J, V, D)
        for i in range(5):
            rhs[i] = -r[i]
        if not _solve5(J, rhs, dx, A):
            return -1
        step = 1.0
        trial_norm = norm
        for _ls in range(12):
            for i in range(5):
                xt[i] = x[i] + step * dx[i]
            _residual(model, xt, eps_tr, q_n, params, f_scale, tau, a, rp)
            trial_norm = _norm(rp)
            if trial_norm < (1.0 - 1e-4 * step) * norm or trial_norm == 0.0:
                break
            step *= 0.5
        for i in range(5):
            x[i] = xt[i]
            r[i] = rp[i]
        norm = trial_norm
        if not math.isfinite(norm):
            return -1
        strain_residual = max(abs(r[0]), abs(r[1]), abs(r[2]))
        if (abs(r[4]) <= ftol and strain_residual <= 1e-12 * strain_scale
                and abs(r[3]) <= 1e-12 * max(abs(x[3]), strain_scale)):  # fmt: skip
            if x[4] < 0.0:
                return -1
            _jacobian_of(model, x, r, eps_tr, q_n, params, f_scale, steps, tau, a, rp, xp, J, V,
                         D)  # fmt: skip
            return iteration + 1
    return -1


@numba.njit(cache=True)
def implicit_point(f, hist_n, params, stress, tangent, hist_out, want_tangent, V, M, M3):
    """Backward-Euler update of one plastic point; False if the projection fails."""
    model = int(params[P_MODEL])
    law = elastic_law(model)
    for k in range(5):
        if not math.isfinite(f[k]):
            return False
    bt = V[V_BT, :4]
    push_forward(f, hist_n[:4], bt)
    x1, x2, c, s = eig_sym2(bt[0], bt[1], bt[2])
    if x2 <= 0.0 or bt[3] <= 0.0:
        return False
    xtr, eps_tr, x = V[V_XTR, :3], V[V_EPS_TR, :3], V[V_X]
    xtr[0], xtr[1], xtr[2] = x1, x2, bt[3]
    for i in range(3):
        eps_tr[i] = 0.5 * math.log(xtr[i])
    J, D_alg = M[0], M3[2]
    closed = closed_form_return(model, eps_tr, hist_n[4], params, V[V_TAU, :3], x, D_alg)
    if not closed and model == TRESCA:
        closed = tresca_corner_return(eps_tr, hist_n[4], params, x, D_alg, V)
    if not closed and project(model, eps_tr, hist_n[4], params, x, J, V, M) < 0:
        return False
    eps, tau = x[:3], V[V_TAU, :3]
    elastic_stress(law, eps, params, tau)
    from_principal(tau[0], tau[1], tau[2], c, s, stress)
    from_principal(math.exp(2.0 * eps[0]), math.exp(2.0 * eps[1]), math.exp(2.0 * eps[2]), c, s,
                   hist_out[:4])  # fmt: skip
    hist_out[4] = x[3]
    if want_tangent:
        if not closed and not projected_modulus(law, x, params, J, M3[0], M3[1], D_alg, V[V_COL],
                                                V[V_RHS], M[1]):  # fmt: skip
            return False
        isotropic_tangent(f, hist_n[:4], xtr, c, s, D_alg, spin_modulus(eps_tr, tau, D_alg),
                          tangent)  # fmt: skip
        for r in range(4):
            for k in range(5):
                if not math.isfinite(tangent[r, k]):
                    return False
    return True


@numba.njit(cache=True)
def implicit_update(f, history_n, params, stress, tangent, history_trial):
    """Batched backward-Euler update (contract of ``hencky_update``); history (b^e, q).

    Points whose projection fails take the explicit Sloan update and its replayed
    finite-difference tangent (``sloan``).
    """
    n = f.shape[0]
    model = int(params[P_MODEL])
    law = elastic_law(model)
    want_tangent = params[P_TANGENT] >= 0.5
    plan_n, plan_dt, plan_drift, W, D, W5, s4, hp = workspace(history_n.shape[1])
    elastic_tangent = np.empty((4, 5))
    pws = point_workspace()
    V, M, M3 = projection_workspace()
    bad = 0
    for i in range(n):
        finite = True
        for k in range(5):
            finite = finite and math.isfinite(f[i, k])
        if not finite:
            ok = False
        elif trial_is_elastic(f[i], history_n[i], params, W, W5):
            ok = hyperelastic_point(law, f[i], history_n[i, :4], params, stress[i], tangent[i],
                                    history_trial[i, :4], pws)  # fmt: skip
            history_trial[i, 4:] = history_n[i, 4:]
        else:
            ok = implicit_point(f[i], history_n[i], params, stress[i], tangent[i],
                                history_trial[i], want_tangent, V, M, M3)  # fmt: skip
            if not ok:  # explicit fallback
                ok, _, _ = plastic_point(f[i], history_n[i], params, False, plan_n, plan_dt,
                                         plan_drift, stress[i], history_trial[i], W, D,
                                         W5)  # fmt: skip
                if ok and want_tangent:
                    replayed_tangent(f[i], history_n[i], params, stress[i], tangent[i], plan_n,
                                     plan_dt, plan_drift, W, D, W5, s4[0], hp, elastic_tangent,
                                     pws)  # fmt: skip
        if not ok:
            bad += 1
            stress[i, :] = np.nan
            tangent[i, :, :] = np.nan
    return bad
