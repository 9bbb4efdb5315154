"""Multiplicative elastoplasticity (F = Fe Fp) with explicit Sloan et al (2001) integration.

Kinematics (Simo 1998; the G-PFEM slides).  The step's incremental deformation gradient is
split by its polar decomposition f = R U; the stretch U is applied in N equal sub-increments
U^(1/N) (commuting, so their product is U), and R rotates the result at the end, which makes
the update objective (a superposed rotation only changes R).  In each sub-increment the trial
elastic left Cauchy-Green tensor b_tr = U^(1/N) b^e_k U^(1/N) is decomposed spectrally
(2x2 block + 33, see ``tensors``) and the principal elastic log strains eps = 1/2 ln b^e
evolve in the trial principal frame by the exponential update

    eps_{k+1} = eps_tr - sum_j dlambda_j m_j,     b^e_{k+1} = sum_i exp(2 eps_i) n_i (x) n_i,

the exponential map of the seed with the associated flow direction m = df/dtau taken at the
substep's state (explicit).  The strain path runs from eps_start (ln b^e_k / 2 projected on
the trial axes) to eps_tr; the projection drops the off-diagonal part of ln b^e_k, which is
first order in the rotation of the principal axes within the sub-increment, so N is chosen
(and recorded) to keep that rotation below ROTATION_STEP (N = 1 for coaxial steps).  Along the
path the modified-Euler scheme with error control of Sloan, Abbo & Sheng (2001) is used:

* yield check of the trial state; if plastic, the elastic fraction alpha of the path is found
  by the Pegasus method (elastic -> plastic transition), also when the start is on the
  surface and the path first unloads (cos(angle(df/dtau, D deps)) < -LTOL: the path is
  scanned for the re-crossing);
* the plastic part is split into substeps dT; two Euler estimates A, B give the local error
  R = max(|tau_B - tau_A| / |tau_B|, |k_B - k_A| / k_B) (k the strength, Su + H kappa or pc);
  accepted when R <= STOL, the next size is q dT with q = 0.9 sqrt(STOL/R) in [0.1, 1.1];
* after every accepted substep the state is drift-corrected back to the surface by the
  consistent correction dlambda = f / (a.D.a + Hmod) (Sloan et al 2001, eq. 37) acting on the
  elastic strains and the internal variable together, at least once and while
  |f| > FTOL * scale.

The elastic laws (Hencky, Houlsby) are those of ``elasticity``; the surfaces, flow and
hardening those of ``yield_surfaces``.  Tangent (numerical, consistent): d tau / d f by
forward differences of the whole update with the base run's sub-increment count, substep
sequence and drift-correction counts replayed (no error control in the perturbed runs), so the
differentiated map is smooth; step FD_STEP in f (relative error ~ FD_STEP / yield strain).
Elastic points use the analytic tangent.  Substeps are also capped so that the flow
direction can turn by at most SUBSTEP_ROTATION in one: dT |D deps| kappa <= SUBSTEP_ROTATION,
kappa the curvature of the surface (``_surface_curvature``).  On a proportional path the
error estimate vanishes, but the derivative of the map (the perturbed, non-proportional
paths) needs the flow direction resolved; without the cap Newton lost quadratic convergence
in the axisymmetric triaxial block (12.5 against 1.15 iterations a step).  On the flat sides
of Tresca kappa = 0 and no cap applies (stiff soils, Ir ~ 3000, stay cheap).

All scratch memory comes from one workspace allocated per batch (``_Workspace`` rows), so
the inner loops allocate nothing.

Known limitation: the adaptive substep sizes differ between neighbouring inputs, so the map
is smooth only up to a noise of about STOL |tau|; Newton converges quadratically down to it.
"""

import math

import numba
import numpy as np

from .elasticity import HENCKY, HOULSBY, elastic_modulus, elastic_stress
from .hencky import hyperelastic_point, point_workspace
from .layout import P_FTOL, P_HARDENING, P_MODEL, P_STOL, P_SU, P_TANGENT
from .tensors import eig_sym2, from_principal, polar_rotation, push_forward, rotate_sym
from .yield_surfaces import CAM_CLAY, preconsolidation, yield_function, yield_scale

MAX_SUBSTEPS = 5000
MAX_SUBINCREMENTS = 32
ROTATION_STEP = 0.1  # rad, largest principal-axis rotation per sub-increment
FD_STEP = 1.0e-9
LTOL = 1.0e-6
DRIFT_ITERATIONS = 10
SUBSTEP_ROTATION = 0.5  # rad: largest turn of the flow direction per substep (cap)
# the cap never asks for more than 1/MIN_CAPPED_FRACTION substeps: in Tresca's rounded corners
# the curvature is huge but the normal turns by at most 60 deg across them
MIN_CAPPED_FRACTION = 1.0 / 64

# rows of the (N_ROWS, 3) vector workspace, one set per function so nested calls never alias
(R_TAU, R_A, R_DEPS, R_EPS, R_D1, R_D2, R_E1, R_DSUB, R_TAUB,
 R_RATE_TAU, R_RATE_A, R_DRIFT_TAU, R_DRIFT_A, R_PEG_TAU, R_PEG_G, R_PEG_E,
 R_FRAC_TAU, R_FRAC_A, R_FRAC_E, R_PT_TR, R_PT_START, R_PT_TAU,
 R_EL_EPS, R_EL_TAU, R_EL_A) = range(25)  # fmt: skip
N_ROWS = 25
# rows of the (N_ROWS4, 5) workspace: reduced tensors and deformation gradients
W_BT, W_UK, W_B, W_LOCAL, W_FK, W_FP, W_SUB = range(7)
N_ROWS5 = 7


@numba.njit(cache=True, inline="always")
def elastic_law(model):
    """Elastic law of a model: Houlsby for Cam clay, Hencky otherwise."""
    return HOULSBY if model == CAM_CLAY else HENCKY


@numba.njit(cache=True, inline="always")
def strength(model, internal, params):
    """Current strength: pc (Cam clay) or Su + H kappa."""
    if model == CAM_CLAY:
        return preconsolidation(internal, params)
    return params[P_SU] + params[P_HARDENING] * internal


@numba.njit(cache=True)
def _f_at(model, eps, internal, params, tau, grad):
    elastic_stress(elastic_law(model), eps, params, tau)
    f, _, _ = yield_function(model, tau, internal, params, grad)
    return f


@numba.njit(cache=True)
def _plastic_rate(model, eps, internal, deps, params, out_deps_e, W, D):
    """Elastoplastic split of a strain increment at eps: returns (dlambda, d internal)."""
    tau, a = W[R_RATE_TAU], W[R_RATE_A]
    elastic_stress(elastic_law(model), eps, params, tau)
    elastic_modulus(elastic_law(model), eps, params, D)
    _, Hmod, h = yield_function(model, tau, internal, params, a)
    num, den = 0.0, Hmod
    for i in range(3):
        Da_i = D[i, 0] * a[0] + D[i, 1] * a[1] + D[i, 2] * a[2]
        Dd_i = D[i, 0] * deps[0] + D[i, 1] * deps[1] + D[i, 2] * deps[2]
        num += a[i] * Dd_i
        den += a[i] * Da_i
    dlam = num / den if (num > 0.0 and den > 0.0) else 0.0
    for i in range(3):
        out_deps_e[i] = deps[i] - dlam * a[i]
    return dlam, dlam * h


@numba.njit(cache=True)
def _drift_correct(model, eps, internal, params, ftol, max_iter, W, D):
    """Consistent correction back to f = 0; returns (internal, dlambda, iterations used).

    At least one correction is made, so that the map (and its finite-difference tangent) is
    the projected one whatever the size of the drift; with ftol < 0 exactly ``max_iter``
    corrections are made (replay of a recorded count).
    """
    tau, a = W[R_DRIFT_TAU], W[R_DRIFT_A]
    used = 0
    dlam = 0.0
    for _ in range(max_iter):
        elastic_stress(elastic_law(model), eps, params, tau)
        f, Hmod, h = yield_function(model, tau, internal, params, a)
        if used > 0 and ftol > 0.0 and abs(f) <= ftol * yield_scale(model, internal, params):
            break
        elastic_modulus(elastic_law(model), eps, params, D)
        den = Hmod
        for i in range(3):
            den += a[i] * (D[i, 0] * a[0] + D[i, 1] * a[1] + D[i, 2] * a[2])
        if den <= 0.0:
            break
        dl = f / den
        for i in range(3):
            eps[i] -= dl * a[i]
        internal += dl * h
        dlam += dl
        used += 1
    return internal, dlam, used


@numba.njit(cache=True)
def _pegasus(model, eps0, deps, internal, params, a0, a1, ftol, W):
    """Find alpha in [a0, a1] with f(eps0 + alpha deps) = 0 (f(a0) < 0 < f(a1))."""
    tau, g, e = W[R_PEG_TAU], W[R_PEG_G], W[R_PEG_E]
    tol = ftol * yield_scale(model, internal, params)
    for i in range(3):
        e[i] = eps0[i] + a0 * deps[i]
    f0 = _f_at(model, e, internal, params, tau, g)
    for i in range(3):
        e[i] = eps0[i] + a1 * deps[i]
    f1 = _f_at(model, e, internal, params, tau, g)
    alpha = a1
    for _ in range(60):
        alpha = a1 - f1 * (a1 - a0) / (f1 - f0)
        for i in range(3):
            e[i] = eps0[i] + alpha * deps[i]
        fa = _f_at(model, e, internal, params, tau, g)
        if abs(fa) <= tol:
            break
        if fa * f1 < 0.0:
            a0, f0 = a1, f1
        else:
            f0 = f0 * f1 / (f1 + fa)
        a1, f1 = alpha, fa
    return alpha


@numba.njit(cache=True)
def _elastic_fraction(model, eps, deps, internal, params, ftol, W, D):
    """Fraction alpha of the path eps -> eps + deps that is elastic (Sloan et al 2001)."""
    tau, a, e = W[R_FRAC_TAU], W[R_FRAC_A], W[R_FRAC_E]
    tol = ftol * yield_scale(model, internal, params)
    f0 = _f_at(model, eps, internal, params, tau, a)
    if f0 < -tol:
        return _pegasus(model, eps, deps, internal, params, 0.0, 1.0, ftol, W)
    elastic_modulus(elastic_law(model), eps, params, D)
    na2, nd2, dot = 0.0, 0.0, 0.0
    for i in range(3):
        Dd_i = D[i, 0] * deps[0] + D[i, 1] * deps[1] + D[i, 2] * deps[2]
        na2 += a[i] * a[i]
        nd2 += Dd_i * Dd_i
        dot += a[i] * Dd_i
    cosang = dot / max(math.sqrt(na2 * nd2), 1e-300)
    if cosang >= -LTOL:
        return 0.0
    # elastic unloading, then plastic reloading within the path: scan for the re-crossing
    prev = 0.0
    nscan = 10
    for k in range(1, nscan + 1):
        s = k / nscan
        for i in range(3):
            e[i] = eps[i] + s * deps[i]
        if _f_at(model, e, internal, params, tau, a) > tol:
            return _pegasus(model, eps, deps, internal, params, prev, s, ftol, W)
        prev = s
    return 1.0


@numba.njit(cache=True)
def _surface_curvature(model, eps, internal, params, W):
    """Largest rate of turn of the unit flow direction per unit stress at the state eps.

    kappa = |H| / |a| with H = d a / d tau the Hessian of f (Frobenius norm, by forward
    differences of the gradient in the three principal directions) and a = df/dtau.  Zero on
    the flat sides of Tresca, about 1 / sqrt(2 J2) for von Mises, large in Tresca's rounded
    corners.
    """
    tau, a, e = W[R_FRAC_TAU], W[R_FRAC_A], W[R_FRAC_E]
    g = W[R_PEG_G]
    elastic_stress(elastic_law(model), eps, params, tau)
    yield_function(model, tau, internal, params, a)
    na = math.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)
    scale = max(abs(tau[0]), abs(tau[1]), abs(tau[2]), abs(strength(model, internal, params)))
    h = 1e-6 * scale
    frob = 0.0
    for k in range(3):
        for i in range(3):
            e[i] = tau[i]
        e[k] += h
        yield_function(model, e, internal, params, g)
        for i in range(3):
            frob += ((g[i] - a[i]) / h) ** 2
    return math.sqrt(frob) / max(na, 1e-300)


@numba.njit(cache=True)
def integrate_path(model, eps_start, eps_tr, internal, params, replay, plan_dt, plan_drift,
                   offset, nsub_in, W, D):  # fmt: skip
    """Integrate the principal elastic log strains along eps_start -> eps_tr.

    The result is written to ``W[R_EPS]``.  In the base run (replay False) the accepted
    substep sizes and drift-correction counts are written to plan_dt / plan_drift from
    ``offset``; with replay True ``nsub_in`` of them are read back (no error control).
    Returns (internal, substeps, dlambda, ok).
    """
    stol = params[P_STOL]
    ftol = params[P_FTOL]
    law = elastic_law(model)
    tau, a, deps, eps = W[R_TAU], W[R_A], W[R_DEPS], W[R_EPS]
    d1, d2, e1, dsub, tau_b = W[R_D1], W[R_D2], W[R_E1], W[R_DSUB], W[R_TAUB]
    for i in range(3):
        eps[i] = eps_tr[i]
    if replay and nsub_in == 0:
        return internal, 0, 0.0, True
    if not replay:
        f_tr = _f_at(model, eps, internal, params, tau, a)
        if f_tr <= ftol * yield_scale(model, internal, params):
            return internal, 0, 0.0, True
    for i in range(3):
        deps[i] = eps_tr[i] - eps_start[i]
        eps[i] = eps_start[i]
    dlam_total = 0.0
    if _f_at(model, eps, internal, params, tau, a) > ftol * yield_scale(model, internal, params):
        # start outside (e.g. after a history transfer): correct it first
        internal, dl, _ = _drift_correct(model, eps, internal, params, ftol, DRIFT_ITERATIONS,
                                         W, D)  # fmt: skip
        dlam_total += dl
    alpha = _elastic_fraction(model, eps, deps, internal, params, ftol, W, D)
    for i in range(3):
        eps[i] += alpha * deps[i]
        deps[i] *= 1.0 - alpha
    # largest substep: rotation of the flow direction <= SUBSTEP_ROTATION (module doc)
    elastic_modulus(law, eps, params, D)
    inc2 = 0.0
    for i in range(3):
        inc2 += (D[i, 0] * deps[0] + D[i, 1] * deps[1] + D[i, 2] * deps[2]) ** 2
    curvature = _surface_curvature(model, eps, internal, params, W)
    dT_max = min(1.0, max(SUBSTEP_ROTATION / max(curvature * math.sqrt(inc2), 1e-300),
                          MIN_CAPPED_FRACTION))  # fmt: skip
    T, dT = 0.0, dT_max
    nsub = 0
    failed_before = False
    R = 0.0
    while T < 1.0 - 1e-14:
        if replay:
            if nsub >= nsub_in:
                break
            dT = plan_dt[offset + nsub]
        for i in range(3):
            dsub[i] = dT * deps[i]
        dl1, dk1 = _plastic_rate(model, eps, internal, dsub, params, d1, W, D)
        for i in range(3):
            e1[i] = eps[i] + d1[i]
        dl2, dk2 = _plastic_rate(model, e1, internal + dk1, dsub, params, d2, W, D)
        if not replay:
            elastic_stress(law, e1, params, tau)  # estimate A (forward Euler)
            for i in range(3):
                e1[i] = eps[i] + 0.5 * (d1[i] + d2[i])
            elastic_stress(law, e1, params, tau_b)  # estimate B (modified Euler)
            k_b = strength(model, internal + 0.5 * (dk1 + dk2), params)
            k_a = strength(model, internal + dk1, params)
            num = math.sqrt((tau_b[0] - tau[0]) ** 2 + (tau_b[1] - tau[1]) ** 2
                            + (tau_b[2] - tau[2]) ** 2)  # fmt: skip
            den = max(math.sqrt(tau_b[0] ** 2 + tau_b[1] ** 2 + tau_b[2] ** 2), abs(k_b))
            R = max(num / den, abs(k_b - k_a) / abs(k_b), 1e-16)
            if R > stol and dT > 1e-6:
                q = max(0.9 * math.sqrt(stol / R), 0.1)
                dT = max(q * dT, 1e-6)
                failed_before = True
                continue
        for i in range(3):
            eps[i] += 0.5 * (d1[i] + d2[i])
        internal += 0.5 * (dk1 + dk2)
        dlam_total += 0.5 * (dl1 + dl2)
        if replay:
            internal, dl, _ = _drift_correct(model, eps, internal, params, -1.0,
                                             plan_drift[offset + nsub], W, D)  # fmt: skip
        else:
            internal, dl, used = _drift_correct(model, eps, internal, params, ftol,
                                                DRIFT_ITERATIONS, W, D)  # fmt: skip
            if offset + nsub >= MAX_SUBSTEPS:
                return internal, nsub, dlam_total, False
            plan_dt[offset + nsub] = dT
            plan_drift[offset + nsub] = used
        dlam_total += dl
        nsub += 1
        T += dT
        if not replay:
            q = min(0.9 * math.sqrt(stol / R), 1.1)
            if failed_before:
                q = min(q, 1.0)
                failed_before = False
            dT = min(max(q * dT, 1e-6), dT_max, 1.0 - T)
    return internal, nsub, dlam_total, True


@numba.njit(cache=True)
def _subincrements(u, be_n, bt):
    """Sub-increment count keeping the principal-axis rotation below ROTATION_STEP."""
    push_forward(u, be_n, bt)
    x1, x2, c, s = eig_sym2(bt[0], bt[1], bt[2])
    y1, y2, c0, s0 = eig_sym2(be_n[0], be_n[1], be_n[2])
    if (y1 - y2) <= 1e-10 * y1 or (x1 - x2) <= 1e-10 * x1:
        return 1
    d = math.atan2(s, c) - math.atan2(s0, c0)
    d = (d + 0.5 * math.pi) % math.pi - 0.5 * math.pi
    return min(MAX_SUBINCREMENTS, 1 + int(abs(d) / ROTATION_STEP))


@numba.njit(cache=True)
def _uniform_plan(plan_n, plan_dt, plan_drift):
    """Turn an adaptive substep plan into a uniform one with a power-of-two count.

    Error control picks substep sizes that vary smoothly with f, so the adaptive map
    f -> tau has a derivative the replayed tangent misses (about sqrt(STOL) |tau|: enough
    to stall Newton near a collapse mechanism).  A uniform plan whose count only changes in
    powers of two is locally constant in f: the update and its replayed tangent are then
    the same smooth map.  The count follows the error control: uniform substeps as small as
    the smallest adaptive one, at most 4 times the adaptive count, rounded up to a power of
    two.  Returns False if the plan does not fit.
    """
    total = 0
    offset = 0
    for k in range(plan_n[0]):
        n = plan_n[1 + k]
        if n > 0:
            smallest = 1.0
            for j in range(n):
                smallest = min(smallest, plan_dt[offset + j])
            # as fine as the smallest adaptive substep, at most 4x the adaptive count
            target = min(math.ceil(1.0 / smallest - 1e-9), 4 * n)
            m = 1
            while m < target:
                m *= 2
            plan_n[1 + k] = m
            total += m
        offset += n
    if total > MAX_SUBSTEPS:
        return False
    offset = 0
    for k in range(plan_n[0]):
        m = plan_n[1 + k]
        for j in range(m):
            plan_dt[offset + j] = 1.0 / m
            plan_drift[offset + j] = 1
        if m > 0:
            plan_drift[offset + m - 1] = DRIFT_ITERATIONS
        offset += m
    return True


@numba.njit(cache=True)
def plastic_point(f, hist_n, params, replay, plan_n, plan_dt, plan_drift, stress, hist_out,
                  W, D, W5):  # fmt: skip
    """One Gauss point along the step f: adaptive plan, then its uniform version.

    The base run (replay False) finds the error-controlled plan, turns it into a uniform
    plan (``_uniform_plan``) and returns the update along that plan, so that the replays of
    the tangent differentiate exactly the map the residual sees.
    """
    if replay:
        return _plastic_pass(f, hist_n, params, True, plan_n, plan_dt, plan_drift, stress,
                             hist_out, W, D, W5)  # fmt: skip
    ok, plastic, dlam = _plastic_pass(f, hist_n, params, False, plan_n, plan_dt, plan_drift,
                                      stress, hist_out, W, D, W5)  # fmt: skip
    if not ok or not _uniform_plan(plan_n, plan_dt, plan_drift):
        return ok, plastic, dlam
    return _plastic_pass(f, hist_n, params, True, plan_n, plan_dt, plan_drift, stress,
                         hist_out, W, D, W5)  # fmt: skip


@numba.njit(cache=True)
def _plastic_pass(f, hist_n, params, replay, plan_n, plan_dt, plan_drift, stress, hist_out,
                  W, D, W5):  # fmt: skip
    """One Gauss point along the step f from the state (b^e_n, internal_n).

    plan_n[0] holds the sub-increment count, plan_n[1:] the substeps of each.  Writes the
    Kirchhoff stress and (b^e, internal); returns (ok, plastic, dlambda of the step).
    """
    model = int(params[P_MODEL])
    if (f[0] * f[3] - f[1] * f[2]) * f[4] <= 0.0:
        return False, False, 0.0
    cR, sR = polar_rotation(f)
    # U = R^T f (symmetric); U^(1/N) from its spectral decomposition
    U11 = cR * f[0] + sR * f[2]
    U22 = -sR * f[1] + cR * f[3]
    U12 = 0.5 * ((cR * f[1] + sR * f[3]) + (-sR * f[0] + cR * f[2]))
    u1, u2, cu, su = eig_sym2(U11, U22, U12)
    if u2 <= 0.0:
        return False, False, 0.0
    bt, uk, b, local, fk = W5[W_BT, :4], W5[W_UK, :4], W5[W_B, :4], W5[W_LOCAL, :4], W5[W_FK]
    if replay:
        nk = plan_n[0]
    else:
        fk[0], fk[1], fk[2], fk[3], fk[4] = U11, U12, U12, U22, f[4]
        nk = _subincrements(fk, hist_n, bt)
        plan_n[0] = nk
    r = 1.0 / nk
    from_principal(u1**r, u2**r, f[4] ** r, cu, su, uk)
    fk[0], fk[1], fk[2], fk[3], fk[4] = uk[0], uk[2], uk[2], uk[1], uk[3]
    for j in range(4):
        b[j] = hist_n[j]
    internal = hist_n[4]
    eps_tr, eps_start, tau = W[R_PT_TR], W[R_PT_START], W[R_PT_TAU]
    eps = W[R_EPS]
    offset = 0
    dlam = 0.0
    c = 1.0
    s = 0.0
    for k in range(nk):
        push_forward(fk, b, bt)
        x1, x2, c, s = eig_sym2(bt[0], bt[1], bt[2])
        if x2 <= 0.0 or bt[3] <= 0.0:
            return False, False, 0.0
        eps_tr[0], eps_tr[1], eps_tr[2] = (
            0.5 * math.log(x1),
            0.5 * math.log(x2),
            0.5 * math.log(bt[3]),
        )
        # converged ln(b_k)/2 projected on the trial axes n1 = (c, s), n2 = (-s, c)
        y1, y2, c0, s0 = eig_sym2(b[0], b[1], b[2])
        l1, l2 = 0.5 * math.log(y1), 0.5 * math.log(y2)
        L11 = l1 * c0 * c0 + l2 * s0 * s0
        L22 = l1 * s0 * s0 + l2 * c0 * c0
        L12 = (l1 - l2) * c0 * s0
        eps_start[0] = c * c * L11 + 2 * c * s * L12 + s * s * L22
        eps_start[1] = s * s * L11 - 2 * c * s * L12 + c * c * L22
        eps_start[2] = 0.5 * math.log(b[3])
        nsub_in = plan_n[1 + k] if replay else 0
        internal, nsub, dl, ok = integrate_path(model, eps_start, eps_tr, internal, params,
                                                replay, plan_dt, plan_drift, offset, nsub_in,
                                                W, D)  # fmt: skip
        if not ok:
            return False, True, dlam
        if not replay:
            plan_n[1 + k] = nsub
        offset += nsub
        dlam += dl
        from_principal(math.exp(2.0 * eps[0]), math.exp(2.0 * eps[1]), math.exp(2.0 * eps[2]),
                       c, s, b)  # fmt: skip
    elastic_stress(elastic_law(model), eps, params, tau)
    from_principal(tau[0], tau[1], tau[2], c, s, local)
    rotate_sym(local, cR, sR, stress)
    rotate_sym(b, cR, sR, hist_out[:4])
    hist_out[4] = internal
    return True, offset > 0 or internal != hist_n[4], dlam


@numba.njit(cache=True)
def trial_is_elastic(f, hist_n, params, W, W5):
    """True if the elastic trial state of the whole step satisfies f <= FTOL * scale."""
    model = int(params[P_MODEL])
    bt = W5[W_SUB, :4]
    push_forward(f, hist_n[:4], bt)
    x1, x2, _, _ = eig_sym2(bt[0], bt[1], bt[2])
    if x2 <= 0.0 or bt[3] <= 0.0:
        return True  # the elastic update reports the inverted point
    eps, tau, a = W[R_EL_EPS], W[R_EL_TAU], W[R_EL_A]
    eps[0], eps[1], eps[2] = 0.5 * math.log(x1), 0.5 * math.log(x2), 0.5 * math.log(bt[3])
    ftr = _f_at(model, eps, hist_n[4], params, tau, a)
    return ftr <= params[P_FTOL] * yield_scale(model, hist_n[4], params)


@numba.njit(cache=True)
def workspace(history_size):
    """Scratch arrays of one batch: plans, vector rows, modulus, reduced tensors."""
    plan_n = np.zeros(MAX_SUBINCREMENTS + 1, dtype=np.int64)
    plan_dt = np.empty(MAX_SUBSTEPS + 1)
    plan_drift = np.zeros(MAX_SUBSTEPS + 1, dtype=np.int64)
    return (plan_n, plan_dt, plan_drift, np.empty((N_ROWS, 3)), np.empty((3, 3)),
            np.empty((N_ROWS5, 5)), np.empty((2, 4)), np.empty(history_size))  # fmt: skip


@numba.njit(cache=True)
def elastoplastic_update(f, history_n, params, stress, tangent, history_trial):
    """Batched update (contract of ``hencky_update``); history = (b^e (4), internal (1))."""
    n = f.shape[0]
    model = int(params[P_MODEL])
    law = elastic_law(model)
    plan_n, plan_dt, plan_drift, W, D, W5, s4, hp = workspace(history_n.shape[1])
    sp = s4[0]
    elastic_tangent = np.empty((4, 5))
    pws = point_workspace()
    bad = 0
    for i in range(n):
        if trial_is_elastic(f[i], history_n[i], params, W, W5):
            ok = hyperelastic_point(law, f[i], history_n[i, :4], params, stress[i], tangent[i],
                                    history_trial[i, :4], pws)  # fmt: skip
            history_trial[i, 4:] = history_n[i, 4:]
            if not ok:
                bad += 1
                stress[i, :] = np.nan
                tangent[i, :, :] = np.nan
            continue
        ok, _, _ = plastic_point(f[i], history_n[i], params, False, plan_n, plan_dt, plan_drift,
                                 stress[i], history_trial[i], W, D, W5)  # fmt: skip
        if not ok:
            bad += 1
            stress[i, :] = np.nan
            tangent[i, :, :] = np.nan
            continue
        if params[P_TANGENT] < 0.5:  # stress only (a residual evaluation)
            continue
        replayed_tangent(f[i], history_n[i], params, stress[i], tangent[i], plan_n, plan_dt,
                         plan_drift, W, D, W5, sp, hp, elastic_tangent, pws)  # fmt: skip
    return bad


@numba.njit(cache=True)
def replayed_tangent(f, hist_n, params, stress, tangent, plan_n, plan_dt, plan_drift, W, D, W5,
                     sp, hp, elastic_tangent, pws):  # fmt: skip
    """Tangent d tau / d f by forward differences of the replayed plan (after a base run at f).

    A column whose perturbed run fails takes the elastic tangent's column instead.
    """
    law = elastic_law(int(params[P_MODEL]))
    fp = W5[W_FP]
    for k in range(5):
        for j in range(5):
            fp[j] = f[j]
        fp[k] += FD_STEP
        okp, _, _ = plastic_point(fp, hist_n, params, True, plan_n, plan_dt, plan_drift, sp, hp,
                                  W, D, W5)  # fmt: skip
        if not okp:
            hyperelastic_point(law, f, hist_n[:4], params, sp, elastic_tangent, hp[:4], pws)
            for r in range(4):
                tangent[r, k] = elastic_tangent[r, k]
            continue
        for r in range(4):
            tangent[r, k] = (sp[r] - stress[r]) / FD_STEP
